"""The human in a QA recording: SMPL-24 joints (points) and bones (segments parent -> child), hands if tracked.

Positions are the HumanMotion's own (Z-up world, m), at its ``timestamps_s``. Bones come from the parents of
``schemas/skeletons/smpl24.yaml`` and ``hand26.yaml``. A frame where the body (``frame_valid``) or a hand
(``hand_active``) is not tracked gets an empty batch, so the viewer shows nothing there instead of a stale pose.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from wbdata.motion import HumanMotion
from wbdata.qa import entities
from wbdata.qa.config import QaConfig
from wbdata.qa.segments import segments_array
from wbdata.qa.timeline import TimeIndex
from wbdata.skeleton import Skeleton, hand26, smpl24

HAND_SIDES = ("left", "right")


def bone_pairs(skeleton: Skeleton) -> np.ndarray:
    """(B, 2) joint indices (parent, child) of every non-root joint, in storage order."""
    children = np.flatnonzero(skeleton.parents >= 0)
    return np.stack([skeleton.parents[children], children], axis=1)


def _send_skeleton(
    rec: rr.RecordingStream,
    joints_entity: str,
    bones_entity: str,
    index: TimeIndex,
    pos_world_m: np.ndarray,
    shown: np.ndarray,
    skeleton: Skeleton,
    *,
    joint_rgba: tuple,
    joint_radius_m: float,
    bone_rgba: tuple,
    bone_radius_m: float,
) -> None:
    """Points (T, J, 3) and bones of the frames where ``shown`` (T,) is True; empty batches elsewhere."""
    num_joints = skeleton.num_joints
    pairs = bone_pairs(skeleton)
    rec.log(
        joints_entity,
        rr.Points3D.from_fields(
            radii=joint_radius_m, colors=[joint_rgba], labels=list(skeleton.joint_names), show_labels=False
        ),
        static=True,
    )
    rec.log(bones_entity, rr.LineStrips3D.from_fields(radii=bone_radius_m, colors=[bone_rgba]), static=True)
    shown = np.asarray(shown, bool)
    # An empty frame still needs a row (so the previous pose does not persist); a (0, 3) batch has no points.
    points = rr.Points3D.columns(positions=pos_world_m[shown].reshape(-1, 3))
    rec.send_columns(joints_entity, indexes=index.columns(), columns=points.partition(np.where(shown, num_joints, 0)))
    strips = pos_world_m[shown][:, pairs]  # (T_shown, B, 2, 3)
    lines = rr.LineStrips3D.columns(strips=segments_array(strips.reshape(-1, 2, 3)))
    rec.send_columns(bones_entity, indexes=index.columns(), columns=lines.partition(np.where(shown, len(pairs), 0)))


def log_human(rec: rr.RecordingStream, human: HumanMotion, index: TimeIndex, config: QaConfig) -> None:
    """Log the body skeleton and, where the motion has hands, each tracked hand.

    Args:
        index: the human's T sample times (``TimeIndex.of_seconds(..., human.timestamps_s)``).
    """
    style = config.style
    _send_skeleton(
        rec,
        entities.HUMAN_JOINTS,
        entities.HUMAN_BONES,
        index,
        human.joint_pos_world_m,
        human.frame_valid,
        smpl24(),
        joint_rgba=style.human_joint_rgba,
        joint_radius_m=style.human_joint_radius_m,
        bone_rgba=style.human_bone_rgba,
        bone_radius_m=style.human_bone_radius_m,
    )
    if not human.has_hands:
        return
    for side_index, side in enumerate(HAND_SIDES):
        active = human.hand_active[:, side_index] & human.frame_valid
        if not active.any():
            continue
        _send_skeleton(
            rec,
            entities.hand_entity(side, "joints"),
            entities.hand_entity(side, "bones"),
            index,
            human.hand_joint_pos_world_m[:, side_index],
            active,
            hand26(),
            joint_rgba=style.hand_joint_rgba,
            joint_radius_m=style.hand_joint_radius_m,
            bone_rgba=style.hand_bone_rgba,
            bone_radius_m=style.hand_bone_radius_m,
        )
