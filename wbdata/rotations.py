"""Rotation helpers, vectorised over leading axes. Quaternions are wxyz (scalar first) unless a name says xyzw.

Thin wrappers over ``scipy.spatial.transform.Rotation`` (the library does the math); they exist so that the rest
of the code never has to remember scipy's scalar-last default.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def _flat(q: np.ndarray, width: int) -> tuple[np.ndarray, tuple[int, ...]]:
    q = np.asarray(q, dtype=np.float64)
    return q.reshape(-1, width), q.shape[:-1]


def quat_wxyz_to_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3, 3) rotation matrices."""
    flat, lead = _flat(quat_wxyz, 4)
    return Rotation.from_quat(flat, scalar_first=True).as_matrix().reshape(*lead, 3, 3)


def matrix_to_quat_wxyz(matrix: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions wxyz with w >= 0."""
    m = np.asarray(matrix, dtype=np.float64)
    lead = m.shape[:-2]
    q = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat(scalar_first=True, canonical=True)
    return q.reshape(*lead, 4)


def quat_xyzw_to_wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    """Reorder scalar-last quaternions (pinocchio, GMR pkl, PICO stream) to wxyz."""
    q = np.asarray(quat_xyzw, dtype=np.float64)
    return np.concatenate([q[..., 3:4], q[..., 0:3]], axis=-1)


def quat_wxyz_to_xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """Reorder wxyz quaternions to scalar-last."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def quat_multiply_wxyz(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of wxyz quaternions, broadcasting over leading axes."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_normalize_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """Unit-normalise quaternions; raises ValueError on a zero-norm quaternion."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise ValueError("zero-norm quaternion")
    return q / norm


def axis_angle_to_matrix(axis_angle: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (rad) -> (..., 3, 3)."""
    flat, lead = _flat(axis_angle, 3)
    return Rotation.from_rotvec(flat).as_matrix().reshape(*lead, 3, 3)


def matrix_to_axis_angle(matrix: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) rotation vectors (rad), angle in [0, pi]."""
    m = np.asarray(matrix, dtype=np.float64)
    lead = m.shape[:-2]
    return Rotation.from_matrix(m.reshape(-1, 3, 3)).as_rotvec().reshape(*lead, 3)


def euler_to_matrix(axes: str, angles_rad: np.ndarray) -> np.ndarray:
    """Intrinsic Euler angles (uppercase scipy axes, e.g. 'ZYX' for R = Rz Ry Rx) -> (..., 3, 3)."""
    flat, lead = _flat(angles_rad, len(axes))
    return Rotation.from_euler(axes, flat).as_matrix().reshape(*lead, 3, 3)


def rpy_to_matrix(rpy_rad: np.ndarray) -> np.ndarray:
    """(..., 3) URDF fixed-axis roll, pitch, yaw (rad) -> (..., 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll)."""
    rpy = np.asarray(rpy_rad, dtype=np.float64)
    return euler_to_matrix("ZYX", rpy[..., ::-1])


def slerp_wxyz(times_s: np.ndarray, quat_wxyz: np.ndarray, new_times_s: np.ndarray) -> np.ndarray:
    """Spherical interpolation of one quaternion track (T, 4) wxyz sampled at ``times_s`` onto ``new_times_s``.

    ``new_times_s`` must lie inside [times_s[0], times_s[-1]].
    """
    rot = Rotation.from_quat(np.asarray(quat_wxyz, dtype=np.float64), scalar_first=True)
    out = Slerp(np.asarray(times_s, dtype=np.float64), rot)(np.asarray(new_times_s, dtype=np.float64))
    return out.as_quat(scalar_first=True, canonical=True)


def heading_rad(rotation_world: np.ndarray) -> np.ndarray:
    """Heading psi = atan2(R[1,0], R[0,0]) of (..., 3, 3) world rotations (yaw of the projected x axis)."""
    r = np.asarray(rotation_world)
    return np.arctan2(r[..., 1, 0], r[..., 0, 0])
