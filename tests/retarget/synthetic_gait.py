"""A synthetic walking gait with known stance phases, for the contact / ground / foot-lock tests.

Each foot alternates stance (still, at ``ankle_height_m`` above ``floor_m``) and swing (a smooth step forward of
``step_m`` with a ``lift_m`` bump, zero velocity at both ends); the right foot is half a cycle behind the left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Gait:
    foot_pos_world_m: np.ndarray  # (T, 2, 3)
    stance: np.ndarray  # (T, 2) bool, the true stance phases
    fps: float


def walking_gait(
    *,
    fps: float = 100.0,
    cycles: int = 4,
    stance_s: float = 0.6,
    swing_s: float = 0.4,
    step_m: float = 0.5,
    lift_m: float = 0.12,
    floor_m: float = 0.0,
    ankle_height_m: float = 0.08,
    noise_m: float = 0.0,
    seed: int = 0,
) -> Gait:
    cycle_s = stance_s + swing_s
    num_frames = round(cycles * cycle_s * fps)
    t = np.arange(num_frames) / fps
    pos = np.zeros((num_frames, 2, 3))
    stance = np.zeros((num_frames, 2), dtype=bool)
    for foot, delay_s in ((0, 0.0), (1, cycle_s / 2)):
        phase_t = t - delay_s + cycle_s  # starts in stance for both feet
        k = np.floor(phase_t / cycle_s)
        u = phase_t - k * cycle_s  # time within the cycle
        in_stance = u < stance_s
        s = np.clip((u - stance_s) / swing_s, 0.0, 1.0)  # swing progress
        ease = 0.5 - 0.5 * np.cos(np.pi * s)
        pos[:, foot, 0] = step_m * (k + np.where(in_stance, 0.0, ease))
        pos[:, foot, 1] = 0.1 if foot == 0 else -0.1
        pos[:, foot, 2] = floor_m + ankle_height_m + np.where(in_stance, 0.0, lift_m * np.sin(np.pi * s) ** 2)
        stance[:, foot] = in_stance
    if noise_m:
        pos += np.random.default_rng(seed).normal(scale=noise_m, size=pos.shape)
    return Gait(pos, stance, fps)


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[(start, end)] of the True runs of a 1-D mask, end exclusive."""
    padded = np.concatenate([[0], mask.astype(int), [0]])
    d = np.diff(padded)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))
