"""Frames that teleport: a joint moving faster than a human can between two samples.

Mocap exports often start with the skeleton's rest pose (e.g. CMU cgspeed BVH frame 0 is a T-pose ~0.7 m from
frame 1), and tracking glitches give single-frame spikes. Such frames are marked invalid (never deleted, so frame
counts and timestamps stay those of the file) and the reader records a repair note.
"""

from __future__ import annotations

import numpy as np


def joint_speed_m_s(joint_pos_m: np.ndarray, fps: float) -> np.ndarray:
    """(T-1,) fastest joint speed between consecutive frames, m/s, from (T, J, 3) positions."""
    step_m = np.linalg.norm(np.diff(np.asarray(joint_pos_m, dtype=np.float64), axis=0), axis=-1)
    return step_m.max(axis=-1) * fps


def teleport_frames(
    joint_pos_m: np.ndarray, fps: float, max_joint_speed_m_s: float, lead_window_s: float
) -> np.ndarray:
    """(T,) bool, True for frames to mark invalid.

    - Leading frames: when a jump faster than ``max_joint_speed_m_s`` happens within the first ``lead_window_s``,
      every frame before the last such jump in that window is flagged (a rest pose or lead-in before the take).
    - Isolated spikes: an interior frame whose steps to both neighbours are too fast.
    """
    too_fast = joint_speed_m_s(joint_pos_m, fps) > max_joint_speed_m_s
    flagged = np.zeros(len(too_fast) + 1, bool)
    lead_steps = int(np.floor(lead_window_s * fps))
    jumps = np.flatnonzero(too_fast[:lead_steps])
    if jumps.size:
        flagged[: jumps[-1] + 1] = True
    flagged[1:-1] |= too_fast[:-1] & too_fast[1:]
    return flagged
