"""Forward kinematics of a rigid skeleton (the SMPL-24 chain without a body mesh), vectorised over frames.

Convention (as SMPL's): rest joint positions ``rest_joint_pos_m`` (J, 3) in the model frame; local rotations
``local_rot`` (T, J, 3, 3) rotate each joint's child segment about the joint; the root rotation is applied about
the rest root position, and ``root_trans_m`` is added: p_root = rest_joint_pos_m[0] + root_trans_m.
"""

from __future__ import annotations

import numpy as np


def global_rotations(local_rot: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """(T, J, 3, 3) local rotations -> (T, J, 3, 3) global rotations G_j = G_parent(j) @ R_j.

    ``parents`` must be topologically ordered (parent index < joint index), as SMPL-24 is.
    """
    local_rot = np.asarray(local_rot, dtype=np.float64)
    glob = np.empty_like(local_rot)
    for j, parent in enumerate(parents):
        glob[:, j] = local_rot[:, j] if parent < 0 else glob[:, parent] @ local_rot[:, j]
    return glob


def local_rotations(global_rot: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Inverse of :func:`global_rotations`: R_j = G_parent(j)^T @ G_j."""
    global_rot = np.asarray(global_rot, dtype=np.float64)
    local = np.empty_like(global_rot)
    for j, parent in enumerate(parents):
        local[:, j] = global_rot[:, j] if parent < 0 else np.swapaxes(global_rot[:, parent], -1, -2) @ global_rot[:, j]
    return local


def joint_positions(
    global_rot: np.ndarray, parents: np.ndarray, rest_joint_pos_m: np.ndarray, root_trans_m: np.ndarray
) -> np.ndarray:
    """Joint positions (T, J, 3) from global rotations (T, J, 3, 3), rest positions (J, 3) and root translation (T, 3)."""
    rest = np.asarray(rest_joint_pos_m, dtype=np.float64)
    num_frames = global_rot.shape[0]
    pos = np.empty((num_frames, len(parents), 3))
    pos[:, 0] = rest[0] + np.asarray(root_trans_m, dtype=np.float64)
    for j, parent in enumerate(parents):
        if parent < 0:
            continue
        offset = rest[j] - rest[parent]
        pos[:, j] = pos[:, parent] + global_rot[:, parent] @ offset
    return pos


def rest_offsets_from_motion(global_rot: np.ndarray, joint_pos_m: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Bone offsets (J, 3) in each parent's frame, as the median over frames of G_parent^T (p_j - p_parent).

    Row 0 (the root) is zero. Exact for a rigid skeleton; the median rejects tracking outliers otherwise.
    """
    offsets = np.zeros((len(parents), 3))
    for j, parent in enumerate(parents):
        if parent < 0:
            continue
        delta = joint_pos_m[:, j] - joint_pos_m[:, parent]
        local = np.einsum("tji,tj->ti", global_rot[:, parent], delta)
        offsets[j] = np.median(local, axis=0)
    return offsets


def rest_positions_from_offsets(
    offsets_m: np.ndarray, parents: np.ndarray, root_m: np.ndarray | None = None
) -> np.ndarray:
    """Rest joint positions (J, 3) from bone offsets (identity rotations), root at ``root_m`` (default origin)."""
    rest = np.zeros((len(parents), 3))
    if root_m is not None:
        rest[0] = root_m
    for j, parent in enumerate(parents):
        if parent >= 0:
            rest[j] = rest[parent] + offsets_m[j]
    return rest
