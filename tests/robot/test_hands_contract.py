"""The hand model file contract (wbdata/robot/hands/contract.py): errors name the file and the key; a new hand is
a new file."""

from __future__ import annotations

import copy
from functools import cache

import pytest
import yaml

from wbdata.errors import SchemaError
from wbdata.robot.hands import hand_model, load_hand_model, parse_hand_model
from wbdata.schema import schemas_root


@cache
def _raw(name: str) -> dict:
    return yaml.safe_load((schemas_root() / "hands" / f"{name}.yaml").read_text(encoding="utf-8"))


def _mutated(change) -> dict:
    data = copy.deepcopy(_raw("dex3"))
    change(data)
    return data


def _first(data: dict) -> dict:
    return data["joints"]["left"][0]


JOINT0 = "joints.left[left_hand_thumb_0_joint]"
BAD_FILES = [
    (lambda d: d.pop("lerobot_robot_type"), "lerobot_robot_type", "missing"),
    (lambda d: d.update(schema="wbdata.robot_description"), "schema", "expected"),
    (lambda d: d.update(version=2), "version", "expected 1"),
    (lambda d: d.update(extra=1), "extra", "unknown key"),
    (lambda d: d["joints"].pop("right"), "joints.right", "missing"),
    (lambda d: d["joints"].update(left=[]), "joints.left", "non-empty"),
    (lambda d: d["joints"]["right"].pop(), "joints.right", "the left hand has 7"),
    (lambda d: _first(d).update(unit="deg"), f"{JOINT0}.unit", "rad, normalized"),
    (lambda d: _first(d).update(limits=[1.0, -1.0]), f"{JOINT0}.limits", "lower < upper"),
    (lambda d: _first(d).update(limits=[0.0, "a"]), f"{JOINT0}.limits[1]", "valid number"),
    (lambda d: _first(d).update(unit="normalized", limits=[0.0, 2.0]), f"{JOINT0}.limits", "[0, 1]"),
    (lambda d: _first(d).pop("sdk_name"), f"{JOINT0}.sdk_name", "missing"),
    (lambda d: _first(d).update(colour="red"), f"{JOINT0}.colour", "unknown key"),
    (lambda d: _first(d)["derive"].update(kind="curl"), f"{JOINT0}.derive.kind", "flexion, bone_angle"),
    (
        lambda d: _first(d)["derive"].update(joints=["ThumbMetacarpal", "ThumbProximal", "ThumbDistal"]),
        f"{JOINT0}.derive.joints",
        "takes a list of 2",
    ),
    (
        lambda d: _first(d)["derive"].update(joints=["ThumbMetacarpal", "ThumbKnuckle"]),
        f"{JOINT0}.derive.joints[1]",
        "unknown hand26 joint",
    ),
    (
        lambda d: _first(d)["derive"].update(joints=["ThumbMetacarpal", "ThumbMetacarpal"]),
        f"{JOINT0}.derive.joints[1]",
        "repeats",
    ),
    (
        lambda d: d["joints"]["left"][3]["derive"].update(joints=["MiddleProximal", "MiddleIntermediate"]),
        "joints.left[left_hand_middle_0_joint].derive.joints",
        "at least 3",
    ),
    (lambda d: _first(d)["map"].update(gain="1"), f"{JOINT0}.map.gain", "valid number"),
    (lambda d: _first(d)["map"].update(gain=0), f"{JOINT0}.map.gain", "must not be 0"),
    (lambda d: _first(d)["map"].pop("offset"), f"{JOINT0}.map.offset", "missing"),
    (
        lambda d: _first(d).update(urdf_angle_rad={"at_0": 0.0, "at_1": 1.0}),
        f"{JOINT0}.urdf_angle_rad",
        "only normalized",
    ),
    (
        lambda d: d["joints"]["right"][0].update(name="left_hand_thumb_0_joint"),
        "joints.right[left_hand_thumb_0_joint].name",
        "duplicate name",
    ),
    (
        lambda d: d["joints"]["right"][0].update(sdk_name="kLeftHandThumb0"),
        "joints.right[right_hand_thumb_0_joint].sdk_name",
        "duplicate sdk_name",
    ),
]


@pytest.mark.parametrize("change, key, reason", BAD_FILES, ids=[f"{k}:{r}" for _, k, r in BAD_FILES])
def test_schema_errors_name_the_key(change, key, reason):
    with pytest.raises(SchemaError, match="my_hand.yaml") as err:
        parse_hand_model(_mutated(change), "my_hand.yaml")
    assert err.value.key == key
    assert reason in err.value.reason


def test_a_normalized_urdf_map_needs_two_different_angles():
    data = copy.deepcopy(_raw("inspire"))
    data["joints"]["left"][0]["urdf_angle_rad"] = {"at_0": 1.0, "at_1": 1.0}
    with pytest.raises(SchemaError) as err:
        parse_hand_model(data, "inspire.yaml")
    assert err.value.key == "joints.left[L_pinky_proximal_joint].urdf_angle_rad"


def test_a_hand_is_a_file(tmp_path):
    data = copy.deepcopy(_raw("inspire"))
    data["name"] = "my_inspire"
    path = tmp_path / "my_inspire.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    model = load_hand_model(path)
    assert model.name == "my_inspire" and model.joint_names == hand_model("inspire").joint_names
    renamed = tmp_path / "other.yaml"
    renamed.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(SchemaError, match="other.yaml") as err:
        load_hand_model(renamed)
    assert err.value.key == "name"


def test_bad_yaml_and_unknown_models_are_named(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("schema: [unclosed", encoding="utf-8")
    with pytest.raises(SchemaError, match="broken.yaml") as err:
        load_hand_model(path)
    assert err.value.key == "<file>"
    with pytest.raises(SchemaError, match="available: \\['brainco_revo2', 'dex3', 'inspire'\\]"):
        hand_model("shadow")
