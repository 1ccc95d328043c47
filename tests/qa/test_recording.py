"""write_qa_recording (wbdata/qa/recording.py): the .rrd read back with Rerun's own reader holds the robot, the
human, the keypoint errors, the UWBC series, the gate and the blueprint, at the motion's times and values."""

from __future__ import annotations

import numpy as np
import pytest

from tests.shared_data import official_g1
from wbdata.motion import RobotMotion
from wbdata.qa import entities
from wbdata.qa.config import default_qa_config
from wbdata.qa.errors import QaError
from wbdata.qa.readback import blueprint_views, entity_rows, read_recording_index
from wbdata.qa.recording import write_qa_recording
from wbdata.robot.description import g1
from wbdata.robot.model import forward_kinematics
from wbdata.uwbc.spec import default_spec

from .helpers import OFFICIAL, compose_world_poses, random_robot_motion, standing_robot_motion


def ns(seconds: float) -> int:
    return round(seconds * 1e9)


def test_recording_holds_robot_human_errors_labels_and_gate(sample_qa):
    index = read_recording_index(sample_qa.path)
    paths = index.entity_paths
    robot_name = g1("dex3").robot
    expected = {
        f"/{entities.ROBOT_LINKS}",
        f"/{entities.ROBOT_BONES}",
        f"/{entities.ROBOT_ROOT_TRANSFORM}",
        f"/{entities.ROBOT_TF_STATIC}",
        f"/{entities.ROBOT_ROOT_POS}",
        f"/{entities.ROBOT_HAND_Q}",
        f"/robot/{robot_name}",
        f"/{entities.HUMAN_JOINTS}",
        f"/{entities.HUMAN_BONES}",
        "/human/hands/left/joints",
        "/human/hands/right/bones",
        f"/{entities.RETARGET_TARGETS}",
        f"/{entities.RETARGET_ERRORS}",
        f"/{entities.KEYPOINT_POS_ERR}",
        "/gate/g",
        "/gate/g_arm",
        "/gate/c_arm_m_s",
        "/gate/c_ref_arm_m_s",
        f"/{entities.QUALITY_REPORT}",
        f"/{entities.LABEL_MASKS}",
    }
    expected |= {f"/uwbc/{f.name}" for f in default_spec().fields}
    expected |= {f"/robot/joints/{j.name}" for j in g1("dex3").actuated_joints}  # 29 body + 14 Dex3 joints
    assert expected <= paths, sorted(expected - paths)
    assert any(p.startswith("/uwbc/residuals/sonic/") for p in paths)
    assert any(p.startswith("/manipulation/left_hand_") for p in paths)
    assert index.application_id == "wbdata_qa"
    assert index.has_blueprint


def test_time_range_is_the_motions(sample_qa):
    robot, human = sample_qa.robot, sample_qa.human
    index = read_recording_index(sample_qa.path)
    config = default_qa_config()
    last_s = (robot.num_frames - 1) / robot.fps
    assert index.time_range_ns[config.timeline] == (0, ns(last_s))
    assert index.time_range_ns[config.frame_timeline] == (0, robot.num_frames - 1)
    per = index.entity_time_range
    assert per[f"/{entities.HUMAN_JOINTS}"][config.timeline] == (ns(human.timestamps_s[0]), ns(human.timestamps_s[-1]))
    for entity in (f"/{entities.ROBOT_ROOT_TRANSFORM}", "/robot/joints/left_knee_joint", f"/{entities.ROBOT_LINKS}"):
        assert per[entity][config.timeline] == (0, ns(last_s)), entity
    valid = sample_qa.labels["gate_valid"]
    frames = np.flatnonzero(valid)
    assert per["/gate/g"][config.timeline] == (ns(frames[0] / robot.fps), ns(frames[-1] / robot.fps))


def test_recorded_transforms_put_every_link_where_the_model_does(sample_qa):
    """Compose the recording's transform graph (URDF statics, per-frame joint transforms, root) and compare every
    link with our forward kinematics of the same motion (Dex3 fingers included)."""
    robot = sample_qa.robot
    description = g1("dex3")
    static = entity_rows(sample_qa.path, entities.ROBOT_TF_STATIC, static=True)
    temporal = [entity_rows(sample_qa.path, f"robot/joints/{j.name}") for j in description.actuated_joints]
    temporal.append(entity_rows(sample_qa.path, entities.ROBOT_ROOT_TRANSFORM))
    assert all(len(rows) == robot.num_frames for rows in temporal)
    values = dict(zip(robot.joint_names, robot.joint_pos_rad.T))
    values.update(zip(robot.hand_joint_names, robot.hand_joint_pos.T))  # Dex3 joints are in rad already
    q = np.stack([values[n] for n in description.actuated_joint_names], axis=1)
    poses = forward_kinematics(description, robot.root_pos_world_m, robot.root_quat_world_wxyz, q)
    for frame in (0, robot.num_frames // 2, robot.num_frames - 1):
        world = compose_world_poses(static, [rows[frame] for rows in temporal])
        for k, link in enumerate(poses.names):
            np.testing.assert_allclose(world[link][:3, 3], poses.pos_world_m[frame, k], atol=2e-5, err_msg=link)
            np.testing.assert_allclose(world[link][:3, :3], poses.rot_world[frame, k], atol=2e-5, err_msg=link)


def test_random_configurations_compose_like_the_model(tmp_path):
    """Joints anywhere in their range and arbitrary root orientations (the retarget above stays near a pose)."""
    description = g1()
    robot = random_robot_motion(description, 4, seed=3)
    path = write_qa_recording(tmp_path / "random.rrd", robot)
    static = entity_rows(path, entities.ROBOT_TF_STATIC, static=True)
    temporal = [entity_rows(path, f"robot/joints/{n}") for n in description.actuated_joint_names]
    temporal.append(entity_rows(path, entities.ROBOT_ROOT_TRANSFORM))
    poses = forward_kinematics(description, robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad)
    for frame in range(robot.num_frames):
        world = compose_world_poses(static, [rows[frame] for rows in temporal])
        for k, link in enumerate(poses.names):
            np.testing.assert_allclose(world[link][:3, 3], poses.pos_world_m[frame, k], atol=2e-5, err_msg=link)
    links = entity_rows(path, entities.ROBOT_LINKS)
    np.testing.assert_allclose(np.array(links[2]["Points3D:positions"]), poses.pos_world_m[2], atol=1e-5)


def test_human_skeleton_is_the_motions_joints_and_untracked_frames_are_empty(sample_qa, tmp_path):
    human = sample_qa.human
    untracked = np.zeros(human.num_frames, bool)
    untracked[[5, 6]] = True
    hand_off = human.hand_active.copy()
    hand_off[10:20, 0] = False
    human = human.replace(frame_valid=~untracked, hand_active=hand_off)
    path = write_qa_recording(tmp_path / "human.rrd", sample_qa.robot, human=human)
    joints = entity_rows(path, entities.HUMAN_JOINTS)
    bones = entity_rows(path, entities.HUMAN_BONES)
    left_hand = entity_rows(path, entities.hand_entity("left", "joints"))
    assert len(joints) == len(bones) == len(left_hand) == human.num_frames
    for frame in (0, 4, 40):
        np.testing.assert_allclose(
            np.array(joints[frame]["Points3D:positions"]), human.joint_pos_world_m[frame], atol=1e-6
        )
        assert len(bones[frame]["LineStrips3D:strips"]) == 23  # SMPL-24: every joint but the root has a parent
    assert joints[5]["Points3D:positions"] == [] and bones[6]["LineStrips3D:strips"] == []
    assert left_hand[12]["Points3D:positions"] == [] and len(left_hand[30]["Points3D:positions"]) == 26
    # A bone runs from the parent joint to the child joint: Left_Knee's bone ends at the knee.
    knee_bone = bones[0]["LineStrips3D:strips"][3]  # children in storage order: Left_Hip, Right_Hip, Spine1, Left_Knee
    np.testing.assert_allclose(knee_bone[1], human.joint_pos_world_m[0, 4], atol=1e-6)


def test_uwbc_and_gate_series_are_the_labels(sample_qa):
    labels, spec = sample_qa.labels, default_spec()
    height = spec.field("pelvis_height")
    rows = entity_rows(sample_qa.path, "uwbc/pelvis_height")
    valid = labels["uwbc_valid"][:, height.start]
    assert len(rows) == int(valid.sum())
    np.testing.assert_allclose([r["Scalars:scalars"][0] for r in rows], labels["uwbc"][valid, height.start], rtol=1e-6)
    velocity = spec.field("base_lin_vel")
    rows = entity_rows(sample_qa.path, "uwbc/base_lin_vel")
    np.testing.assert_allclose(
        np.array([r["Scalars:scalars"] for r in rows]),
        labels["uwbc"][labels["uwbc_valid"][:, velocity.start], velocity.start : velocity.stop],
        rtol=1e-6,
        atol=1e-7,
    )
    gate_rows = entity_rows(sample_qa.path, "gate/g")
    np.testing.assert_allclose(
        [r["Scalars:scalars"][0] for r in gate_rows], labels["gate"][labels["gate_valid"]], rtol=1e-6
    )
    names = entity_rows(sample_qa.path, "uwbc/base_lin_vel", static=True)[0]["SeriesLines:names"]
    assert names == ["x [m/s]", "y [m/s]", "z [m/s]"]
    masks = entity_rows(sample_qa.path, entities.LABEL_MASKS, static=True)[0]["TextDocument:text"][0]
    for profile in ("sonic", "amo", "gear_wbc"):
        assert f"## {profile}: {int(labels[f'mask_{profile}'].sum())} of 56 slots" in masks


def test_keypoint_errors_agree_with_the_quality_report(sample_qa):
    """The recording measures |robot frame - target| itself; its per-target means equal the report's."""
    rows = entity_rows(sample_qa.path, entities.KEYPOINT_POS_ERR)
    names = entity_rows(sample_qa.path, entities.KEYPOINT_POS_ERR, static=True)[0]["SeriesLines:names"]
    errors = np.array([r["Scalars:scalars"] for r in rows])
    assert errors.shape == (sample_qa.robot.num_frames, len(names))
    expected = sample_qa.report.keypoint_pos_err_by_target_m
    assert set(names) == set(expected)
    for k, name in enumerate(names):
        assert errors[:, k].mean() == pytest.approx(expected[name], abs=1e-6), name
    text = entity_rows(sample_qa.path, entities.QUALITY_REPORT, static=True)[0]["TextDocument:text"][0]
    assert f"**{sample_qa.report.verdict}**" in text and "keypoint_pos_err_m" in text


def test_blueprint_lays_out_the_configured_panels(sample_qa):
    config = default_qa_config()
    views = {v.name: v for v in blueprint_views(sample_qa.path)}
    for panel in config.panels + config.tabs:
        assert views[panel.name].kind == "TimeSeries"
        assert views[panel.name].contents == tuple(f"/{s}/**" for s in panel.series)
    assert views["robot vs human"].kind == "3D"
    assert {views["quality"].kind, views["masks"].kind} == {"TextDocument"}


def test_robot_only_recording_says_there_is_no_report(tmp_path):
    path = write_qa_recording(tmp_path / "robot.rrd", standing_robot_motion(10))
    index = read_recording_index(path)
    assert not any(p.startswith(("/human", "/uwbc", "/gate", "/errors")) for p in index.entity_paths)
    text = entity_rows(path, entities.QUALITY_REPORT, static=True)[0]["TextDocument:text"][0]
    assert "No quality report" in text
    assert index.time_range_ns["time"] == (0, ns(9 / 50.0))


def test_labels_that_do_not_fit_are_refused_and_leave_no_file(sample_qa, tmp_path):
    out = tmp_path / "bad.rrd"
    short = {
        k: (v[:-1] if getattr(v, "ndim", 0) and len(v) == sample_qa.robot.num_frames else v)
        for k, v in sample_qa.labels.items()
    }
    with pytest.raises(QaError, match="key 'uwbc': expected shape"):
        write_qa_recording(out, sample_qa.robot, labels=short)
    wrong_fps = {**sample_qa.labels, "fps": np.array(30.0)}
    with pytest.raises(QaError, match="key 'fps': 30 Hz, the robot motion is at 50 Hz"):
        write_qa_recording(out, sample_qa.robot, labels=wrong_fps)
    with pytest.raises(QaError, match="targets have 75 frames, the robot motion 10"):
        write_qa_recording(out, standing_robot_motion(10), targets=sample_qa.targets)
    assert list(tmp_path.iterdir()) == []  # neither the output nor a temporary file


def test_an_existing_recording_is_replaced_whole(tmp_path):
    out = tmp_path / "r.rrd"
    write_qa_recording(out, standing_robot_motion(20))
    write_qa_recording(out, standing_robot_motion(5))
    assert read_recording_index(out).time_range_ns["frame"] == (0, 4)
    assert [p.name for p in tmp_path.iterdir()] == ["r.rrd"]


def test_official_meshes_are_loaded_when_given(tmp_path):
    official_g1("meshes", what="official G1 meshes")
    path = write_qa_recording(tmp_path / "mesh.rrd", standing_robot_motion(3), official_dir=OFFICIAL)
    visuals = [p for p in read_recording_index(path).entity_paths if "/visual_geometries/" in p]
    assert any("left_knee_link" in p for p in visuals)
    bad = tmp_path / "no_meshes"
    bad.mkdir()
    with pytest.raises(QaError, match="no meshes/"):
        write_qa_recording(tmp_path / "x.rrd", standing_robot_motion(3), official_dir=bad)


def test_a_hand_the_description_cannot_draw_is_plotted(tmp_path):
    """Inspire hands have no links in the embedded G1: the body is drawn, the hand joints are a time series."""
    from wbdata.robot.hands import hand_model

    inspire = hand_model("inspire")
    base = standing_robot_motion(6)
    robot = RobotMotion(
        base.root_pos_world_m,
        base.root_quat_world_wxyz,
        base.joint_pos_rad,
        base.fps,
        hand_joint_pos=np.tile(inspire.open_pose, (6, 1)),
        hand_joint_names=inspire.joint_names,
        hand_joint_units=tuple(j.unit for j in inspire.joints),
        hand_model=inspire.name,
    )
    path = write_qa_recording(tmp_path / "inspire.rrd", robot)
    paths = read_recording_index(path).entity_paths
    assert f"/robot/{g1().robot}" in paths and not any("hand_" in p for p in paths if p.startswith("/robot/joints"))
    rows = entity_rows(path, entities.ROBOT_HAND_Q)
    np.testing.assert_allclose(rows[3]["Scalars:scalars"], inspire.open_pose, atol=1e-12)
    assert len(entity_rows(path, entities.ROBOT_LINKS)[0]["Points3D:positions"]) == len(g1().frame_names)


def test_inputs_of_the_wrong_type_are_refused(tmp_path):
    with pytest.raises(QaError, match="robot: expected a RobotMotion"):
        write_qa_recording(tmp_path / "x.rrd", "robot.npz")
    with pytest.raises(QaError, match="labels: expected the label arrays"):
        write_qa_recording(tmp_path / "x.rrd", standing_robot_motion(3), labels=[1, 2])


def test_reading_a_file_that_is_not_a_recording_is_a_qa_error(tmp_path):
    bad = tmp_path / "bad.rrd"
    bad.write_text("hello")
    with pytest.raises(QaError, match="cannot read as a Rerun recording"):
        read_recording_index(bad)
    with pytest.raises(QaError, match="no such recording"):
        read_recording_index(tmp_path / "missing.rrd")
