"""Hand models (schemas/hands/): the packaged models load; Dex3 equals the official URDF and SDK order; schema
errors name the key; normalized commands convert to URDF angles."""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from functools import lru_cache

import numpy as np
import pytest
import yaml

from tests.shared_data import official_g1
from wbdata.errors import SchemaError
from wbdata.robot import g1
from wbdata.robot.hands import DERIVATION_KINDS, hand_model, hand_model_names, load_hand_model, parse_hand_model
from wbdata.schema import schemas_root

from .helpers import OFFICIAL

DEX3_URDF = OFFICIAL / "g1_29dof_with_hand_rev_1_0.urdf"
DEX3_MJCF = OFFICIAL / "g1_29dof_with_hand_rev_1_0.xml"
#: The Dex3-1 SDK motor order (unitreerobotics/xr_teleoperate Dex3_1_{Left,Right}_JointIndex): the right hand
#: lists index before middle.
DEX3_SDK_ORDER = {
    "left": ["thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1"],
    "right": ["thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1"],
}


@lru_cache(maxsize=None)
def _raw(name: str) -> dict:
    return yaml.safe_load((schemas_root() / "hands" / f"{name}.yaml").read_text(encoding="utf-8"))


def _official(path):
    return ET.parse(official_g1(path.name, what="official Unitree G1 file")).getroot()


# ---- the packaged models ------------------------------------------------------------------------------------------


def test_packaged_models_load_with_their_robot_types():
    assert hand_model_names() == ("brainco_revo2", "dex3", "inspire")
    types = {name: hand_model(name).lerobot_robot_type for name in hand_model_names()}
    assert types == {"dex3": "Unitree_G1_Dex3", "inspire": "Unitree_G1_Inspire", "brainco_revo2": "Unitree_G1_Brainco"}
    counts = {
        name: (len(hand_model(name).side_joints("left")), len(hand_model(name).side_joints("right")))
        for name in hand_model_names()
    }
    assert counts == {"dex3": (7, 7), "inspire": (6, 6), "brainco_revo2": (6, 6)}


def test_left_joints_come_first():
    for name in hand_model_names():
        model = hand_model(name)
        half = model.num_joints // 2
        assert list(model.side_index) == [0] * half + [1] * half
        assert model.joint_names[:half] == tuple(j.name for j in model.side_joints("left"))


def test_inspire_and_brainco_follow_the_unitree_il_lerobot_motor_order():
    inspire = [n.replace("kLeftHand", "") for n in hand_model("inspire").sdk_names[:6]]
    assert inspire == ["Pinky", "Ring", "Middle", "Index", "ThumbBend", "ThumbRotation"]
    brainco = [n.replace("kRightHand", "") for n in hand_model("brainco_revo2").sdk_names[6:]]
    assert brainco == ["Thumb", "ThumbAux", "Index", "Middle", "Ring", "Pinky"]
    for name in ("inspire", "brainco_revo2"):
        assert {j.unit for j in hand_model(name).joints} == {"normalized"}


def test_every_derivation_kind_is_used_by_a_packaged_model():
    used = {j.derive_kind for name in hand_model_names() for j in hand_model(name).joints}
    assert used == set(DERIVATION_KINDS)


def test_open_pose_is_the_clipped_offset():
    assert np.array_equal(hand_model("dex3").open_pose, np.zeros(14))
    inspire = hand_model("inspire")
    assert np.allclose(inspire.open_pose[:5], 1.0) and inspire.open_pose[5] == pytest.approx(0.92857143)
    assert np.array_equal(hand_model("brainco_revo2").open_pose, np.zeros(12))


def test_urdf_angles_of_normalized_commands():
    inspire = hand_model("inspire")
    # Open pose: fingers at their URDF lower limit 0 rad, the thumb's yaw at 0 rad (its open pose by design).
    assert np.allclose(inspire.urdf_angles_rad(inspire.open_pose), 0.0, atol=1e-7)
    closed = inspire.urdf_angles_rad(np.zeros(12))
    assert np.allclose(closed[:6], [1.7, 1.7, 1.7, 1.7, 0.5, 1.3])
    brainco = hand_model("brainco_revo2")
    assert np.allclose(brainco.urdf_angles_rad(np.ones((3, 12)))[1, :6], [1.5184, 1.0472] + [1.4661] * 4)
    dex3 = hand_model("dex3")
    values = np.linspace(-0.5, 0.5, 14)
    assert np.array_equal(dex3.urdf_angles_rad(values), values)
    with pytest.raises(ValueError, match="expected"):
        dex3.urdf_angles_rad(np.zeros(12))


# ---- Dex3 equals the official description ------------------------------------------------------------------------


def test_dex3_joints_and_limits_equal_the_official_urdf():
    root = _official(DEX3_URDF)
    official = {
        j.get("name"): (float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
        for j in root.iter("joint")
        if j.get("type") == "revolute" and "_hand_" in j.get("name")
    }
    model = hand_model("dex3")
    assert sorted(model.joint_names) == sorted(official)
    for joint in model.joints:
        assert joint.unit == "rad"
        assert joint.limits == official[joint.name], joint.name


def test_dex3_joints_and_limits_equal_the_embedded_description():
    description = g1("dex3")
    model = hand_model("dex3")
    hand_joints = [j for j in description.actuated_joints if "_hand_" in j.name]
    assert sorted(j.name for j in hand_joints) == sorted(model.joint_names)
    for joint in model.joints:
        assert joint.limits == description.joint(joint.name).position_limits_rad


def test_dex3_order_is_the_sdk_order_of_the_official_mjcf_actuators():
    model = hand_model("dex3")
    for side in ("left", "right"):
        expected = [f"{side}_hand_{j}_joint" for j in DEX3_SDK_ORDER[side]]
        assert [j.name for j in model.side_joints(side)] == expected
        sdk = [f"k{side.capitalize()}Hand{j.replace('_', '').capitalize()}" for j in DEX3_SDK_ORDER[side]]
        assert [j.sdk_name for j in model.side_joints(side)] == sdk
    root = _official(DEX3_MJCF)
    actuators = [m.get("joint") for m in root.iter("motor") if "_hand_" in m.get("joint")]
    assert actuators == list(model.joint_names)


# ---- schema validation names the key ----------------------------------------------------------------------------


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
