"""Foot contact detection: which foot is planted on the ground in each frame.

A foot is in contact when it is low (near the clip's own foot floor, a low percentile of its heights) and slow
(horizontal speed), with hysteresis (stricter thresholds to enter a contact than to stay in it) and minimum phase
durations (short contacts dropped, short swings filled), so the labels do not flicker on noisy captures.
Parameters: ``schemas/retarget/artifacts.yaml`` section ``contacts``.

Frames and units: Z-up world, metres, seconds. Feet are ``[left, right]`` on axis 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from pydantic import Field
from scipy.signal import savgol_filter

from wbdata.errors import MotionValidationError
from wbdata.retarget.artifact_params import resolve_params
from wbdata.schema import Contract

#: The Savitzky-Golay derivative needs at least this many samples in its window to beat central differences.
_MIN_SAVGOL_WINDOW = 5


class ContactParams(Contract):
    """See ``schemas/retarget/artifacts.yaml`` (section ``contacts``) for the meaning of each field."""

    floor_percentile: Annotated[float, Field(ge=0.0, le=100.0)]
    enter_height_m: Annotated[float, Field(ge=0.0)]
    exit_height_m: Annotated[float, Field(ge=0.0)]
    enter_speed_m_s: Annotated[float, Field(ge=0.0)]
    exit_speed_m_s: Annotated[float, Field(ge=0.0)]
    speed_window_s: Annotated[float, Field(ge=0.0)]
    min_contact_s: Annotated[float, Field(ge=0.0)]
    min_swing_s: Annotated[float, Field(ge=0.0)]

    def check(self) -> list[tuple[str, str]]:
        out = []
        if self.exit_height_m < self.enter_height_m:
            out.append(
                ("exit_height_m", f"expected >= enter_height_m ({self.enter_height_m}), found {self.exit_height_m}")
            )
        if self.exit_speed_m_s < self.enter_speed_m_s:
            out.append(
                ("exit_speed_m_s", f"expected >= enter_speed_m_s ({self.enter_speed_m_s}), found {self.exit_speed_m_s}")
            )
        return out


def contact_params(params: ContactParams | Mapping[str, Any] | None = None) -> ContactParams:
    """The contact parameters: packaged defaults, overridden by a mapping, or an instance as is."""
    return resolve_params(ContactParams, params, section="contacts")


def check_foot_positions(foot_pos_world_m: Any, name: str = "foot_pos_world_m") -> np.ndarray:
    """(T, 2, 3) float64 foot positions; MotionValidationError naming the field (and frame) otherwise."""
    pos = np.asarray(foot_pos_world_m, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[1:] != (2, 3):
        raise MotionValidationError(f"{name}: expected shape (T, 2, 3) [left, right], got {pos.shape}")
    if pos.shape[0] < 2:
        raise MotionValidationError(f"{name}: need at least 2 frames, got {pos.shape[0]}")
    bad = ~np.isfinite(pos)
    if bad.any():
        raise MotionValidationError(f"{name}: non-finite value at frame {int(np.argwhere(bad)[0][0])}")
    return pos


def check_contacts(contacts: Any, num_frames: int, name: str = "contacts") -> np.ndarray:
    """(T, 2) bool contact flags; MotionValidationError naming the field otherwise."""
    arr = np.asarray(contacts)
    if arr.shape != (num_frames, 2):
        raise MotionValidationError(f"{name}: expected shape ({num_frames}, 2) [left, right], got {arr.shape}")
    if arr.dtype != bool:
        raise MotionValidationError(f"{name}: expected a bool array, got {arr.dtype}")
    return arr


def check_fps(fps: Any) -> float:
    value = float(fps)
    if not np.isfinite(value) or value <= 0:
        raise MotionValidationError(f"fps: expected a positive number, got {fps}")
    return value


def horizontal_speed_m_s(pos_world_m: np.ndarray, fps: float, window_s: float) -> np.ndarray:
    """(T, ...) horizontal (xy) speed, m/s, of (T, ..., 3) positions sampled at ``fps``.

    The velocity is a quadratic Savitzky-Golay derivative over ``window_s`` (odd number of samples, >= 5), which
    differentiates a noisy capture without the noise gain of plain differences; central differences otherwise.
    """
    xy = pos_world_m[..., :2]
    num_frames = xy.shape[0]
    window = round(window_s * fps) | 1  # odd
    if window >= _MIN_SAVGOL_WINDOW and num_frames >= window:
        vel = savgol_filter(xy, window, polyorder=2, deriv=1, delta=1.0 / fps, axis=0, mode="interp")
    else:
        vel = np.gradient(xy, 1.0 / fps, axis=0)
    return np.linalg.norm(vel, axis=-1)


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximal runs of True in a 1-D bool array: (starts, ends), ends exclusive, both (R,) int."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    change = np.diff(padded)
    return np.flatnonzero(change == 1), np.flatnonzero(change == -1)


def hysteresis(enter: np.ndarray, hold: np.ndarray) -> np.ndarray:
    """1-D hysteresis: on from the first ``enter`` frame of each run of ``hold`` until that run ends.

    ``enter`` must imply ``hold``. Vectorised: the count of enter frames seen so far inside the current hold run.
    """
    starts, _ = runs(hold)
    out = np.zeros_like(hold)
    if len(starts) == 0:
        return out
    seen = np.cumsum(enter & hold)
    before = np.concatenate([[0], seen])[starts]  # enter frames before each run starts
    run_of_frame = np.searchsorted(starts, np.arange(len(hold)), side="right") - 1
    inside = hold & (run_of_frame >= 0)
    out[inside] = seen[inside] - before[run_of_frame[inside]] > 0
    return out


def fill_short_gaps(mask: np.ndarray, min_frames: int) -> np.ndarray:
    """Set to True the interior runs of False (between two True runs) shorter than ``min_frames``."""
    starts, ends = runs(~mask)
    out = mask.copy()
    interior = (starts > 0) & (ends < len(mask)) & (ends - starts < min_frames)
    for s, e in zip(starts[interior], ends[interior]):  # one iteration per gap, not per frame
        out[s:e] = True
    return out


def drop_short_runs(mask: np.ndarray, min_frames: int) -> np.ndarray:
    """Set to False the runs of True shorter than ``min_frames``."""
    starts, ends = runs(mask)
    out = mask.copy()
    short = ends - starts < min_frames
    for s, e in zip(starts[short], ends[short]):
        out[s:e] = False
    return out


def detect_foot_contacts(
    foot_pos_world_m: np.ndarray, fps: float, params: ContactParams | Mapping[str, Any] | None = None
) -> np.ndarray:
    """(T, 2) bool: True where the foot (left, right) is planted.

    Args:
        foot_pos_world_m: (T, 2, 3) a point of each foot (ankle, toe or sole), Z-up world, m.
        fps: sample rate, Hz.
        params: :class:`ContactParams`, a partial override mapping, or None (packaged defaults).

    Raises:
        MotionValidationError: bad shape, non-finite values, bad fps.
        SchemaError: bad params.
    """
    pos = check_foot_positions(foot_pos_world_m)
    fps = check_fps(fps)
    p = contact_params(params)
    height_m = pos[..., 2] - np.percentile(pos[..., 2], p.floor_percentile)
    speed_m_s = horizontal_speed_m_s(pos, fps, p.speed_window_s)
    enter = (height_m <= p.enter_height_m) & (speed_m_s <= p.enter_speed_m_s)
    hold = (height_m <= p.exit_height_m) & (speed_m_s <= p.exit_speed_m_s)
    min_contact = max(1, round(p.min_contact_s * fps))
    min_swing = max(1, round(p.min_swing_s * fps))
    out = np.zeros(height_m.shape, dtype=bool)
    for foot in range(2):
        contact = hysteresis(enter[:, foot], hold[:, foot])
        contact = fill_short_gaps(contact, min_swing)
        out[:, foot] = drop_short_runs(contact, min_contact)
    return out
