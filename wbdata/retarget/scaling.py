"""Human targets for the IK: SMPL-24 joints scaled per body group to the G1's size, offsets applied (as GMR).

Scaling (GMR's, made per segment): the root (pelvis) position is scaled about the world origin by the root group's
scale, ``root' = s_root * root``, so walking distance shrinks with the legs; every other joint is the scaled root
plus the chain of its scaled bones, ``p'_j = p'_parent(j) + s_group(j) * (p_j - p_parent(j))``. A bone is scaled by
the group of its child joint, so shrinking the arms moves the hands but not the shoulders (GMR scales each body's
offset from the root by one factor, which also shrinks the shoulder width with the arm factor). Rotations are
unchanged. With one scale for every group this is GMR's formula exactly.

Offsets (GMR): ``q_target = q_human (x) q_offset`` (right-multiplied, in the joint's own frame) and
``p_target = p'_joint + R(q_target) @ position_offset_m``.

Frames and units: Z-up world, metres, wxyz quaternions; arrays are (T, ...) over frames and fully vectorised.
"""

from __future__ import annotations

import numpy as np

from wbdata.errors import MotionValidationError
from wbdata.motion import HumanMotion
from wbdata.retarget.config import RetargetConfig
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.description import RobotDescription, g1
from wbdata.robot.model import FramePoses, forward_kinematics
from wbdata.rotations import quat_multiply_wxyz, quat_normalize_wxyz, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24


def ancestor_matrix(parents: np.ndarray) -> np.ndarray:
    """(J, J) 0/1 matrix A with A[j, k] = 1 when bone k (parent(k) -> k) lies on the path from the root to joint j.

    Then ``p_j = p_root + sum_k A[j, k] * bone_k`` for bones ``bone_k = p_k - p_parent(k)`` (bone of the root = 0).
    Requires parents to precede children (``parents[j] < j``), as in SMPL-24.
    """
    parents = np.asarray(parents, dtype=np.int64)
    num = len(parents)
    out = np.zeros((num, num))
    for j in range(num):  # J = 24: built once per skeleton
        p = parents[j]
        if p >= 0:
            if p >= j:
                raise ValueError(f"parents must precede children (joint {j} has parent {p})")
            out[j] = out[p]
            out[j, j] = 1.0
    return out


def scale_joint_positions(
    joint_pos_world_m: np.ndarray, parents: np.ndarray, bone_scale: np.ndarray, root_scale: float
) -> np.ndarray:
    """(T, J, 3) joint positions scaled per bone and chained from the scaled root.

    Args:
        joint_pos_world_m: (T, J, 3) joint positions, world, m.
        parents: (J,) parent index per joint (-1 for the root), parents before children.
        bone_scale: (J,) scale of the bone ending at each joint (ignored for the root).
        root_scale: scale of the root position about the world origin.
    """
    pos = np.asarray(joint_pos_world_m, dtype=np.float64)
    parents = np.asarray(parents, dtype=np.int64)
    root = int(np.flatnonzero(parents < 0)[0])
    bones = pos - pos[:, np.maximum(parents, 0)]
    bones[:, parents < 0] = 0.0
    scaled_bones = bones * np.asarray(bone_scale, dtype=np.float64)[None, :, None]
    chained = np.einsum("jk,tkd->tjd", ancestor_matrix(parents), scaled_bones)
    return root_scale * pos[:, root : root + 1] + chained


def robot_chain_length_m(chain: tuple[str, ...], poses: FramePoses) -> float:
    """Summed distance between consecutive frames of ``chain`` in one robot pose, m."""
    pts = np.stack([poses.pos(name)[0] for name in chain])
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=-1).sum())


def human_chain_length_m(chain: tuple[str, ...], human: HumanMotion) -> float:
    """Median (over valid frames) summed distance between consecutive joints of ``chain``, m."""
    skeleton = smpl24()
    idx = [skeleton.index(name) for name in chain]
    pts = human.joint_pos_world_m[human.frame_valid][:, idx]
    return float(np.median(np.linalg.norm(np.diff(pts, axis=1), axis=-1).sum(axis=1)))


def group_scales(
    config: RetargetConfig, human: HumanMotion, description: RobotDescription | None = None
) -> dict[str, float]:
    """Group -> scale for this subject, by the config's scaling method.

    - ``subject_height``: ``scale_at_nominal_height[group] * nominal_height_m / subject_height_m`` (a taller
      subject is shrunk more; GMR multiplies by subject/nominal instead, which enlarges tall subjects).
    - ``segment_lengths``: summed robot chain lengths (in the robot reference pose) over the subject's summed chain
      lengths, per group: independent of the height estimate and of the subject's proportions.
    """
    scaling = config.scaling
    if scaling.method == "subject_height":
        ratio = scaling.nominal_height_m / human.subject_height_m
        return {group: s * ratio for group, s in scaling.scale_at_nominal_height.items()}
    description = description or g1()
    n = len(description.actuated_joint_names)
    poses = forward_kinematics(
        description,
        np.zeros(3),
        np.array([1.0, 0.0, 0.0, 0.0]),
        np.asarray(scaling.robot_reference_pose_rad).reshape(1, n),
    )
    out = {}
    for group, chains in scaling.reference_chains.items():
        robot_m = sum(robot_chain_length_m(robot, poses) for _, robot in chains)
        human_m = sum(human_chain_length_m(joints, human) for joints, _ in chains)
        if not human_m > 0:
            raise MotionValidationError(f"scaling group '{group}': the subject's reference chains have zero length")
        out[group] = robot_m / human_m
    return out


def bone_scales(
    config: RetargetConfig, human: HumanMotion, description: RobotDescription | None = None
) -> tuple[np.ndarray, float, dict[str, float]]:
    """(24,) scale of the bone ending at each SMPL-24 joint, the root scale, and the group scales."""
    skeleton = smpl24()
    groups = group_scales(config, human, description)
    scale = np.ones(skeleton.num_joints)
    for j, name in enumerate(skeleton.joint_names):
        if name in config.scaling.joint_group:
            scale[j] = groups[config.scaling.joint_group[name]]
    return scale, groups[config.scaling.root_group], groups


def human_targets(
    human: HumanMotion, config: RetargetConfig, description: RobotDescription | None = None
) -> RetargetTargets:
    """The scaled, offset targets of every config entry, for every frame of ``human``.

    Returns targets whose weights are the costs of the last IK stage (GMR-style costs, see the config).
    """
    skeleton = smpl24()
    scale, root_scale, _ = bone_scales(config, human, description)
    scaled = scale_joint_positions(human.joint_pos_world_m, skeleton.parents, scale, root_scale)
    joints = np.array([skeleton.index(t.human_joint) for t in config.targets])
    offsets_wxyz = np.array([t.rotation_offset_wxyz for t in config.targets])
    quat = quat_normalize_wxyz(quat_multiply_wxyz(human.joint_quat_world_wxyz[:, joints], offsets_wxyz[None]))
    pos = scaled[:, joints]
    pos_offsets_m = np.array([t.position_offset_m for t in config.targets])
    if np.any(pos_offsets_m):
        pos = pos + np.einsum("tkij,kj->tki", quat_wxyz_to_matrix(quat), pos_offsets_m)
    pos_cost, ori_cost = config.stage_costs(config.num_stages - 1)
    return RetargetTargets(
        frame_names=config.frame_names,
        pos_world_m=pos,
        quat_world_wxyz=quat,
        pos_weight=pos_cost,
        ori_weight=ori_cost,
        fps=human.fps,
        human_frame_names=tuple(t.human_joint for t in config.targets),
    )
