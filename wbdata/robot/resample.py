"""A RobotMotion resampled to another uniform rate (labels at the controllers' rate, e.g. 50 Hz).

Output frame k is at time k / fps_hz on the motion's own clock (t = 0 at its first frame) and covers the source's
time span. Positions and joint angles are interpolated linearly (joint angles then clipped to the embedded G1's
position limits, which a linear blend of two in-limit values only leaves by rounding), the pelvis orientation by
SLERP, hand joints linearly (clipped to [0, 1] where their unit is ``normalized``), and a frame is valid only when
every source frame it blends is valid. The interpolation is the capture resampler's
(:func:`wbdata.capture.resample.resample_uniform`), so human and robot motions are resampled the same way.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from wbdata.capture.resample import resample_uniform
from wbdata.errors import WbdataError
from wbdata.motion import RobotMotion
from wbdata.robot.description import g1

#: ``RobotMotion.source`` key recording a resampling.
RESAMPLED_KEY = "resampled"


@lru_cache(maxsize=1)
def _g1_position_limits_rad() -> tuple[np.ndarray, np.ndarray]:
    """(29,) lower and upper position limits of the embedded G1, SDK order."""
    joints = [g1().joint(name) for name in g1().actuated_joint_names]
    lower = np.array([j.position_limits_rad[0] for j in joints])
    upper = np.array([j.position_limits_rad[1] for j in joints])
    return lower, upper


def resample_robot_motion(motion: RobotMotion, fps_hz: float) -> RobotMotion:
    """``motion`` resampled to ``fps_hz`` (the same object when it is already at that rate).

    Raises:
        WbdataError: a non-positive or non-finite rate, or a motion too short to give 2 frames at that rate.
    """
    fps_hz = float(fps_hz)
    if not np.isfinite(fps_hz) or fps_hz <= 0:
        raise WbdataError(f"resample: fps must be a positive number, got {fps_hz!r}")
    if abs(fps_hz - motion.fps) <= 1e-9 * motion.fps:
        return motion
    channels = {"root_pos": motion.root_pos_world_m, "joints": motion.joint_pos_rad}
    if motion.hand_joint_pos is not None:
        channels["hand"] = motion.hand_joint_pos
    out = resample_uniform(
        np.arange(motion.num_frames) / motion.fps,
        fps_hz,
        positions=channels,
        quaternions_wxyz={"root_quat": motion.root_quat_world_wxyz},
        flags={"valid": motion.frame_valid},
    )
    if out.num_frames < 2:
        raise WbdataError(
            f"resample: {motion.num_frames} frames at {motion.fps:g} Hz give fewer than 2 frames at {fps_hz:g} Hz"
        )
    lower, upper = _g1_position_limits_rad()
    hand = out.positions.get("hand")
    if hand is not None:
        normalized = np.array([u == "normalized" for u in motion.hand_joint_units])
        hand[:, normalized] = np.clip(hand[:, normalized], 0.0, 1.0)
    source = dict(motion.source)
    source[RESAMPLED_KEY] = {
        "from_fps": motion.fps,
        "to_fps": fps_hz,
        "positions": "linear",
        "rotations": "slerp",
        "joint_angles": "linear, clipped to the G1 position limits",
    }
    return RobotMotion(
        root_pos_world_m=out.positions["root_pos"],
        root_quat_world_wxyz=out.quaternions_wxyz["root_quat"],
        joint_pos_rad=np.clip(out.positions["joints"], lower, upper),
        fps=fps_hz,
        frame_valid=out.flags["valid"],
        hand_joint_pos=hand,
        hand_joint_names=motion.hand_joint_names,
        hand_joint_units=motion.hand_joint_units,
        hand_model=motion.hand_model,
        source=source,
    )
