"""retarget_motion on real captures (the CMU clip, the PICO sample), the retarget stage and the CLI command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wbdata.api import segment_output
from wbdata.cli import cli
from wbdata.motion import RobotMotion
from wbdata.retarget import retarget_motion
from wbdata.retarget.ik import joint_limits
from wbdata.retarget.retarget import flatten_planted_orientations, planted_frame_height_m
from wbdata.robot import g1, model_hash
from wbdata.robot.model import forward_kinematics
from wbdata.sample_data import sample_capture_path

from .real_clips import cmu_human, cmu_pico50_human, pico_human

LOWER, UPPER, VELOCITY = joint_limits(g1())


@pytest.fixture(scope="module")
def cmu_result():
    return retarget_motion(cmu_human())


def test_cmu_clip_retargets_to_a_plausible_grounded_motion(cmu_result):
    robot, report = cmu_result
    human = cmu_human()
    assert robot.num_frames == human.num_frames == report.frames and robot.fps == human.fps
    for arr in (robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad):
        assert np.all(np.isfinite(arr))
    # The pelvis of a walking/jumping G1 (0.79 m standing with straight legs): never crouched to the floor, never
    # higher than a jump; the median is a walking pelvis.
    pelvis_z = robot.root_pos_world_m[:, 2]
    assert 0.45 < pelvis_z.min() and pelvis_z.max() < 1.1
    assert 0.65 < np.median(pelvis_z) < 0.8
    # Feet in contact are on the ground (z = 0) within 2 cm, and planted feet do not skate.
    assert report.contact_fraction > 0.3
    assert report.ground_penetration_m.max < 0.02
    assert report.ground_float_m.max < 0.02
    assert report.foot_skating_m_s.p95 < 0.1
    assert report.keypoint_pos_err_m.mean < 0.05
    assert report.ik_nonconverged_fraction < 0.01
    assert report.verdict in ("ok", "suspect")
    assert report.frames_per_second > 0 and report.solve_seconds > 0


def test_cmu_clip_delivered_as_a_50_hz_pico_recording_converges_and_stays_grounded():
    """The same real clip as a 60 Hz PICO recording, read at 50 Hz (smpl24_pico: height-based scaling, whose legs
    outgrow the G1's): the IK converges on >= 99 % of frames (it was 61 % with plain damping and 8 steps), the
    tracking and the feet are as good as the BVH case's bounds, and the motion stays in the limits."""
    human = cmu_pico50_human()
    assert human.fps == 50.0 and human.source["format"] == "pico" and human.num_frames == 1146
    robot, report = retarget_motion(human)
    assert robot.source["retarget"]["config"] == "smpl24_pico"
    assert report.ik_nonconverged_fraction <= 0.01
    assert not any("ik_nonconverged" in reason for reason in report.reasons)
    assert report.keypoint_pos_err_m.mean < 0.06 and report.keypoint_pos_err_m.max < 0.1
    assert report.keypoint_ori_err_rad.mean < 0.2
    assert report.foot_skating_m_s.p95 < 0.1
    assert report.ground_penetration_m.max < 0.02 and report.ground_float_m.p95 < 0.02
    assert report.jitter_mean_abs_jerk_rad_s3 < 1000.0
    q = robot.joint_pos_rad
    assert np.all(q >= LOWER) and np.all(q <= UPPER)
    assert np.all(np.abs(np.diff(q, axis=0)) * robot.fps <= VELOCITY)


def test_cmu_clip_never_leaves_the_joint_position_or_velocity_limits(cmu_result):
    robot, _ = cmu_result
    q = robot.joint_pos_rad
    assert np.all(q >= LOWER) and np.all(q <= UPPER)
    assert np.all(np.abs(np.diff(q, axis=0)) * robot.fps <= VELOCITY)


def test_retarget_is_deterministic(cmu_result):
    robot, _ = cmu_result
    again, _ = retarget_motion(cmu_human())
    np.testing.assert_array_equal(robot.joint_pos_rad, again.joint_pos_rad)
    np.testing.assert_array_equal(robot.root_pos_world_m, again.root_pos_world_m)
    np.testing.assert_array_equal(robot.root_quat_world_wxyz, again.root_quat_world_wxyz)
    assert robot.source == again.source


def test_source_records_config_hash_and_robot_model(cmu_result):
    robot, _ = cmu_result
    info = robot.source["retarget"]
    assert info["config"] == "bvh_cmu_cgspeed" and len(info["config_sha256"]) == 64
    assert info["robot_model_hash"] == model_hash(g1())
    assert set(info["group_scales"]) == {"legs", "torso", "arms"}
    assert robot.source["human"]["format"] == "bvh"
    # The planted-foot level of the targets was moved to the G1's flat-foot ankle height.
    assert info["planted_foot_height_m"] == pytest.approx(0.035, abs=1e-9)
    assert info["ground_height_m"] + info["vertical_shift_m"] == pytest.approx(info["planted_foot_height_m"])


def test_planted_frame_height_is_the_flat_foot_ankle_height():
    # sole contact spheres at z = -0.03 m (radius 0.005 m) in the ankle roll link frame
    assert planted_frame_height_m(g1(), "left_ankle_roll_link", "left") == pytest.approx(0.035)
    assert planted_frame_height_m(g1(), "left_toe_link", "left") == pytest.approx(0.015)


def test_flattening_keeps_the_heading_and_removes_tilt():
    yaw, pitch = 0.7, 0.4
    quat = np.array([[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]])
    tilt = np.array([np.cos(pitch / 2), 0, np.sin(pitch / 2), 0])
    from wbdata.rotations import quat_multiply_wxyz

    tilted = quat_multiply_wxyz(quat, tilt)
    flat = flatten_planted_orientations(np.repeat(tilted, 3, axis=0), np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(np.abs(np.sum(flat[2] * quat[0])), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(flat[0] * tilted[0])), 1.0, atol=1e-12)
    half = quat_multiply_wxyz(quat[0], np.array([np.cos(pitch / 4), 0, np.sin(pitch / 4), 0]))
    np.testing.assert_allclose(np.abs(np.sum(flat[1] * half)), 1.0, atol=1e-12)


def test_pico_sample_with_fingers_saves_and_loads(tmp_path):
    human = pico_human()
    robot, report = retarget_motion(human, "smpl24_pico", hand_model="dex3")
    assert robot.hand_model == "dex3" and robot.hand_joint_pos.shape == (human.num_frames, 14)
    assert report.verdict in ("ok", "suspect")
    assert report.ground_penetration_m.max < 0.02 and report.ground_float_m.max < 0.02
    # The hands reach where the scaled human's wrists are (manipulation data): a few centimetres.
    assert report.keypoint_pos_err_by_target_m["left_wrist_yaw_link"] < 0.06
    path = tmp_path / "pico.npz"
    robot.save(path)
    back = RobotMotion.load(path)
    np.testing.assert_array_equal(back.joint_pos_rad, robot.joint_pos_rad)
    assert back.hand_joint_names == robot.hand_joint_names and back.source == robot.source


def test_feet_of_the_robot_follow_the_locked_targets_on_the_pico_sample():
    """Planted robot feet sit on z = 0: the lowest sole point is within 1 cm of the floor while planted."""
    robot, report = retarget_motion(pico_human())
    poses = forward_kinematics(g1(), robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad)
    ankle_z = poses.pos("left_ankle_roll_link")[:, 2]
    assert np.percentile(ankle_z, 5) == pytest.approx(0.035, abs=0.01)
    assert report.foot_skating_m_s.p95 < 0.1


# ------------------------------------------------------------------------------------------------ stage and CLI


def test_cli_file_mode_writes_the_npz_contract_and_prints_the_report(tmp_path):
    out = tmp_path / "robot.npz"
    result = CliRunner().invoke(cli, ["retarget", str(sample_capture_path()), "-o", str(out), "--json"])
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1
    report = lines[0]
    assert report["frames"] == pico_human().num_frames and report["frames_per_second"] > 0
    assert report["solve_seconds"] > 0 and report["config"] == "smpl24_pico" and report["output"] == str(out)
    with np.load(out) as z:
        assert z["root_pos"].shape == (report["frames"], 3) and z["root_quat_wxyz"].shape == (report["frames"], 4)
        assert z["q"].shape == (report["frames"], 29) and tuple(z["joint_names"]) == g1().actuated_joint_names
        assert float(z["fps"]) == pico_human().fps


def test_cli_usage_and_input_errors_are_one_line(tmp_path):
    runner = CliRunner()
    usage = runner.invoke(cli, ["retarget"])
    assert usage.exit_code == 2 and "give either FILE" in usage.output
    assert runner.invoke(cli, ["retarget", str(sample_capture_path())]).exit_code == 2  # no -o
    missing = runner.invoke(cli, ["retarget", str(tmp_path / "nope.bvh"), "-o", str(tmp_path / "x.npz")])
    assert missing.exit_code == 1 and missing.output.startswith("error: ") and "Traceback" not in missing.output
    bad_config = runner.invoke(
        cli, ["retarget", str(sample_capture_path()), "-o", str(tmp_path / "x.npz"), "--config", "nope"]
    )
    assert bad_config.exit_code == 1 and "no packaged retarget config 'nope'" in bad_config.output


def test_segment_outputs_are_numbered_when_a_capture_splits(tmp_path):
    assert segment_output(tmp_path / "a.npz", 0, 1) == tmp_path / "a.npz"
    assert [segment_output(tmp_path / "a.npz", i, 2) for i in range(2)] == [
        tmp_path / "a.seg000.npz",
        tmp_path / "a.seg001.npz",
    ]
    assert segment_output(tmp_path / "a", 1, 2) == tmp_path / "a.seg001.npz"  # no suffix: .npz


def test_workspace_mode_is_idempotent_and_resumable(tmp_path):
    from pipelines.ingest import ingest_paths
    from pipelines.retarget import retarget_workspace
    from wbdata.capture.config import IngestConfig
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    assert [r.status for r in ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), jobs=1)] == [
        "accepted"
    ]
    runner = CliRunner()
    first = runner.invoke(cli, ["retarget", "--ws", str(ws.root), "--json", "--jobs", "1"])
    assert first.exit_code == 0, first.output
    (done,) = [json.loads(line) for line in first.output.splitlines() if line.strip()]
    assert done["status"] == "done" and done["config"] == "smpl24_pico"
    robot = RobotMotion.load(ws.root / done["robot_file"])
    assert robot.num_frames == done["frames"]
    quality = json.loads((ws.root / done["artifact_dir"] / "quality.json").read_text())
    assert quality["verdict"] == done["verdict"]
    with ws.catalog() as catalog:
        assert catalog.artifact(done["artifact_dir"].rsplit("/", 1)[-1]).stage == "retarget"
    # A re-run is a no-op: same artifact, reported as cached.
    (again,) = list(retarget_workspace(ws, jobs=1))
    assert again.status == "cached" and again.artifact_dir == done["artifact_dir"]
    # Another config makes a new artifact beside the old one.
    (other,) = list(retarget_workspace(ws, "bvh_cmu_cgspeed", jobs=1))
    assert other.status == "done" and other.artifact_dir != done["artifact_dir"]
