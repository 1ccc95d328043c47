"""Analytic robot trajectories for the UWBC tests (every expected label is known in closed form)."""

from __future__ import annotations

import numpy as np

from wbdata.motion import RobotMotion
from wbdata.robot import g1
from wbdata.rotations import euler_to_matrix, matrix_to_quat_wxyz

FPS = 50.0


def rotation_zyx(yaw, pitch, roll) -> np.ndarray:
    """(T, 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll) (scipy)."""
    yaw, pitch, roll = np.broadcast_arrays(np.asarray(yaw, float), np.asarray(pitch, float), np.asarray(roll, float))
    return euler_to_matrix("ZYX", np.stack([yaw, pitch, roll], axis=-1))


def motion(pos_world_m, rot_world, joint_pos_rad=None, fps=FPS, frame_valid=None, **kwargs) -> RobotMotion:
    """A RobotMotion from world pelvis positions (T, 3), rotations (T, 3, 3) and optional joints (T, 29)."""
    pos = np.asarray(pos_world_m, float)
    q = np.zeros((len(pos), 29)) if joint_pos_rad is None else joint_pos_rad
    return RobotMotion(pos, matrix_to_quat_wxyz(rot_world), q, fps, frame_valid=frame_valid, **kwargs)


def walk(
    num_frames=200,
    speed_m_s=0.4,
    travel_dir_rad=0.7,
    heading_rad=0.7,
    height_m=0.78,
    start_xy=(1.5, -2.0),
    yaw_rate_rad_s=0.0,
    pitch_rad=0.0,
    roll_rad=0.0,
    fps=FPS,
    joint_pos_rad=None,
) -> RobotMotion:
    """Constant-velocity travel along ``travel_dir_rad`` (world) at ``speed_m_s`` with the pelvis heading
    ``heading_rad + yaw_rate_rad_s t`` and a constant tilt (pitch, roll)."""
    t = np.arange(num_frames) / fps
    pos = np.zeros((num_frames, 3))
    pos[:, 0] = start_xy[0] + speed_m_s * np.cos(travel_dir_rad) * t
    pos[:, 1] = start_xy[1] + speed_m_s * np.sin(travel_dir_rad) * t
    pos[:, 2] = height_m
    rot = rotation_zyx(heading_rad + yaw_rate_rad_s * t, np.full(num_frames, pitch_rad), np.full(num_frames, roll_rad))
    return motion(pos, rot, joint_pos_rad, fps)


def random_joint_motion(num_frames=120, seed=0, fps=FPS) -> RobotMotion:
    """A smooth but non-trivial whole-body motion: random root path and joint sinusoids within the G1 limits."""
    from wbdata.robot import g1

    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    limits = np.array([j.position_limits_rad for j in g1().actuated_joints])
    mid, half = limits.mean(axis=1), 0.4 * (limits[:, 1] - limits[:, 0]) / 2
    freq = rng.uniform(0.2, 1.5, size=29)
    phase = rng.uniform(0, 2 * np.pi, size=29)
    q = mid + half * np.sin(2 * np.pi * freq * t[:, None] + phase)
    pos = np.stack([0.3 * t + 0.1 * np.sin(t), 0.2 * np.sin(0.7 * t), 0.75 + 0.03 * np.sin(2 * t)], axis=1)
    rot = rotation_zyx(0.4 * np.sin(0.5 * t) + 1.0, 0.1 * np.sin(1.3 * t), 0.05 * np.cos(0.9 * t))
    return motion(pos, rot, q, fps)


def synthetic_arm_motion(num_frames: int, fps: float, seed: int) -> RobotMotion:
    """A smooth motion of both arms (sums of 3 sinusoids per joint, within the joint limits; legs and waist still),
    exercising the gate. Not a physical demonstration."""
    rng = np.random.default_rng(seed)
    limits = np.array([j.position_limits_rad for j in g1().actuated_joints])
    centre, half = limits.mean(axis=1), 0.45 * (limits[:, 1] - limits[:, 0])
    t = np.arange(num_frames)[:, None, None] / fps
    freq_hz = rng.uniform(0.1, 1.0, size=(1, 29, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(1, 29, 3))
    q = centre + half * np.sin(2 * np.pi * freq_hz * t + phase).mean(axis=2)
    q[:, :15] = 0.0
    return RobotMotion(
        root_pos_world_m=np.tile([0.0, 0.0, 0.79], (num_frames, 1)),
        root_quat_world_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (num_frames, 1)),
        joint_pos_rad=q,
        fps=fps,
        source={"synthetic": "tests.uwbc.helpers.synthetic_arm_motion"},
    )
