"""Rotation helpers, vectorised over leading axes. Quaternions are wxyz (scalar first) unless a name says xyzw.

Mostly thin wrappers over ``scipy.spatial.transform.Rotation`` (the library does the math); they exist so that the
rest of the code never has to remember scipy's scalar-last default. The closed forms marked "fast path" skip
scipy's per-call normalisation for inputs already known to be unit / orthonormal (the per-frame label and
resampling paths; their speed-ups are measured in ``benchmarks/``). Every rotation helper of the package lives here
(the UWBC heading, episode and tilt frames are in :mod:`wbdata.uwbc.kinematics`).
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


def unit_quat_wxyz_to_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) *unit* wxyz quaternions -> (..., 3, 3) rotation matrices (fast path: the closed form, ~3x faster than
    scipy on 10^5 frames, with no normalisation: the inputs must already be unit, e.g. a validated RobotMotion)."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    out = np.empty((*q.shape[:-1], 3, 3))
    out[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    out[..., 0, 1] = 2.0 * (xy - wz)
    out[..., 0, 2] = 2.0 * (xz + wy)
    out[..., 1, 0] = 2.0 * (xy + wz)
    out[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    out[..., 1, 2] = 2.0 * (yz - wx)
    out[..., 2, 0] = 2.0 * (xz - wy)
    out[..., 2, 1] = 2.0 * (yz + wx)
    out[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return out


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


def quat_conjugate_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) conjugate (w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quat_relative_wxyz(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """conj(a) * b of unit wxyz quaternions (broadcasting): the rotation R_a^T R_b, b in the frame of a."""
    return quat_multiply_wxyz(quat_conjugate_wxyz(a), b)


def quat_log_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) unit wxyz quaternions -> (..., 3) rotation vectors (axis * angle, rad) of the shortest rotation.

    Fast path: the closed form on a numpy quaternion product, without building (and re-normalising) a scipy
    Rotation of the whole batch; exact near the identity (angle / |v| -> 2 / w).
    """
    q = np.asarray(quat_wxyz, dtype=np.float64)
    sign = np.where(q[..., 0] < 0.0, -1.0, 1.0)
    w = q[..., 0] * sign
    v = q[..., 1:] * sign[..., None]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, w)
    small = n < 1e-9  # w > 0.7 there
    scale = np.where(small, 2.0 / np.where(small, w, 1.0), angle / np.where(small, 1.0, n))
    return v * scale[..., None]


def quat_continuous_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """(T, ..., 4) quaternions with signs flipped so that consecutive samples have a non-negative dot product."""
    quat = np.array(quat_wxyz, dtype=np.float64)
    dots = np.sum(quat[1:] * quat[:-1], axis=-1)
    flips = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
    quat[1:] *= flips[..., None]
    return quat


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


def matrix_to_rpy(matrix: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) (roll, pitch, yaw), rad, with R = Rz(yaw) Ry(pitch) Rx(roll), pitch in
    [-pi/2, pi/2]. Fast path: the closed form (scipy's ``as_euler`` re-orthonormalises every matrix first, which
    exact rotations do not need)."""
    r = np.asarray(matrix, dtype=np.float64)
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = np.arcsin(np.clip(-r[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation_angle_rad(rot_a: np.ndarray, rot_b: np.ndarray) -> np.ndarray:
    """(...) angle of the relative rotation R_a^T R_b of (..., 3, 3) rotation matrices, rad in [0, pi]."""
    rel = np.swapaxes(np.asarray(rot_a, dtype=np.float64), -1, -2) @ np.asarray(rot_b, dtype=np.float64)
    lead = rel.shape[:-2]
    if rel.size == 0:
        return np.zeros(lead)
    return Rotation.from_matrix(rel.reshape(-1, 3, 3)).magnitude().reshape(lead)


def slerp_pairs_wxyz(quat_a_wxyz: np.ndarray, quat_b_wxyz: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Spherical interpolation from ``a`` (weight 0) to ``b`` (weight 1) of unit wxyz quaternions, pair by pair.

    Fast path, vectorised over any leading axes (``weight`` broadcasts against ``(..., 1)``); takes the shorter arc
    (q and -q are the same rotation) and falls back to normalised lerp where the two rotations are closer than
    ~1e-6 rad. Returns unit quaternions.
    """
    q0 = np.asarray(quat_a_wxyz, dtype=np.float64)
    q1 = np.asarray(quat_b_wxyz, dtype=np.float64)
    w = np.asarray(weight, dtype=np.float64)
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-6
    safe = np.where(small, 1.0, sin_theta)
    w0 = np.where(small, 1.0 - w, np.sin((1.0 - w) * theta) / safe)
    w1 = np.where(small, w, np.sin(w * theta) / safe)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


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


def axis_rotation_matrix(axis: str, angle_rad: np.ndarray) -> np.ndarray:
    """(..., 3, 3) right-handed rotations by ``angle_rad`` (...,) about the "X", "Y" or "Z" axis.

    Fast path (cos/sin written into the matrix, no scipy round trip): a BVH file applies one per channel per frame.
    """
    a = "XYZ".index(axis)
    i, k = (a + 1) % 3, (a + 2) % 3
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    m = np.zeros(np.shape(angle_rad) + (3, 3))
    m[..., a, a] = 1.0
    m[..., i, i] = c
    m[..., k, k] = c
    m[..., i, k] = -s
    m[..., k, i] = s
    return m
