"""Quality measurements (wbdata/retarget/quality/measures.py): each metric on a constructed robot motion with a
known answer; the verdict of a whole clip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.shared_data import official_g1
from wbdata.errors import MotionValidationError
from wbdata.motion import RobotMotion
from wbdata.retarget.quality import (
    mean_abs_jerk_rad_s3,
    quality_report,
    sole_spheres_world_m,
)
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot import g1
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import quat_multiply_wxyz

from ..robot.helpers import OFFICIAL

FPS = 50.0
NAMES = g1().actuated_joint_names
TARGETS = ("pelvis", "left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link")
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def official():
    official_g1("meshes", what="official G1 meshes")
    return OFFICIAL


def standing_height_m() -> float:
    """Root height that puts the zero pose's lowest sole point exactly on z = 0."""
    poses = forward_kinematics(g1(), np.array([0.0, 0.0, 1.0]), IDENTITY, np.zeros(29))
    centres, radius = sole_spheres_world_m(g1(), poses)
    return 1.0 - (centres[..., 2].min() - radius)


def robot_motion(num_frames=100, *, speed_m_s=0.0, height_offset_m=0.0, q=None) -> RobotMotion:
    root = np.zeros((num_frames, 3))
    root[:, 0] = speed_m_s * np.arange(num_frames) / FPS
    root[:, 2] = standing_height_m() + height_offset_m
    q = np.zeros((num_frames, 29)) if q is None else q
    return RobotMotion(root, np.tile(IDENTITY, (num_frames, 1)), q, FPS)


def targets_of(robot: RobotMotion, *, pos_offset_m=None, ori_offset_wxyz=None, pos_weight=None) -> RetargetTargets:
    """Targets equal to the robot's own frame poses, optionally displaced: a known tracking error."""
    poses = forward_kinematics(g1(), robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad)
    pos = np.stack([poses.pos(n) for n in TARGETS], axis=1)
    quat = np.stack([poses.quat_wxyz(n) for n in TARGETS], axis=1)
    if pos_offset_m is not None:
        pos = pos + pos_offset_m
    if ori_offset_wxyz is not None:
        quat = quat_multiply_wxyz(quat, ori_offset_wxyz)
    k = len(TARGETS)
    return RetargetTargets(
        TARGETS, pos, quat, np.ones(k) if pos_weight is None else pos_weight, np.array([1.0, 0.0, 0.0, 1.0, 1.0]), FPS
    )


def report(robot, targets=None, contacts=None, *, converged=None, official_dir=None, params=None, solve_seconds=0.5):
    n = robot.num_frames
    return quality_report(
        targets or targets_of(robot),
        robot,
        np.ones((n, 2), bool) if contacts is None else contacts,
        solve_seconds=solve_seconds,
        ik_converged=np.ones(n, bool) if converged is None else converged,
        params=params,
        official_dir=official_dir,
    )


def test_a_perfect_standing_clip_is_ok(official):
    rep = report(robot_motion(), official_dir=official)
    assert rep.verdict == "ok" and rep.reasons == []
    assert rep.keypoint_pos_err_m.max == pytest.approx(0.0, abs=1e-12)
    assert rep.keypoint_ori_err_rad.max == pytest.approx(0.0, abs=1e-7)
    assert rep.foot_skating_m_s.max == pytest.approx(0.0, abs=1e-12)
    assert rep.ground_penetration_any_frame_max_m == pytest.approx(0.0, abs=1e-12)
    assert rep.ground_float_m.max == pytest.approx(0.0, abs=1e-12)
    assert rep.self_penetration_frames == 0 and rep.self_penetration_frames_checked == 100
    assert rep.frames == 100 and rep.frames_per_second == pytest.approx(200.0)
    json.dumps(rep.as_dict(), allow_nan=False)


def test_known_foot_slide_gives_that_skating_speed():
    robot = robot_motion(speed_m_s=0.3)  # the whole robot glides forward at 0.3 m/s with both feet planted
    rep = report(robot)
    assert rep.foot_skating_m_s.mean == pytest.approx(0.3, rel=1e-9)
    assert rep.foot_skating_m_s.p95 == pytest.approx(0.3, rel=1e-9)
    assert any(
        "foot_skating_m_s.p95" in r and r.startswith("reject") for r in [*report(robot_motion(speed_m_s=0.5)).reasons]
    )
    # only planted samples count: with no contact there is no skating at all
    none = report(robot, contacts=np.zeros((100, 2), bool))
    assert none.foot_skating_m_s.mean is None and none.contact_fraction == 0.0


def test_known_penetration_and_float():
    sunk = report(robot_motion(height_offset_m=-0.03))
    assert sunk.ground_penetration_m.max == pytest.approx(0.03, abs=1e-9)
    assert sunk.ground_penetration_any_frame_max_m == pytest.approx(0.03, abs=1e-9)
    assert sunk.ground_float_m.max == 0.0
    assert any(r.startswith("suspect: ground_penetration_any_frame_max_m = 0.03") for r in sunk.reasons)
    floating = report(robot_motion(height_offset_m=0.05))
    assert floating.ground_float_m.p95 == pytest.approx(0.05, abs=1e-9)
    assert floating.ground_penetration_m.max == 0.0
    assert any(r.startswith("suspect: ground_float_m.p95") for r in floating.reasons)


def test_known_keypoint_errors():
    robot = robot_motion()
    offset = np.zeros((len(TARGETS), 3))
    offset[3] = [0.0, 0.08, 0.0]  # left wrist target 8 cm off
    offset[4] = [5.0, 0.0, 0.0]  # right wrist 5 m off, but with position weight 0: not a position target
    yaw = 0.4
    rot = np.tile(IDENTITY, (len(TARGETS), 1))
    rot[0] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]  # pelvis target yawed 0.4 rad
    rep = report(
        robot,
        targets_of(robot, pos_offset_m=offset, ori_offset_wxyz=rot, pos_weight=np.array([1.0, 1.0, 1.0, 1.0, 0.0])),
    )
    assert rep.keypoint_pos_err_m.mean == pytest.approx(0.08 / 4, abs=1e-12)  # 4 position targets
    assert rep.keypoint_pos_err_by_target_m["left_wrist_yaw_link"] == pytest.approx(0.08)
    assert "right_wrist_yaw_link" not in rep.keypoint_pos_err_by_target_m
    assert rep.keypoint_ori_err_rad.mean == pytest.approx(0.4 / 3, abs=1e-7)  # 3 orientation targets
    assert rep.keypoint_ori_err_by_target_rad["pelvis"] == pytest.approx(0.4, abs=1e-7)


def test_self_collision_frames_are_counted(official):
    q = np.zeros((50, 29))
    q[10:20, NAMES.index("left_shoulder_roll_joint")] = -0.6  # upper arm inside the torso in 10 frames
    rep = report(robot_motion(50, q=q), official_dir=official)
    assert rep.self_penetration_frames == 10 and rep.self_penetration_fraction == pytest.approx(0.2)
    assert rep.self_penetration_max_depth_m > 0.05
    assert rep.self_penetration_pairs == {"left_shoulder_yaw_link|torso_link": 10}
    assert rep.self_collision_geometry == "official_meshes" and rep.self_collision_note == ""
    assert rep.verdict == "reject" and any("self_penetration_fraction" in r for r in rep.reasons)
    sparse = report(robot_motion(50, q=q), official_dir=official, params={"measure": {"self_collision_stride": 5}})
    assert sparse.self_penetration_frames_checked == 10 and sparse.self_penetration_frames == 2


def test_self_collision_runs_on_the_embedded_hulls_by_default(monkeypatch):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    q = np.zeros((50, 29))
    q[10:20, NAMES.index("left_shoulder_roll_joint")] = -0.6  # upper arm inside the torso in 10 frames
    rep = report(robot_motion(50, q=q))
    assert rep.self_collision_geometry == "embedded_hulls" and "embedded convex hulls" in rep.self_collision_note
    assert rep.self_penetration_frames == 10 and rep.self_penetration_max_depth_m > 0.05
    assert rep.self_penetration_pairs == {"left_shoulder_yaw_link|torso_link": 10}
    assert rep.verdict == "reject" and not any("not checked" in r for r in rep.reasons)
    free = report(robot_motion())
    assert free.self_penetration_frames == 0 and free.verdict == "ok", free.reasons


def test_joint_limit_hits_jitter_and_ik_convergence():
    q = np.zeros((100, 29))
    knee = NAMES.index("left_knee_joint")
    q[:10, knee] = g1().actuated_joints[knee].position_limits_rad[1]  # at the upper limit in 10 frames
    converged = np.ones(100, bool)
    converged[:5] = False
    rep = report(robot_motion(q=q), converged=converged)
    assert rep.joint_limit_hit_fraction == pytest.approx(0.1)
    assert rep.joint_limit_hits_by_joint == {"left_knee_joint": pytest.approx(0.1)}
    assert rep.ik_nonconverged_fraction == pytest.approx(0.05)
    assert any(r.startswith("suspect: ik_nonconverged_fraction") for r in rep.reasons)


def test_jitter_is_the_mean_absolute_jerk():
    t = np.arange(60) / FPS
    q = np.zeros((60, 29))
    q[:, 12] = t**3  # jerk exactly 6 rad/s^3 on one joint of 29
    assert mean_abs_jerk_rad_s3(q, FPS, np.ones(60, bool)) == pytest.approx(6.0 / 29, rel=1e-6)
    noisy = q + np.random.default_rng(0).normal(scale=0.01, size=q.shape)
    assert mean_abs_jerk_rad_s3(noisy, FPS, np.ones(60, bool)) > 1000.0
    assert mean_abs_jerk_rad_s3(q[:3], FPS, np.ones(3, bool)) is None


def test_a_clip_without_valid_frames_is_rejected():
    robot = robot_motion(20)
    rep = report(robot.replace(frame_valid=np.zeros(20, bool)), targets_of(robot))
    assert rep.verdict == "reject" and rep.reasons[0] == "reject: no valid frame to measure"
    assert rep.keypoint_pos_err_m.mean is None and rep.jitter_mean_abs_jerk_rad_s3 is None
    json.dumps(rep.as_dict(), allow_nan=False)


def test_bad_input_is_a_typed_error():
    robot = robot_motion()
    with pytest.raises(MotionValidationError, match="frames"):
        report(robot, targets_of(robot_motion(90)))
    wrong = targets_of(robot)
    wrong = RetargetTargets(
        ("pelvis", "no_such_link", *TARGETS[2:]),
        wrong.pos_world_m,
        wrong.quat_world_wxyz,
        wrong.pos_weight,
        wrong.ori_weight,
        FPS,
    )
    with pytest.raises(MotionValidationError, match="no_such_link"):
        report(robot, wrong)
    with pytest.raises(MotionValidationError, match="ik_converged"):
        report(robot, converged=np.ones(100))
    with pytest.raises(MotionValidationError, match="contacts"):
        report(robot, contacts=np.ones((100, 3), bool))
