"""What a G1 can observe of itself at run time, computed from a reference motion: joint positions and velocities,
the pelvis IMU (gravity direction and angular velocity in the pelvis frame) and odometry (heading and planar
position in the episode frame E).

These are the policy inputs of a published dataset (``observation.*``); a UWBC command such as the heading or the
planar position in E (slots 6-9) or the pelvis tilt (11-12) is predictable from them, which it is not from joint
angles alone. Derivatives and frames are exactly the labeller's (wbdata/uwbc/derivatives.py, kinematics.py), so
the observation at frame t and the UWBC label at frame t describe the same state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbdata.motion import RobotMotion, frozen_array
from wbdata.rotations import heading_rad, unit_quat_wxyz_to_matrix
from wbdata.uwbc.derivatives import angular_velocity_body_rad_s, derivative_valid, time_derivative
from wbdata.uwbc.kinematics import episode_frame

#: Gravity direction in the Z-up world (unit vector; the IMU's "projected gravity").
GRAVITY_DIRECTION_WORLD = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class ObservableState:
    """The robot's observable state per frame (T frames; read-only float64 arrays).

    Attributes:
        joint_pos_rad: (T, 29) joint positions, Unitree SDK order.
        joint_vel_rad_s: (T, 29) their velocities (central differences, one-sided at the ends).
        gravity_pelvis: (T, 3) unit gravity direction expressed in the pelvis frame, R^T (0, 0, -1) (what a
            pelvis IMU's orientation estimate gives without yaw).
        ang_vel_pelvis_rad_s: (T, 3) pelvis angular velocity expressed in the pelvis frame (the gyroscope).
        heading_sin_cos_episode: (T, 2) (sin psi, cos psi) of the pelvis heading measured in E.
        pelvis_xy_episode_m: (T, 2) pelvis origin planar position in E.
        velocity_valid: (T,) bool, where the velocities' difference stencil is valid (the other fields are valid
            where the frame is, ``RobotMotion.frame_valid``).
    """

    joint_pos_rad: np.ndarray
    joint_vel_rad_s: np.ndarray
    gravity_pelvis: np.ndarray
    ang_vel_pelvis_rad_s: np.ndarray
    heading_sin_cos_episode: np.ndarray
    pelvis_xy_episode_m: np.ndarray
    velocity_valid: np.ndarray


def observable_state(motion: RobotMotion) -> ObservableState:
    """The observable state of ``motion`` (E is the labeller's: the heading frame at the first valid frame)."""
    rot_world = unit_quat_wxyz_to_matrix(motion.root_quat_world_wxyz)
    psi = heading_rad(rot_world)
    frame_e = episode_frame(motion.root_pos_world_m, psi, motion.frame_valid)
    return ObservableState(
        joint_pos_rad=frozen_array(np.asarray(motion.joint_pos_rad, np.float64)),
        joint_vel_rad_s=frozen_array(time_derivative(motion.joint_pos_rad, motion.fps)),
        gravity_pelvis=frozen_array(np.einsum("tji,j->ti", rot_world, GRAVITY_DIRECTION_WORLD)),
        ang_vel_pelvis_rad_s=frozen_array(angular_velocity_body_rad_s(motion.root_quat_world_wxyz, motion.fps)),
        heading_sin_cos_episode=frozen_array(frame_e.heading_sin_cos(psi)),
        pelvis_xy_episode_m=frozen_array(frame_e.planar_position(motion.root_pos_world_m)),
        velocity_valid=frozen_array(derivative_valid(motion.frame_valid)),
    )
