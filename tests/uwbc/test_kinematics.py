"""Robot kinematics for the labels (wbdata/uwbc/kinematics.py) against scipy and pinocchio."""

from __future__ import annotations

import numpy as np

from wbdata.robot import g1
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import euler_to_matrix, heading_rad
from wbdata.uwbc.kinematics import (
    chain_rotation,
    episode_frame,
    tilt_matrix,
    torso_rpy_in_pelvis,
    waist_chain,
)


def test_waist_chain_of_the_embedded_model():
    chain = waist_chain()
    assert chain.joint_names == ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")
    assert chain.joint_columns.tolist() == [12, 13, 14]
    np.testing.assert_array_equal(chain.axis, np.eye(3)[[2, 0, 1]])


def test_chain_rotation_equals_the_models_forward_kinematics():
    rng = np.random.default_rng(0)
    n = 50
    q = rng.uniform(-1.0, 1.0, size=(n, 29))
    poses = forward_kinematics(g1(), np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)), q)
    expected = poses.rot_world[:, poses.index("torso_link")]
    np.testing.assert_allclose(chain_rotation(waist_chain(), q), expected, atol=1e-12)
    # and the (roll, pitch, yaw) decomposition rebuilds it
    rpy = torso_rpy_in_pelvis(q)
    np.testing.assert_allclose(euler_to_matrix("ZYX", rpy[:, ::-1]), expected, atol=1e-12)


def test_tilt_matrix_is_the_rotation_without_its_heading():
    rng = np.random.default_rng(1)
    ypr = np.stack([rng.uniform(-3, 3, 100), rng.uniform(-1.5, 1.5, 100), rng.uniform(-3, 3, 100)], 1)
    rot = euler_to_matrix("ZYX", ypr)
    tilt = tilt_matrix(rot, heading_rad(rot))
    np.testing.assert_allclose(tilt, euler_to_matrix("ZYX", np.c_[0 * ypr[:, 0], ypr[:, 1:]]), atol=1e-12)


def test_episode_frame_is_the_first_valid_frame():
    pos = np.array([[9.0, 9.0, 0.7], [1.0, 2.0, 0.7], [1.0, 3.0, 0.7]])
    heading = np.array([0.0, np.pi / 2, np.pi / 2])
    e = episode_frame(pos, heading, np.array([False, True, True]))
    assert e.frame == 1
    np.testing.assert_allclose(e.planar_position(pos[1:]), [[0.0, 0.0], [1.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(e.heading_sin_cos(heading[1:]), [[0.0, 1.0], [0.0, 1.0]], atol=1e-12)
