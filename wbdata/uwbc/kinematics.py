"""What the UWBC labels need from the robot: pelvis heading, heading and episode frames, pelvis tilt, and the
orientation of the torso relative to the pelvis from the waist joint rotations of the embedded G1 model.

Everything is vectorised over frames with numpy (no per-frame pinocchio calls). Conventions (UWBC spec):

- heading psi = atan2(R[1,0], R[0,0]) of the pelvis world rotation R;
- heading frame H(t): the pelvis ground projection, axes rotated about world z by psi(t);
- episode frame E: H at the first valid frame;
- roll, pitch, yaw mean R = Rz(yaw) Ry(pitch) Rx(roll) (so the heading is the yaw of that decomposition).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbdata.robot.description import RobotDescription, g1
from wbdata.rotations import matrix_to_quat_wxyz, matrix_to_rpy, quat_multiply_wxyz, unit_quat_wxyz_to_matrix
from wbdata.skeleton import g1_joint_names


def rotate_into_heading(vec_world: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(T, 3) world vectors -> the same vectors expressed in the heading frame of heading angles ``heading`` (T,):
    Rz(-psi) v."""
    c, s = np.cos(heading), np.sin(heading)
    x, y = vec_world[:, 0], vec_world[:, 1]
    return np.stack([c * x + s * y, -s * x + c * y, vec_world[:, 2]], axis=1)


def tilt_matrix(rot_world: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(T, 3, 3) pelvis orientation relative to its heading frame, R_H^T R = Ry(pitch) Rx(roll)."""
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    out = np.empty_like(rot_world)
    out[:, 0] = c * rot_world[:, 0] + s * rot_world[:, 1]
    out[:, 1] = -s * rot_world[:, 0] + c * rot_world[:, 1]
    out[:, 2] = rot_world[:, 2]
    return out


@dataclass(frozen=True)
class EpisodeFrame:
    """The episode frame E: the pelvis heading frame at frame ``frame``.

    Attributes:
        frame: the frame index E is taken at (the first valid frame).
        origin_world_m: (2,) E's origin in the world: the pelvis ground projection (x, y), m.
        heading_world_rad: E's heading psi_0 in the world, rad.
    """

    frame: int
    origin_world_m: np.ndarray
    heading_world_rad: float

    def planar_position(self, pos_world_m: np.ndarray) -> np.ndarray:
        """(T, 2+) world positions -> (T, 2) planar positions in E, m."""
        d = pos_world_m[:, :2] - self.origin_world_m
        c, s = np.cos(self.heading_world_rad), np.sin(self.heading_world_rad)
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)

    def heading_sin_cos(self, heading_world_rad: np.ndarray) -> np.ndarray:
        """(T,) world headings -> (T, 2) (sin, cos) of the heading measured in E."""
        rel = heading_world_rad - self.heading_world_rad
        return np.stack([np.sin(rel), np.cos(rel)], axis=1)


def episode_frame(root_pos_world_m: np.ndarray, heading: np.ndarray, frame_valid: np.ndarray) -> EpisodeFrame:
    """E at the first valid frame (frame 0 unless the motion starts with untracked frames)."""
    first = int(np.argmax(frame_valid)) if np.any(frame_valid) else 0
    return EpisodeFrame(first, np.array(root_pos_world_m[first, :2], dtype=np.float64), float(heading[first]))


# ---------------------------------------------------------------------------------------------- waist chain


@dataclass(frozen=True, eq=False)
class JointChain:
    """The rotations of a serial chain of the robot model from a base link to an end link.

    R_base_end(q) = prod_k [origin_rot_k Rot(axis_k, q[joint_columns_k])] end_rot

    Attributes:
        base_link, end_link: link names.
        joint_names: (K,) revolute joints base -> end.
        joint_columns: (K,) their columns in an SDK-order (T, 29) joint array.
        origin_rot: (K, 3, 3) each revolute joint's frame at q = 0 in the previous joint's child frame (the base
            link for the first), fixed joints before it folded in.
        axis: (K, 3) unit joint axes in their child frames.
        end_rot: (3, 3) fixed rotation from the last revolute joint's child frame to the end link.
        origin_quat: (K, 4), end_quat: (4,): the same fixed rotations as unit wxyz quaternions.
    """

    base_link: str
    end_link: str
    joint_names: tuple[str, ...]
    joint_columns: np.ndarray
    origin_rot: np.ndarray
    axis: np.ndarray
    end_rot: np.ndarray
    origin_quat: np.ndarray
    end_quat: np.ndarray


def joint_chain(description: RobotDescription, base_link: str, end_link: str) -> JointChain:
    """The chain ``base_link`` -> ``end_link`` of ``description`` (raises KeyError if end is not below base)."""
    path = description.joint_path(base_link, end_link)
    sdk = g1_joint_names()
    names, columns, origins, axes = [], [], [], []
    pending = np.eye(3)
    for joint in path:
        pending = pending @ joint.origin.rotation_matrix()
        if joint.type == "revolute":
            names.append(joint.name)
            columns.append(sdk.index(joint.name))
            origins.append(pending)
            axes.append(np.asarray(joint.axis, dtype=np.float64))
            pending = np.eye(3)
    origin_rot = np.array(origins).reshape(-1, 3, 3)
    return JointChain(
        base_link,
        end_link,
        tuple(names),
        np.array(columns, dtype=np.int64),
        origin_rot,
        np.array(axes).reshape(-1, 3),
        pending,
        matrix_to_quat_wxyz(origin_rot).reshape(-1, 4),
        matrix_to_quat_wxyz(pending),
    )


def waist_chain(description: RobotDescription | None = None) -> JointChain:
    """The pelvis -> torso_link chain (waist yaw, roll, pitch on the G1), frame roles ``pelvis`` and ``torso``."""
    description = description or g1()
    return joint_chain(description, description.frame("pelvis"), description.frame("torso"))


def chain_quat_wxyz(chain: JointChain, joint_pos_rad: np.ndarray) -> np.ndarray:
    """(T, 29) SDK-order joint positions -> (T, 4) unit wxyz rotation of the end link in the base link.

    Composed as quaternions (a few (T,) array products per joint) rather than (T, 3, 3) matrix products: 5x
    fewer operations over the frames (benchmarks/labels.py).
    """
    q = np.asarray(joint_pos_rad, dtype=np.float64)
    out = np.zeros((q.shape[0], 4))
    out[:, 0] = 1.0
    for origin, axis, column in zip(chain.origin_quat, chain.axis, chain.joint_columns):
        half = 0.5 * q[:, column]
        joint = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1)
        out = (
            quat_multiply_wxyz(out, joint)
            if np.array_equal(origin, [1.0, 0.0, 0.0, 0.0])
            else quat_multiply_wxyz(quat_multiply_wxyz(out, origin), joint)
        )
    if not np.array_equal(chain.end_quat, [1.0, 0.0, 0.0, 0.0]):
        out = quat_multiply_wxyz(out, chain.end_quat)
    return out


def chain_rotation(chain: JointChain, joint_pos_rad: np.ndarray) -> np.ndarray:
    """(T, 29) SDK-order joint positions -> (T, 3, 3) rotation of the end link in the base link, R_base_end."""
    return unit_quat_wxyz_to_matrix(chain_quat_wxyz(chain, joint_pos_rad))


def torso_rpy_in_pelvis(joint_pos_rad: np.ndarray, chain: JointChain | None = None) -> np.ndarray:
    """(T, 29) joint positions -> (T, 3) torso_link orientation relative to the pelvis as (roll, pitch, yaw), rad,
    R_pelvis^T R_torso = Rz(yaw) Ry(pitch) Rx(roll)."""
    return matrix_to_rpy(chain_rotation(chain or waist_chain(), joint_pos_rad))


def heading_rate_rad_s(ang_vel_heading: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """(T, 3) pelvis angular velocity expressed in H(t) and (T, 3, 3) tilt R_H^T R -> (T,) heading rate psi_dot, rad/s.

    With R = Rz(psi) Ry(theta) Rx(phi) and the body rate w_b = tilt^T w_H, psi_dot = (sin phi w_b.y + cos phi w_b.z)
    / cos theta. This is not w_H.z (the world-z rate, psi_dot - phi_dot sin theta) once the pelvis rolls while
    pitched. Singular at theta = +-pi/2 (cos theta is kept away from 0).
    """
    body = np.einsum("tji,tj->ti", tilt, ang_vel_heading)
    rpy = matrix_to_rpy(tilt)
    cos_pitch = np.maximum(np.cos(rpy[:, 1]), 1e-9)
    return (np.sin(rpy[:, 0]) * body[:, 1] + np.cos(rpy[:, 0]) * body[:, 2]) / cos_pitch
