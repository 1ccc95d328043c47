"""Resampling a RobotMotion to another rate (wbdata/robot/resample.py)."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.errors import WbdataError
from wbdata.motion import RobotMotion
from wbdata.robot import g1
from wbdata.robot.resample import RESAMPLED_KEY, resample_robot_motion
from wbdata.rotations import euler_to_matrix, matrix_to_quat_wxyz


def _motion(num, fps, *, yaw_rate=0.8, valid=None, hand=False):
    t = np.arange(num) / fps
    pos = np.stack([0.4 * t, -0.1 * t, 0.75 + 0.0 * t], axis=1)
    rot = euler_to_matrix("ZYX", np.stack([yaw_rate * t, 0.1 + 0 * t, 0 * t], axis=-1))
    limits = np.array([j.position_limits_rad for j in g1().actuated_joints])
    q = limits[:, 0] + (limits[:, 1] - limits[:, 0]) * (0.5 + 0.4 * np.sin(t))[:, None]
    kwargs = {}
    if hand:
        kwargs = {
            "hand_joint_pos": np.stack([t / t[-1], 1 - t / t[-1]], axis=1),
            "hand_joint_names": ("a", "b"),
            "hand_joint_units": ("normalized", "rad"),
            "hand_model": "custom",
        }
    return RobotMotion(pos, matrix_to_quat_wxyz(rot), q, fps, frame_valid=valid, **kwargs)


def test_linear_and_constant_rate_motions_resample_exactly():
    src = _motion(121, 120.0)  # 1 s at 120 Hz
    out = resample_robot_motion(src, 50.0)
    assert out.fps == 50.0 and out.num_frames == 51
    t = np.arange(51) / 50.0
    np.testing.assert_allclose(out.root_pos_world_m[:, 0], 0.4 * t, atol=1e-12)
    rot = euler_to_matrix("ZYX", np.stack([0.8 * t, 0.1 + 0 * t, 0 * t], axis=-1))
    want = matrix_to_quat_wxyz(rot)
    dots = np.abs(np.sum(out.root_quat_world_wxyz * want, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)  # SLERP of a constant-rate rotation is exact
    assert out.source[RESAMPLED_KEY]["from_fps"] == 120.0


def test_joint_angles_stay_within_limits_and_frames_blend_validity():
    valid = np.ones(61, bool)
    valid[30] = False
    src = _motion(61, 60.0, valid=valid, hand=True)
    out = resample_robot_motion(src, 50.0)
    limits = np.array([j.position_limits_rad for j in g1().actuated_joints])
    assert (out.joint_pos_rad >= limits[:, 0]).all() and (out.joint_pos_rad <= limits[:, 1]).all()
    times = np.arange(out.num_frames) / 50.0
    near_bad = np.abs(times - 30 / 60.0) < 1 / 60.0
    assert not out.frame_valid[near_bad].any() and out.frame_valid[~near_bad].all()
    assert out.hand_joint_pos[:, 0].min() >= 0.0 and out.hand_joint_pos[:, 0].max() <= 1.0
    assert out.hand_joint_units == ("normalized", "rad")


def test_same_rate_is_the_same_motion_and_bad_rates_are_refused():
    src = _motion(10, 50.0)
    assert resample_robot_motion(src, 50.0) is src
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(WbdataError, match="positive"):
            resample_robot_motion(src, bad)
    with pytest.raises(WbdataError, match="fewer than 2 frames"):
        resample_robot_motion(_motion(3, 100.0), 10.0)
