"""Pinocchio configuration layout and the batched numpy forward kinematics, against pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbdata.robot import g1
from wbdata.robot.model import build_pinocchio_model, forward_kinematics, pinocchio_configuration

from .helpers import random_configurations


def test_pinocchio_configuration_maps_joints_by_name(description):
    """With Dex3, pinocchio sorts sibling joints by name, so its q order is not ours; the helper maps by name."""
    model = build_pinocchio_model(description)
    pos, quat, q = random_configurations(description, 3, seed=1)
    configuration = pinocchio_configuration(model, description, pos, quat, q)
    assert configuration.shape == (3, model.nq)
    for j, name in enumerate(description.actuated_joint_names):
        np.testing.assert_array_equal(configuration[:, model.joints[model.getJointId(name)].idx_q], q[:, j])
    np.testing.assert_array_equal(configuration[:, :3], pos)
    np.testing.assert_allclose(configuration[:, 3:7], quat[:, [1, 2, 3, 0]], atol=1e-15)  # pinocchio: xyzw
    assert (list(model.names[2:]) == list(description.actuated_joint_names)) == (description.hands is None)


def test_forward_kinematics_matches_pinocchio(description):
    model = build_pinocchio_model(description)
    data = model.createData()
    pos, quat, q = random_configurations(description, 100, seed=3)
    poses = forward_kinematics(description, pos, quat, q)
    assert poses.names == description.frame_names and poses.pos_world_m.shape == (100, len(poses.names), 3)
    frame_ids = [model.getFrameId(name, pin.BODY) for name in poses.names]
    worst = 0.0
    for t, configuration in enumerate(pinocchio_configuration(model, description, pos, quat, q)):
        pin.framesForwardKinematics(model, data, configuration)
        for f, frame_id in enumerate(frame_ids):
            placement = data.oMf[frame_id]
            worst = max(
                worst,
                np.abs(placement.translation - poses.pos_world_m[t, f]).max(),
                np.abs(placement.rotation - poses.rot_world[t, f]).max(),
            )
    assert worst <= 1e-9


def test_forward_kinematics_of_named_frames():
    d = g1()
    zero = np.zeros(len(d.actuated_joints))
    poses = forward_kinematics(d, [0.0, 0.0, d.default_height_m], [1.0, 0.0, 0.0, 0.0], zero)
    np.testing.assert_allclose(poses.pos(d.frame("pelvis"))[0], [0.0, 0.0, 0.793])
    np.testing.assert_allclose(poses.quat_wxyz(d.frame("pelvis"))[0], [1.0, 0.0, 0.0, 0.0])
    ankle, toe = poses.index("left_ankle_roll_link"), poses.index("left_toe_link")
    offset = poses.rot_world[0, ankle].T @ (poses.pos_world_m[0, toe] - poses.pos_world_m[0, ankle])
    np.testing.assert_allclose(offset, [0.1, 0.0, -0.02], atol=1e-15)
    # All joints at zero and the root at the official MJCF start height: the sole spheres just clear the ground.
    for side in ("left", "right"):
        foot = d.feet[side]
        rot = poses.rot_world[0, poses.index(foot.link)]
        sole = poses.pos(foot.link)[0][:, None] + rot @ np.array(foot.sole_points_m).T
        assert np.all((0.0 < sole[2]) & (sole[2] < 0.002))
    # Left and right mirror each other in y.
    np.testing.assert_allclose(
        poses.pos("left_wrist_yaw_link")[0] * [1, -1, 1], poses.pos("right_wrist_yaw_link")[0], atol=2e-5
    )
    with pytest.raises(KeyError, match="tail"):
        poses.pos("tail")


def test_forward_kinematics_rejects_bad_inputs():
    d = g1()
    zero = np.zeros(29)
    with pytest.raises(ValueError, match="joint_pos_rad"):
        forward_kinematics(d, [0, 0, 1], [1, 0, 0, 0], np.zeros(28))
    with pytest.raises(ValueError, match="unit norm"):
        forward_kinematics(d, [0, 0, 1], [2, 0, 0, 0], zero)
    with pytest.raises(ValueError, match="frame counts"):
        forward_kinematics(d, np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 29)))
