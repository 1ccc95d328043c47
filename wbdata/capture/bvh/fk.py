"""BVH forward kinematics, vectorised over frames: local transforms from the channels, then global ones.

- A joint's local rotation is the product of its rotation channels in the order listed (intrinsic), degrees:
  ``CHANNELS 3 Zrotation Yrotation Xrotation`` gives R = Rz @ Ry @ Rx.
- A joint's local translation is its OFFSET, with each axis that has a position channel replaced by that
  channel's value (LAFAN1 / MotionBuilder roots repeat the first frame's position in the root OFFSET).
- Global rotation G_j = G_parent @ R_j; position p_j = p_parent + G_parent @ t_j. End Sites carry no channels:
  their rotation is their joint's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbdata.capture.bvh.parse import BvhClip
from wbdata.capture.config import input_limits
from wbdata.capture.skeleton_fk import global_rotations
from wbdata.errors import CaptureError
from wbdata.rotations import axis_rotation_matrix

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def check_angles(clip: BvhClip, motion: np.ndarray, path: Path) -> None:
    """CaptureError naming line, frame and channel when a rotation channel is beyond ``limits.max_abs_angle_deg``
    (finite values only; non-finite ones are repaired or refused by the reader)."""
    limit = input_limits().max_abs_angle_deg
    columns = [
        (joint.first_column + k, f"{joint.name} {channel}")
        for joint in clip.joints
        for k, channel in enumerate(joint.channels)
        if not channel.endswith("position")
    ]
    if not columns:
        return
    angles = motion[:, [c for c, _ in columns]]
    with np.errstate(invalid="ignore"):
        over = np.isfinite(angles) & (np.abs(angles) > limit)
    if over.any():
        frame, col = (int(i) for i in np.argwhere(over)[0])
        raise CaptureError(
            path,
            f"line {clip.first_frame_line + frame}: rotation {angles[frame, col]:.4g} deg is "
            f"beyond {limit:g} deg (limits.max_abs_angle_deg of schemas/capture/ingest.yaml): an "
            "overflowing or garbage value",
            frame=frame,
            field=f"MOTION ({columns[col][1]})",
        )


def local_transforms(clip: BvhClip, motion: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint local rotations (T, J, 3, 3) and translations (T, J, 3) (file units) from the channels.

    Rotation = product of the rotation channels in file order (R = R_c1 @ R_c2 @ R_c3, degrees).
    """
    motion = clip.motion if motion is None else motion
    num_frames, num_joints = motion.shape[0], len(clip.joints)
    rot = np.broadcast_to(np.eye(3), (num_frames, num_joints, 3, 3)).copy()
    trans = np.broadcast_to(np.stack([j.offset for j in clip.joints]), (num_frames, num_joints, 3)).copy()
    for j, joint in enumerate(clip.joints):
        for k, channel in enumerate(joint.channels):
            values = motion[:, joint.first_column + k]
            if channel.endswith("position"):
                trans[:, j, _AXIS_INDEX[channel[0]]] = values
            else:
                rot[:, j] = rot[:, j] @ axis_rotation_matrix(channel[0], np.deg2rad(values))
    return rot, trans


def forward_kinematics(clip: BvhClip, motion: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Global joint positions (T, J, 3) in file units and global rotations (T, J, 3, 3), source world.

    Vectorised over frames; loops over joints (parents precede children in a BVH).
    """
    local_rot, trans = local_transforms(clip, motion)
    parents = clip.parents
    glob = global_rotations(local_rot, parents)
    pos = np.empty_like(trans)
    for j, parent in enumerate(parents):
        if parent < 0:
            pos[:, j] = trans[:, j]
        else:
            pos[:, j] = pos[:, parent] + np.einsum("tik,tk->ti", glob[:, parent], trans[:, j])
    return pos, glob
