"""Subject height estimated from SMPL-24 joint positions (for sources that do not state it)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pydantic import NonNegativeFloat

from wbdata.schema import Contract, load_contract
from wbdata.skeleton import smpl24

_CHAINS = (
    ("Left_Ankle", "Left_Knee"),
    ("Left_Knee", "Left_Hip"),
)
_SPINE = ("Pelvis", "Spine1", "Spine2", "Spine3", "Neck", "Head")


class HeightConstants(Contract):
    """``schemas/capture/anthropometry.yaml``: the parts of the standing height no joint spans, m."""

    ankle_height_m: NonNegativeFloat
    head_top_above_head_joint_m: NonNegativeFloat


@lru_cache(maxsize=1)
def height_constants() -> HeightConstants:
    return load_contract(HeightConstants, "capture/anthropometry.yaml", kind="wbdata.anthropometry")


def estimate_subject_height_m(joint_pos_m: np.ndarray, frame_valid: np.ndarray | None = None) -> float:
    """Standing height (m) from segment lengths, robust to the pose (medians over valid frames).

    Args:
        joint_pos_m: (T, 24, 3) SMPL-24 joint positions, m (any frame: only distances are used).
        frame_valid: optional (T,) bool mask of frames to use.
    """
    skel = smpl24()
    pos = np.asarray(joint_pos_m, dtype=np.float64)
    if frame_valid is not None:
        pos = pos[np.asarray(frame_valid, bool)]

    def seg(a: str, b: str) -> float:
        return float(np.median(np.linalg.norm(pos[:, skel.index(a)] - pos[:, skel.index(b)], axis=-1)))

    def mean_lr(a: str, b: str) -> float:
        return 0.5 * (seg(a, b) + seg(a.replace("Left", "Right"), b.replace("Left", "Right")))

    legs = sum(mean_lr(a, b) for a, b in _CHAINS)
    # Vertical drop from the pelvis joint to the hip line: distance from the pelvis to the hips' midpoint.
    hip_mid = 0.5 * (pos[:, skel.index("Left_Hip")] + pos[:, skel.index("Right_Hip")])
    drop = float(np.median(np.linalg.norm(pos[:, skel.index("Pelvis")] - hip_mid, axis=-1)))
    spine = sum(seg(a, b) for a, b in zip(_SPINE[:-1], _SPINE[1:]))
    c = height_constants()
    return c.ankle_height_m + legs + drop + spine + c.head_top_above_head_joint_m
