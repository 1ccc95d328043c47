"""Foot locking: pin each planted foot target in place, so the retargeted feet neither skate nor float.

During each contact phase of a foot, its target is held at one point: horizontally at the phase's median (or
touch-down) position, vertically at the ground level of these foot points (``ground.estimate_ground_height_m``
unless given). Into and out of each phase the target blends smoothly (a C1 smoothstep weight over
``blend_s``) between the free target and the pinned point, so there is no jump; outside phases and blends the
target is unchanged. Blends of two phases of the same foot never overlap (each takes at most half the swing
between them), which keeps the result continuous everywhere. Parameters: ``schemas/retarget/artifacts.yaml``
section ``foot_lock``.

Frames and units: Z-up world, metres, seconds. Feet are ``[left, right]`` on axis 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field

from wbdata.errors import MotionValidationError
from wbdata.retarget.artifact_params import resolve_params
from wbdata.retarget.contacts import (
    check_contacts,
    check_foot_positions,
    check_fps,
    runs,
)
from wbdata.retarget.ground import estimate_ground_height_m
from wbdata.schema import Contract


class FootLockParams(Contract):
    """See ``schemas/retarget/artifacts.yaml`` (section ``foot_lock``)."""

    pin_horizontal: Literal["median", "first"]
    blend_s: Annotated[float, Field(ge=0.0)]


def smoothstep(s: np.ndarray) -> np.ndarray:
    """3 s^2 - 2 s^3 on [0, 1]: 0 -> 0, 1 -> 1, zero slope at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def lock_weights(contact: np.ndarray, blend_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Blend weight and phase of each frame for one foot.

    Args:
        contact: (T,) bool.
        blend_frames: blend length in frames on each side of a phase (shortened to half of a shorter swing).

    Returns:
        weight (T,) in [0, 1]: 1 inside a phase, smoothstep-ramped over the blends, 0 elsewhere;
        phase (T,) int: index of the phase the frame is pinned towards (-1 where weight is 0).
    """
    num_frames = len(contact)
    weight = np.zeros(num_frames)
    phase = np.full(num_frames, -1)
    starts, ends = runs(contact)
    for i, (s, e) in enumerate(zip(starts, ends)):  # one iteration per contact phase
        weight[s:e] = 1.0
        phase[s:e] = i
        room_before = s if i == 0 else (s - ends[i - 1]) // 2
        room_after = num_frames - e if i == len(starts) - 1 else (starts[i + 1] - e) // 2
        # k frames away from the phase (k = 1..n), before its first frame and after its last one
        for n, edge, direction in ((min(blend_frames, room_before), s, -1), (min(blend_frames, room_after), e - 1, 1)):
            if n <= 0:
                continue
            k = np.arange(1, n + 1)
            weight[edge + direction * k] = smoothstep(1.0 - k / (n + 1))
            phase[edge + direction * k] = i
    return weight, phase


def phase_pins_m(pos_m: np.ndarray, contact: np.ndarray, ground_height_m: float, how: str) -> np.ndarray:
    """(R, 3) the pinned point of each contact phase of one foot: (x, y) median or first, z the ground."""
    starts, ends = runs(contact)
    pins = np.empty((len(starts), 3))
    for i, (s, e) in enumerate(zip(starts, ends)):
        pins[i, :2] = np.median(pos_m[s:e, :2], axis=0) if how == "median" else pos_m[s, :2]
    pins[:, 2] = ground_height_m
    return pins


def lock_feet(
    foot_target_pos_world_m: np.ndarray,
    contacts: np.ndarray,
    fps: float,
    params: FootLockParams | Mapping[str, Any] | None = None,
    *,
    ground_height_m: float | None = None,
) -> np.ndarray:
    """(T, 2, 3) foot targets with every contact phase pinned and smooth blends around it.

    Args:
        foot_target_pos_world_m: (T, 2, 3) foot target positions [left, right], Z-up world, m.
        contacts: (T, 2) bool, True where the foot is planted.
        fps: sample rate, Hz (converts ``blend_s`` to frames).
        params: :class:`FootLockParams`, a partial override mapping, or None (packaged defaults).
        ground_height_m: height the planted foot points are pinned to, m; None estimates it from these targets
            (``estimate_ground_height_m``).

    Raises:
        MotionValidationError: bad shapes, non-finite values, bad fps or ground height.
    """
    pos = check_foot_positions(foot_target_pos_world_m, "foot_target_pos_world_m")
    planted = check_contacts(contacts, pos.shape[0])
    fps = check_fps(fps)
    p = resolve_params(FootLockParams, params, section="foot_lock")
    if ground_height_m is None:
        ground_height_m = estimate_ground_height_m(pos, planted)
    elif not np.isfinite(ground_height_m):
        raise MotionValidationError(f"ground_height_m: expected a finite number, got {ground_height_m}")
    blend_frames = round(p.blend_s * fps)
    out = pos.copy()
    for foot in range(2):
        weight, phase = lock_weights(planted[:, foot], blend_frames)
        if not (phase >= 0).any():
            continue
        pins = phase_pins_m(pos[:, foot], planted[:, foot], float(ground_height_m), p.pin_horizontal)
        near = phase >= 0
        w = weight[near, None]
        # (1 - w) x + w pin, not x + w (pin - x): exactly the pin where w == 1, so planted feet do not move at all.
        out[near, foot] = (1.0 - w) * pos[near, foot] + w * pins[phase[near]]
    return out
