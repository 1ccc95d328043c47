"""Finding retarget configs (wbdata/retarget/config/loading.py): the packaged ones load and are chosen by source;
the packaged offsets are the G1 T-pose (FK)."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.errors import SchemaError
from wbdata.retarget.config import config_for_source, load_config, packaged_config_names
from wbdata.robot import g1
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import quat_multiply_wxyz, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24

from .config_files import rotation_angle_deg
from .real_clips import cmu_human


def tpose_orientations(config):
    """G1 link orientations (wxyz) in the config's reference pose (its T-pose), root at identity."""
    poses = forward_kinematics(
        g1(), np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.array(config.scaling.robot_reference_pose_rad)[None]
    )
    return {t.frame: poses.quat_wxyz(t.frame)[0] for t in config.targets}


def test_packaged_configs_load_and_are_named_by_their_file():
    names = packaged_config_names()
    assert {"smpl24_pico", "bvh_cmu_cgspeed", "bvh_lafan1"} <= set(names)
    assert "artifacts" not in names and "quality" not in names  # other contracts in schemas/retarget/ are skipped
    for name in names:
        config = load_config(name)
        assert config.name == name
        assert config.num_stages == 2
        assert config.robot == g1().robot
        assert config.feet.left_frame in config.frame_names


@pytest.mark.parametrize(
    "source, expected",
    [
        ({"format": "pico"}, "smpl24_pico"),
        ({"format": "amass", "family": "smplx"}, "smpl24_pico"),
        ({"format": "bvh", "skeleton": "cmu_cgspeed"}, "bvh_cmu_cgspeed"),
        ({"format": "bvh", "skeleton": "lafan1"}, "bvh_lafan1"),
    ],
)
def test_config_is_chosen_by_source_format_and_skeleton(source, expected):
    assert config_for_source(source).name == expected


def test_a_source_no_config_applies_to_is_a_clear_error():
    with pytest.raises(SchemaError, match="applies_to.*format 'bvh', skeleton 'unknown_rig'"):
        config_for_source({"format": "bvh", "skeleton": "unknown_rig"})
    with pytest.raises(SchemaError, match="format"):
        config_for_source({})
    with pytest.raises(SchemaError, match="no packaged retarget config 'nope'"):
        load_config("nope")


def test_smpl24_rotation_offsets_are_the_g1_tpose_orientations():
    """A human in T-pose has identity canonical frames, so each target must then ask exactly for the link's T-pose
    orientation: the offsets (6 decimals in the file) equal the FK of the reference pose."""
    config = load_config("smpl24_pico")
    expected = tpose_orientations(config)
    for entry in config.targets:
        assert rotation_angle_deg(entry.rotation_offset_wxyz, expected[entry.frame]) < 0.01, entry.frame
    # The T-pose really is a T-pose: wrists straight out to the sides at shoulder height.
    poses = forward_kinematics(
        g1(), np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.array(config.scaling.robot_reference_pose_rad)[None]
    )
    arm = poses.pos("left_wrist_yaw_link")[0] - poses.pos("left_shoulder_roll_link")[0]
    assert arm[1] > 0.35 and abs(arm[0]) < 0.02 and abs(arm[2]) < 0.02


def test_cmu_leg_offsets_rotate_the_tpose_by_the_rigs_20_degree_rest_direction():
    config = load_config("bvh_cmu_cgspeed")
    expected = tpose_orientations(config)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        abduction = np.array([np.cos(np.radians(10)), sign * np.sin(np.radians(10)), 0.0, 0.0])  # Rx(+-20 deg)
        for frame in (f"{side}_hip_yaw_link", f"{side}_knee_link"):
            entry = config.targets[config.frame_names.index(frame)]
            want = quat_multiply_wxyz(abduction, expected[frame])
            assert rotation_angle_deg(entry.rotation_offset_wxyz, want) < 0.01, frame


def test_cmu_rest_bone_direction_claim_holds_on_the_real_clip():
    """The 20 deg of the CMU offsets is a property of the data: R_hip^T (p_knee - p_hip) is constant."""
    human = cmu_human()
    skeleton = smpl24()
    rot = quat_wxyz_to_matrix(human.joint_quat_world_wxyz[:, skeleton.index("Left_Hip")])
    bone = (
        human.joint_pos_world_m[:, skeleton.index("Left_Knee")] - human.joint_pos_world_m[:, skeleton.index("Left_Hip")]
    )
    local = np.einsum("tji,tj->ti", rot, bone / np.linalg.norm(bone, axis=1, keepdims=True))
    np.testing.assert_allclose(
        local, np.tile([0.0, np.sin(np.radians(20)), -np.cos(np.radians(20))], (len(local), 1)), atol=2e-3
    )
