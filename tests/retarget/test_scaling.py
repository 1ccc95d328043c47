"""Scaling of the human targets: chained per-bone scaling (known answers), the two scale methods, offsets."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from wbdata.retarget.config import load_config, parse_config
from wbdata.retarget.scaling import (
    ancestor_matrix,
    bone_scales,
    group_scales,
    human_targets,
    robot_chain_length_m,
    scale_joint_positions,
)
from wbdata.robot import g1
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import quat_multiply_wxyz, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24

from .real_clips import cmu_human, pico_human


def test_ancestor_matrix_of_a_small_tree():
    #   0 -> 1 -> 2, 0 -> 3
    a = ancestor_matrix(np.array([-1, 0, 1, 0]))
    np.testing.assert_array_equal(a, [[0, 0, 0, 0], [0, 1, 0, 0], [0, 1, 1, 0], [0, 0, 0, 1]])
    with pytest.raises(ValueError, match="precede"):
        ancestor_matrix(np.array([-1, 2, 0]))


def test_uniform_scale_is_gmrs_formula():
    """With one scale s for the root and every bone, p' = s root + s (p - root) = s p (GMR, equal table entries)."""
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(5, 24, 3))
    parents = smpl24().parents
    np.testing.assert_allclose(scale_joint_positions(pos, parents, np.full(24, 0.7), 0.7), 0.7 * pos, atol=1e-12)


def test_each_bone_keeps_its_direction_and_gets_its_groups_length():
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(4, 24, 3))
    parents = smpl24().parents
    scale = rng.uniform(0.5, 1.5, size=24)
    out = scale_joint_positions(pos, parents, scale, 0.8)
    np.testing.assert_allclose(out[:, 0], 0.8 * pos[:, 0])
    for j in range(1, 24):
        np.testing.assert_allclose(
            out[:, j] - out[:, parents[j]], scale[j] * (pos[:, j] - pos[:, parents[j]]), atol=1e-12
        )


def test_arm_scaling_moves_the_hands_but_not_the_shoulders():
    human = pico_human()
    config = load_config("smpl24_pico")
    skeleton = smpl24()
    base, root, _ = bone_scales(config, human)
    arms = base.copy()
    for name, group in config.scaling.joint_group.items():
        if group == "arms":
            arms[skeleton.index(name)] *= 0.5
    a = scale_joint_positions(human.joint_pos_world_m, skeleton.parents, base, root)
    b = scale_joint_positions(human.joint_pos_world_m, skeleton.parents, arms, root)
    for name in ("Left_Shoulder", "Right_Shoulder", "Head", "Left_Ankle"):
        np.testing.assert_allclose(a[:, skeleton.index(name)], b[:, skeleton.index(name)])
    assert np.all(
        np.linalg.norm(a[:, skeleton.index("Left_Wrist")] - b[:, skeleton.index("Left_Wrist")], axis=1) > 0.05
    )


def test_subject_height_scaling_shrinks_a_taller_subject():
    """scale = scale_at_nominal_height * 1.8 / H (GMR multiplies by H / 1.8, which enlarges tall subjects)."""
    # The packaged smpl24_pico config scales by segment lengths; its file with the method switched back.
    path = Path(load_config("smpl24_pico").path)
    data = yaml.safe_load(path.read_text())
    data["scaling"]["method"] = "subject_height"
    config = parse_config(data, path)
    assert config.scaling.scale_at_nominal_height == {"legs": 0.745, "torso": 0.600, "arms": 0.615}
    human = pico_human()
    for height in (1.5, 1.8, 2.1):
        scales = group_scales(config, human.replace(subject_height_m=height))
        for group, nominal in config.scaling.scale_at_nominal_height.items():
            assert scales[group] == pytest.approx(nominal * 1.8 / height)


def test_segment_length_scaling_makes_the_scaled_chains_the_robots():
    """On the real CMU clip, the scaled subject's leg and arm chains have exactly the G1's lengths."""
    human = cmu_human()
    config = load_config("bvh_cmu_cgspeed")
    assert config.scaling.method == "segment_lengths"
    skeleton = smpl24()
    scale, root, groups = bone_scales(config, human)
    scaled = scale_joint_positions(human.joint_pos_world_m[:50], skeleton.parents, scale, root)
    poses = forward_kinematics(
        g1(), np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.array(config.scaling.robot_reference_pose_rad)[None]
    )
    for group in ("legs", "arms"):
        for joints, frames in config.scaling.reference_chains[group]:
            idx = [skeleton.index(j) for j in joints]
            human_m = np.linalg.norm(np.diff(scaled[:, idx], axis=1), axis=-1).sum(axis=1)
            # Both sides share one scale, so each chain matches to within the subject's left/right asymmetry.
            assert np.median(human_m) == pytest.approx(robot_chain_length_m(frames, poses), rel=0.02), (group, joints)
    g1_leg = robot_chain_length_m(("left_hip_pitch_link", "left_knee_link", "left_ankle_roll_link"), poses)
    assert g1_leg == pytest.approx(0.6586, abs=1e-3)  # 0.341 m thigh + 0.318 m shank
    assert 0.6 < groups["legs"] < 0.9


def test_targets_apply_offsets_as_gmr():
    """q_target = q_human (x) q_offset (right-multiplied); p_target = p_scaled + R(q_target) @ offset."""
    human = pico_human()
    config = load_config("smpl24_pico")
    k = config.frame_names.index("left_elbow_link")
    entry = config.targets[k]
    offset_m = (0.01, -0.02, 0.03)
    targets_list = list(config.targets)
    targets_list[k] = dataclasses.replace(entry, position_offset_m=offset_m)
    custom = dataclasses.replace(config, targets=tuple(targets_list))
    plain = human_targets(human, config)
    shifted = human_targets(human, custom)
    joint = smpl24().index(entry.human_joint)
    want_quat = quat_multiply_wxyz(human.joint_quat_world_wxyz[:, joint], np.array(entry.rotation_offset_wxyz))
    np.testing.assert_allclose(np.abs(np.sum(plain.quat_world_wxyz[:, k] * want_quat, axis=1)), 1.0, atol=1e-12)
    rot = quat_wxyz_to_matrix(plain.quat_world_wxyz[:, k])
    np.testing.assert_allclose(
        shifted.pos_world_m[:, k] - plain.pos_world_m[:, k], rot @ np.array(offset_m), atol=1e-12
    )
    assert plain.frame_names == config.frame_names and plain.fps == human.fps
    np.testing.assert_array_equal(plain.pos_weight, [t.position_cost[-1] for t in config.targets])
