"""Joint-trajectory smoothing that removes IK jitter without ever leaving the joint position or velocity limits.

Three steps, each a pure function:

1. :func:`lowpass_zero_phase`: a Butterworth low-pass run forwards and backwards (``scipy.signal.sosfiltfilt``),
   so it adds no lag; ``cutoff_hz`` sits above the band of genuine whole-body motion and below IK jitter.
2. :func:`clamp_deviation`: the smoothed trajectory stays within ``max_deviation_rad`` of the input, so a genuine
   fast movement that the low-pass would flatten is kept (bounded deviation, by construction).
3. :func:`project_to_limits`: onto the set {lower <= q <= upper, |q[t+1] - q[t]| <= v * dt}. That set is convex;
   a forward pass (clamp each frame into the box and into reach of the previous frame) and a backward pass (the
   same from the end) each land in it, and so does their average, which is symmetric in time (no lag). The passes
   are a short loop over frames vectorised over joints; they are skipped when the trajectory is already feasible.
   If the input itself is feasible, step 3 keeps the deviation bound of step 2 (each pass moves a frame only
   towards the previous frame's reach, which a feasible input within the bound also satisfies).

Parameters: ``schemas/retarget/artifacts.yaml`` section ``smoothing``. Units: rad, rad/s, Hz; q is (T, N) with
frames on axis 0 (any joint order; the limits follow it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from pydantic import Field
from scipy.signal import butter, sosfiltfilt

from wbdata.errors import MotionValidationError
from wbdata.retarget.artifact_params import resolve_params
from wbdata.retarget.contacts import check_fps
from wbdata.schema import Contract

#: The velocity projection aims this fraction below each limit, so that float rounding in the passes and their
#: average can never push a step over the true limit (a margin of ~1e-10 rad/frame; no physical meaning).
_VELOCITY_ROUNDING_MARGIN = 1e-9


class SmoothingParams(Contract):
    """See ``schemas/retarget/artifacts.yaml`` (section ``smoothing``)."""

    cutoff_hz: Annotated[float, Field(gt=0.0)]
    filter_order: Annotated[int, Field(ge=1, le=10)]
    max_deviation_rad: Annotated[float, Field(ge=0.0)]


def smoothing_params(params: SmoothingParams | Mapping[str, Any] | None = None) -> SmoothingParams:
    return resolve_params(SmoothingParams, params, section="smoothing")


def lowpass_zero_phase(q_rad: np.ndarray, fps: float, cutoff_hz: float, order: int) -> np.ndarray:
    """(T, N) zero-phase Butterworth low-pass of (T, N) along frames; a copy when cutoff >= Nyquist or T < 3.

    Edges: odd extension (keeps end values and slopes) over three periods of the cutoff (scipy's default of a few
    filter orders is too short for a low cutoff: the edge error halves), shortened to the clip for short clips.
    """
    num_frames = q_rad.shape[0]
    if cutoff_hz >= 0.5 * fps or num_frames < 3:
        return q_rad.copy()
    sos = butter(order, cutoff_hz, btype="low", fs=fps, output="sos")
    padlen = min(int(np.ceil(3.0 * fps / cutoff_hz)), num_frames - 1)
    return sosfiltfilt(sos, q_rad, axis=0, padtype="odd", padlen=padlen)


def clamp_deviation(q_rad: np.ndarray, reference_rad: np.ndarray, max_deviation_rad: float) -> np.ndarray:
    """(T, N) ``q_rad`` moved to within ``max_deviation_rad`` of ``reference_rad`` (elementwise)."""
    return reference_rad + np.clip(q_rad - reference_rad, -max_deviation_rad, max_deviation_rad)


def _clamp_pass(x: np.ndarray, lower: np.ndarray, upper: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Forward pass: out[0] = x[0]; out[t] = x[t] clamped into [out[t-1] - step, out[t-1] + step] (x in the box)."""
    out = np.empty_like(x)
    prev = out[0] = x[0]
    for t in range(1, len(x)):  # the recurrence is sequential in t; each step is vectorised over joints
        prev = out[t] = np.minimum(np.maximum(x[t], prev - step), prev + step)
    return out


def project_to_limits(
    q_rad: np.ndarray, lower_rad: np.ndarray, upper_rad: np.ndarray, max_step_rad: np.ndarray
) -> np.ndarray:
    """(T, N) a trajectory inside [lower, upper] whose per-frame steps are at most ``max_step_rad`` (N,).

    Box clip, then (only if some step is too large) the average of a forward and a backward clamping pass.
    """
    x = np.minimum(np.maximum(q_rad, lower_rad), upper_rad)
    if len(x) < 2 or np.all(np.abs(np.diff(x, axis=0)) <= max_step_rad):
        return x
    forward = _clamp_pass(x, lower_rad, upper_rad, max_step_rad)
    backward = _clamp_pass(x[::-1], lower_rad, upper_rad, max_step_rad)[::-1]
    # Both passes are feasible and the feasible set is convex, so the average is feasible; clip guards rounding.
    return np.minimum(np.maximum(0.5 * (forward + backward), lower_rad), upper_rad)


def _check_inputs(q_rad, lower_rad, upper_rad, velocity_limit_rad_s):
    q = np.asarray(q_rad, dtype=np.float64)
    if q.ndim != 2 or q.shape[0] < 1:
        raise MotionValidationError(f"q_rad: expected shape (T, N), got {q.shape}")
    bad = ~np.isfinite(q)
    if bad.any():
        frame, joint = (int(i) for i in np.argwhere(bad)[0])
        raise MotionValidationError(f"q_rad: non-finite value at frame {frame}, joint {joint}")
    n = q.shape[1]
    out = []
    for name, value in (
        ("lower_rad", lower_rad),
        ("upper_rad", upper_rad),
        ("velocity_limit_rad_s", velocity_limit_rad_s),
    ):
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (n,):
            raise MotionValidationError(f"{name}: expected shape ({n},), got {arr.shape}")
        if np.isnan(arr).any():
            raise MotionValidationError(f"{name}: NaN at joint {int(np.argmax(np.isnan(arr)))}")
        out.append(arr)
    lower, upper, velocity = out
    if np.any(lower > upper):
        raise MotionValidationError(f"lower_rad > upper_rad at joint {int(np.argmax(lower > upper))}")
    if np.any(velocity <= 0):
        raise MotionValidationError(
            f"velocity_limit_rad_s: expected > 0, found <= 0 at joint {int(np.argmax(velocity <= 0))}"
        )
    return q, lower, upper, velocity


def smooth_joint_trajectory(
    q_rad: np.ndarray,
    fps: float,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
    velocity_limit_rad_s: np.ndarray,
    params: SmoothingParams | Mapping[str, Any] | None = None,
) -> np.ndarray:
    """(T, N) smoothed joint positions, rad, within the position and velocity limits.

    Args:
        q_rad: (T, N) joint positions, rad.
        fps: sample rate, Hz.
        lower_rad, upper_rad: (N,) position limits, rad.
        velocity_limit_rad_s: (N,) speed limits, rad/s (> 0; ``inf`` for none).
        params: :class:`SmoothingParams`, a partial override mapping, or None (packaged defaults).

    Guarantees: ``lower <= out <= upper`` and ``|out[t+1] - out[t]| * fps <= velocity_limit`` exactly (float
    comparison) for every frame and joint; for an input inside those limits, ``|out - q| <= max_deviation_rad``.

    Raises:
        MotionValidationError: bad shapes, non-finite q, inconsistent limits, bad fps.
    """
    q, lower, upper, velocity = _check_inputs(q_rad, lower_rad, upper_rad, velocity_limit_rad_s)
    fps = check_fps(fps)
    p = smoothing_params(params)
    smooth = lowpass_zero_phase(q, fps, p.cutoff_hz, p.filter_order)
    smooth = clamp_deviation(smooth, q, p.max_deviation_rad)
    max_step = velocity / fps * (1.0 - _VELOCITY_ROUNDING_MARGIN)
    return project_to_limits(smooth, lower, upper, max_step)
