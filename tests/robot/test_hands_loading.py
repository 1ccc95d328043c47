"""The packaged hand models (wbdata/robot/hands/loading.py, schemas/hands/): they load; Dex3 equals the official
URDF and SDK order; normalized commands convert to URDF angles (wbdata/robot/hands/model.py)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tests.shared_data import official_g1
from wbdata.robot import g1
from wbdata.robot.hands import DERIVATION_KINDS, hand_model, hand_model_names

from .helpers import OFFICIAL

DEX3_URDF = OFFICIAL / "g1_29dof_with_hand_rev_1_0.urdf"
DEX3_MJCF = OFFICIAL / "g1_29dof_with_hand_rev_1_0.xml"
#: The Dex3-1 SDK motor order (unitreerobotics/xr_teleoperate Dex3_1_{Left,Right}_JointIndex): the right hand
#: lists index before middle.
DEX3_SDK_ORDER = {
    "left": ["thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1"],
    "right": ["thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1"],
}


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
