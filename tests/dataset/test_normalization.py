"""The normalisation contract (schemas/dataset/normalization.yaml) and the column plans."""

from __future__ import annotations

import pytest

from wbdata.dataset.normalization import load_normalization, uwbc_slot_types


def test_uwbc_slot_types_follow_the_residual_registry():
    from wbdata.uwbc.spec import default_spec

    spec = default_spec()
    types = uwbc_slot_types(spec)
    assert len(types) == spec.dim and all(t == ("continuous", None) for t in types[: spec.residual_start])
    for r in spec.residuals:
        assert types[r.slot][0] == r.type
    assert types[spec.residual("locomotion_mode").slot][1] == dict(spec.residual("locomotion_mode").codes)
    assert types[spec.residual("stand_flag").slot][1] == {"0": 0, "1": 1}
    assert any(t == "unassigned" for t, _ in types)


def test_normalization_contract_errors_name_the_key(tmp_path):
    import yaml

    from wbdata.errors import SchemaError
    from wbdata.schema import load_yaml, schemas_root

    data = load_yaml(schemas_root() / "dataset/normalization.yaml")
    assert load_normalization().decision("binary").normalize is False
    data["types"]["binary"]["normalize"] = "no"
    path = tmp_path / "n.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SchemaError, match=r"n\.yaml.*types\.binary\.normalize"):
        load_normalization(path)
