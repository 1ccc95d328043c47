"""The QA recording contract (wbdata/qa/config.py, schemas/qa/rerun_recording.yaml): the packaged file loads, a bad
value is refused with the file and the key."""

from __future__ import annotations

import copy

import pytest
import yaml

from wbdata.errors import SchemaError
from wbdata.qa.config import DEFAULT_CONFIG, default_qa_config, load_qa_config, parse_qa_config
from wbdata.schema import schemas_root
from wbdata.uwbc.spec import default_spec

FIELDS = tuple(f.name for f in default_spec().fields)


@pytest.fixture(scope="module")
def packaged() -> dict:
    return yaml.safe_load((schemas_root() / DEFAULT_CONFIG).read_text())


def test_packaged_config_loads_with_the_panels_the_brief_asks_for():
    config = default_qa_config()
    series = {s for p in config.panels for s in p.series}
    assert {"uwbc/base_lin_vel", "uwbc/heading", "uwbc/pelvis_height", "uwbc/torso_orient", "gate"} <= series
    assert config.timeline != config.frame_timeline
    assert all(r > 0 for r in (config.style.robot_link_radius_m, config.style.human_joint_radius_m))


@pytest.mark.parametrize(
    ("edit", "key", "reason"),
    [
        (lambda d: d["style"].update(human_joint_radius_m=-0.01), "style.human_joint_radius_m", "greater than 0"),
        (lambda d: d["style"].update(target_rgba=[0, 0, 300, 255]), "style.target_rgba", "0..255"),
        (lambda d: d["style"].pop("error_rgba"), "style.error_rgba", "missing"),
        (
            lambda d: d["panels"][2]["series"].__setitem__(0, "uwbc/pelvis_hieght"),
            "panels[2].series[0]",
            "names no shared UWBC field",
        ),
        (lambda d: d["tabs"][0]["series"].append("robot/whatever"), "tabs[0].series[1]", "unknown series"),
        (lambda d: d["panels"][0].update(colour="red"), "panels[0].colour", "unknown key"),
        (lambda d: d.update(schema="wbdata.something"), "schema", "expected 'wbdata.qa_recording'"),
        (lambda d: d.update(frame_timeline=d["timeline"]), "frame_timeline", "must differ"),
    ],
)
def test_a_bad_value_names_the_file_and_key(packaged, edit, key, reason):
    data = copy.deepcopy(packaged)
    edit(data)
    with pytest.raises(SchemaError) as info:
        parse_qa_config(data, "qa.yaml", FIELDS)
    assert info.value.key == key and reason in info.value.reason and info.value.source == "qa.yaml"


def test_a_user_file_is_loaded_and_validated(packaged, tmp_path):
    data = copy.deepcopy(packaged)
    data["panels"] = [{"name": "only the gate", "series": ["gate"]}]
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(data))
    assert [p.name for p in load_qa_config(path).panels] == ["only the gate"]
    path.write_text("schema: wbdata.qa_recording\nversion: 2\n")
    with pytest.raises(SchemaError, match="mine.yaml: key 'version'"):
        load_qa_config(path)
