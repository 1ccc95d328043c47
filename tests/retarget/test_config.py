"""Retarget configs: the packaged ones load and are chosen by source; offsets are the G1 T-pose (FK); bad files
fail naming the key; the content hash ignores formatting."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from wbdata.errors import SchemaError
from wbdata.retarget.config import config_dir, config_for_source, load_config, packaged_config_names
from wbdata.robot import g1
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import quat_multiply_wxyz, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24

from .real_clips import cmu_human


def rotation_angle_deg(quat_a, quat_b) -> float:
    dot = abs(float(np.dot(quat_a, quat_b)))
    return float(np.degrees(2 * np.arccos(min(1.0, dot))))


def tpose_orientations(config):
    """G1 link orientations (wxyz) in the config's reference pose (its T-pose), root at identity."""
    poses = forward_kinematics(
        g1(), np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.array(config.scaling.robot_reference_pose_rad)[None]
    )
    return {t.frame: poses.quat_wxyz(t.frame)[0] for t in config.targets}


def test_packaged_configs_load_and_are_named_by_their_file():
    names = packaged_config_names()
    assert {"smpl24_pico", "bvh_cmu_cgspeed", "bvh_lafan1"} <= set(names)
    assert "artifacts" not in names and "quality" not in names  # other contracts in schemas/retarget/ are skipped
    for name in names:
        config = load_config(name)
        assert config.name == name
        assert config.num_stages == 2
        assert config.robot == g1().robot
        assert config.feet.left_frame in config.frame_names


@pytest.mark.parametrize(
    "source, expected",
    [
        ({"format": "pico"}, "smpl24_pico"),
        ({"format": "amass", "family": "smplx"}, "smpl24_pico"),
        ({"format": "bvh", "skeleton": "cmu_cgspeed"}, "bvh_cmu_cgspeed"),
        ({"format": "bvh", "skeleton": "lafan1"}, "bvh_lafan1"),
    ],
)
def test_config_is_chosen_by_source_format_and_skeleton(source, expected):
    assert config_for_source(source).name == expected


def test_a_source_no_config_applies_to_is_a_clear_error():
    with pytest.raises(SchemaError, match="applies_to.*format 'bvh', skeleton 'unknown_rig'"):
        config_for_source({"format": "bvh", "skeleton": "unknown_rig"})
    with pytest.raises(SchemaError, match="format"):
        config_for_source({})
    with pytest.raises(SchemaError, match="no packaged retarget config 'nope'"):
        load_config("nope")


def test_smpl24_rotation_offsets_are_the_g1_tpose_orientations():
    """A human in T-pose has identity canonical frames, so each target must then ask exactly for the link's T-pose
    orientation: the offsets (6 decimals in the file) equal the FK of the reference pose."""
    config = load_config("smpl24_pico")
    expected = tpose_orientations(config)
    for entry in config.targets:
        assert rotation_angle_deg(entry.rotation_offset_wxyz, expected[entry.frame]) < 0.01, entry.frame
    # The T-pose really is a T-pose: wrists straight out to the sides at shoulder height.
    poses = forward_kinematics(
        g1(), np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.array(config.scaling.robot_reference_pose_rad)[None]
    )
    arm = poses.pos("left_wrist_yaw_link")[0] - poses.pos("left_shoulder_roll_link")[0]
    assert arm[1] > 0.35 and abs(arm[0]) < 0.02 and abs(arm[2]) < 0.02


def test_cmu_leg_offsets_rotate_the_tpose_by_the_rigs_20_degree_rest_direction():
    config = load_config("bvh_cmu_cgspeed")
    expected = tpose_orientations(config)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        abduction = np.array([np.cos(np.radians(10)), sign * np.sin(np.radians(10)), 0.0, 0.0])  # Rx(+-20 deg)
        for frame in (f"{side}_hip_yaw_link", f"{side}_knee_link"):
            entry = config.targets[config.frame_names.index(frame)]
            want = quat_multiply_wxyz(abduction, expected[frame])
            assert rotation_angle_deg(entry.rotation_offset_wxyz, want) < 0.01, frame


def test_cmu_rest_bone_direction_claim_holds_on_the_real_clip():
    """The 20 deg of the CMU offsets is a property of the data: R_hip^T (p_knee - p_hip) is constant."""
    human = cmu_human()
    skeleton = smpl24()
    rot = quat_wxyz_to_matrix(human.joint_quat_world_wxyz[:, skeleton.index("Left_Hip")])
    bone = (
        human.joint_pos_world_m[:, skeleton.index("Left_Knee")] - human.joint_pos_world_m[:, skeleton.index("Left_Hip")]
    )
    local = np.einsum("tji,tj->ti", rot, bone / np.linalg.norm(bone, axis=1, keepdims=True))
    np.testing.assert_allclose(
        local, np.tile([0.0, np.sin(np.radians(20)), -np.cos(np.radians(20))], (len(local), 1)), atol=2e-3
    )


def _write(tmp_path, data, name="custom.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _packaged_data(name="smpl24_pico"):
    return yaml.safe_load((config_dir() / f"{name}.yaml").read_text())


@pytest.mark.parametrize(
    "mutate, key",
    [
        (lambda d: d["targets"][0].update(frame="no_such_link"), "targets[0].frame"),
        (lambda d: d["targets"][1].update(human="Left_Tail"), "targets[1].human"),
        (lambda d: d["targets"][2].update(position_cost=[1, 2, 3]), "targets[2].position_cost"),
        (lambda d: d["targets"][3].update(rotation_offset={"wxyz": [1, 1, 0, 0]}), "targets[3].rotation_offset.wxyz"),
        (lambda d: d["targets"][3].update(rotation_offset={"rpy_rad": [0, 0]}), "targets[3].rotation_offset.rpy_rad"),
        (lambda d: d["scaling"]["joint_groups"]["arms"].remove("Left_Hand"), "scaling.joint_groups"),
        (lambda d: d["scaling"].update(method="by_magic"), "scaling.method"),
        (lambda d: d["solver"].update(velocity_limit_scale=1.5), "solver.velocity_limit_scale"),
        (
            lambda d: d["solver"]["adaptive_damping"].update(reversal_factor=0.5),
            "solver.adaptive_damping.reversal_factor",
        ),
        (lambda d: d["solver"]["adaptive_damping"].pop("max_factor"), "solver.adaptive_damping.max_factor"),
        (lambda d: d["solver"]["adaptive_damping"].update(enabled="yes"), "solver.adaptive_damping.enabled"),
        (lambda d: d["solver"].update(max_iterations_per_frame=[1, 0]), "solver.max_iterations_per_frame[1]"),
        (lambda d: d["solver"].update(warm_start="extrapolate"), "solver.warm_start"),
        (
            lambda d: d["initial_pose"]["joint_pos_rad"].update(left_knee_joint=5.0),
            "initial_pose.joint_pos_rad.left_knee_joint",
        ),
        (lambda d: d["feet"].update(left="torso_link2"), "feet.left"),
        (lambda d: d.update(extra_key=1), "extra_key"),
        (lambda d: d.pop("solver"), "solver"),
        (lambda d: d.update(robot="h1"), "robot"),
    ],
)
def test_a_bad_config_names_the_file_and_the_key(tmp_path, mutate, key):
    data = _packaged_data()
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(SchemaError) as info:
        load_config(path)
    assert info.value.key == key
    assert str(path) in str(info.value)


def test_rpy_and_wxyz_offsets_mean_the_same_rotation(tmp_path):
    data = _packaged_data()
    data["targets"][2]["rotation_offset"] = {"rpy_rad": [0.3, -0.2, 1.1]}
    config = load_config(_write(tmp_path, data))
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    rz = np.array([np.cos(0.55), 0, 0, np.sin(0.55)])
    ry = np.array([np.cos(-0.1), 0, np.sin(-0.1), 0])
    rx = np.array([np.cos(0.15), np.sin(0.15), 0, 0])
    want = quat_multiply_wxyz(rz, quat_multiply_wxyz(ry, rx))
    assert rotation_angle_deg(config.targets[2].rotation_offset_wxyz, want) < 1e-6


def test_content_hash_ignores_formatting_and_changes_with_content(tmp_path):
    packaged = load_config("smpl24_pico")
    data = _packaged_data()
    reformatted = tmp_path / "smpl24_pico.yaml"
    reformatted.write_text("# no comments here\n" + yaml.safe_dump(data, default_flow_style=True, width=60))
    assert load_config(reformatted).sha256 == packaged.sha256
    data["targets"][0]["position_cost"] = [100, 99]
    assert load_config(_write(tmp_path, data)).sha256 != packaged.sha256


def test_adaptive_damping_absent_is_off_and_keeps_the_hash_of_a_config_without_it(tmp_path):
    data = _packaged_data()
    data["solver"]["adaptive_damping"]["enabled"] = False
    disabled = load_config(_write(tmp_path, data, "disabled.yaml"))
    del data["solver"]["adaptive_damping"]
    absent = load_config(_write(tmp_path, data, "absent.yaml"))
    assert not absent.solver.adaptive_damping.enabled and absent.sha256 == disabled.sha256
    packaged = load_config("smpl24_pico")
    assert packaged.solver.adaptive_damping.enabled and packaged.sha256 != absent.sha256


def test_warm_start_absent_is_previous_and_keeps_the_hash_of_a_config_saying_so(tmp_path):
    data = _packaged_data()
    assert data["solver"]["warm_start"] == "constant_velocity"
    data["solver"]["warm_start"] = "previous"
    previous = load_config(_write(tmp_path, data, "previous.yaml"))
    del data["solver"]["warm_start"]
    absent = load_config(_write(tmp_path, data, "absent.yaml"))
    assert absent.solver.warm_start == "previous" and absent.sha256 == previous.sha256
    packaged = load_config("smpl24_pico")
    assert packaged.solver.warm_start == "constant_velocity" and packaged.sha256 != absent.sha256
