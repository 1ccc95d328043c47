"""The PICO format contract (schemas/capture/pico.yaml, wbdata/capture/pico/format.py): it loads, and errors name
the dotted key."""

from __future__ import annotations

import pytest

from wbdata.capture.pico.format import PICO_SCHEMA, PicoFormatFile, pico_format
from wbdata.errors import SchemaError
from wbdata.schema import load_yaml, parse_contract, schemas_root


def test_the_packaged_contract_loads():
    fmt = pico_format()
    assert fmt.body.num_joints == 24 and fmt.hand.num_joints == 26 and fmt.convention.name == "openxr"
    assert fmt.units["metres"][0] < fmt.units["metres"][1] and 0 < fmt.handedness_min_agreement <= 1


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda d: d["units"].pop("metres"), "units.metres"),
        (lambda d: d["units"].update(metres=[2.5, 0.25]), "units.metres"),
        (lambda d: d.update(values_per_pose=6), "values_per_pose"),
        (lambda d: d["handedness"].update(min_agreement=1.5), "handedness.min_agreement"),
        (lambda d: d["video"].update(candidates=[]), "video.candidates"),
        (lambda d: d["devices"].update(extra="x"), "devices.extra"),
    ],
)
def test_format_contract_errors_name_the_key(edit, key):
    path = schemas_root() / PICO_SCHEMA
    data = {k: v for k, v in load_yaml(path).items() if k not in ("schema", "version")}
    edit(data)
    with pytest.raises(SchemaError) as info:
        parse_contract(PicoFormatFile, data, path)
    assert info.value.key == key and "pico.yaml" in str(info.value)
