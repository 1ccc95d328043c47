"""A BVH clip -> SMPL-24 joint positions (Z-up world, metres) and canonical orientations, by a skeleton map.

Orientation of SMPL joint j = M @ G_b @ C_b for its BVH joint b (M: the convention's world_to_wbdata, G_b: the BVH
global rotation, C_b: the skeleton's canonical-to-rest axes; ``wbdata/motion.py`` defines the canonical frames).
Only the mapped joints and their ancestors go through FK.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from wbdata.capture.bvh.fk import forward_kinematics
from wbdata.capture.bvh.parse import BvhClip
from wbdata.capture.bvh.skeleton_map import BvhSkeletonMap
from wbdata.rotations import matrix_to_quat_wxyz


def ancestor_clip(clip: BvhClip, names: tuple[str, ...]) -> BvhClip:
    """The clip restricted to the joints ``names`` and their ancestors (file order kept, parents re-indexed;
    channel columns unchanged, so the same (T, C) motion drives it)."""
    index = {n: i for i, n in enumerate(clip.joint_names)}
    keep: set[int] = set()
    for name in names:
        j = index.get(name, -1)
        while j >= 0 and j not in keep:
            keep.add(j)
            j = clip.joints[j].parent
    order = sorted(keep)
    new_index = {old: new for new, old in enumerate(order)}
    joints = tuple(dataclasses.replace(clip.joints[j], parent=new_index.get(clip.joints[j].parent, -1)) for j in order)
    return dataclasses.replace(clip, joints=joints)


def to_smpl24(
    clip: BvhClip, skeleton: BvhSkeletonMap, motion: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """SMPL-24 joint positions (T, 24, 3) in metres and canonical orientations (T, 24, 4) wxyz, Z-up world.

    Orientation of SMPL joint j = M @ G_b @ C_b for its BVH joint b (M: world_to_wbdata, G_b: BVH global rotation,
    C_b: the skeleton's canonical-to-rest axes). ``motion`` replaces the clip's channel values (e.g. repaired).
    """
    clip = ancestor_clip(clip, skeleton.smpl24_joints)  # FK memory ~ T x (mapped joints), not T x (file joints)
    pos_src, rot_src = forward_kinematics(clip, motion)
    names = clip.joint_names
    index = [names.index(n) for n in skeleton.smpl24_joints]
    pos_m = skeleton.convention.positions(pos_src[:, index] * skeleton.unit_scale_m)
    m = skeleton.convention.world_to_wbdata
    rest = np.stack([skeleton.canonical_to_rest(n) for n in skeleton.smpl24_joints])  # (24, 3, 3)
    canonical = m @ rot_src[:, index] @ rest
    return pos_m, matrix_to_quat_wxyz(canonical)
