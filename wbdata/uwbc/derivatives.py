"""Time derivatives of a reference trajectory, as the UWBC spec defines them, and the validity of each derivative.

- Linear quantities (positions, joint angles): central differences inside, one-sided first-order differences at the
  two ends (``numpy.gradient`` with ``edge_order=1`` does exactly this).
- Angular velocity: from the quaternion log of the relative rotation ``R(t-1)^T R(t+1)`` over ``2 dt`` inside,
  ``R(0)^T R(1)`` and ``R(T-2)^T R(T-1)`` over ``dt`` at the ends. The result is in the body frame; it is exact for
  a constant angular velocity, whether constant in the world or in the body frame.
- No smoothing (the labels' metadata records ``smoothing: none``).

A derivative at frame t is valid only when every frame its stencil touches is valid, and t itself is valid.
"""

from __future__ import annotations

import numpy as np

from wbdata.rotations import quat_log_wxyz, quat_relative_wxyz


def _check_frames(num_frames: int) -> None:
    if num_frames < 2:
        raise ValueError(f"a time derivative needs at least 2 frames, got {num_frames}")


def time_derivative(values: np.ndarray, fps: float) -> np.ndarray:
    """(T, ...) samples at ``fps`` Hz -> (T, ...) derivative per second (central inside, one-sided at the ends)."""
    values = np.asarray(values, dtype=np.float64)
    _check_frames(values.shape[0])
    return np.gradient(values, 1.0 / fps, axis=0, edge_order=1)


def angular_velocity_body_rad_s(quat_world_wxyz: np.ndarray, fps: float) -> np.ndarray:
    """Body-frame angular velocity of a rotation track.

    Args:
        quat_world_wxyz: (T, 4) unit quaternions R(t) (body -> world), sampled at ``fps`` Hz.
        fps: sample rate, Hz.

    Returns:
        (T, 3) angular velocity in the body frame, rad/s: log(R(t-1)^T R(t+1)) / (2 dt) inside, one-sided at the
        ends. The world-frame angular velocity is R(t) times it.
    """
    q = np.asarray(quat_world_wxyz, dtype=np.float64)
    _check_frames(q.shape[0])
    dt = 1.0 / fps
    out = np.empty((q.shape[0], 3))
    out[1:-1] = quat_log_wxyz(quat_relative_wxyz(q[:-2], q[2:])) / (2.0 * dt)
    ends = quat_log_wxyz(quat_relative_wxyz(q[[0, -2]], q[[1, -1]])) / dt
    out[0], out[-1] = ends[0], ends[1]
    return out


def derivative_valid(frame_valid: np.ndarray) -> np.ndarray:
    """(T,) bool: frames whose difference stencil (t-1, t, t+1 inside; t, t+1 / t-1, t at the ends) is all valid."""
    valid = np.asarray(frame_valid, dtype=bool)
    _check_frames(valid.shape[0])
    out = valid.copy()
    out[1:] &= valid[:-1]
    out[:-1] &= valid[1:]
    return out
