"""Self-collision avoidance in the retargeting IK (``solver.self_collision``: embedded hulls, on by default).

Known answers on targets built from the G1 itself (forward kinematics of a standing pose), so that tracking them
exactly is possible: a right wrist asked to go into the right hip goes there without the avoidance and is held out
with it; a motion that comes near nothing is solved bit-identically with and without; outputs are deterministic.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import placo
import pytest

from tests.retarget.g1_motions import INTO_HIP_RAD, frame_targets, standing_pose, standing_then_moving_to
from wbdata.errors import SchemaError
from wbdata.retarget.config import load_config, parse_config, with_self_collision
from wbdata.retarget.config.loading import packaged_config_names
from wbdata.retarget.ik import PlacoRetargetSolver, joint_limits
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.collision_geometry import body_collision_shapes, g1_collision_hulls
from wbdata.robot.collision_pairs import g1_collision_pairs
from wbdata.robot.description import g1
from wbdata.robot.urdf import urdf_path
from wbdata.schema import load_yaml

CONFIG = "bvh_cmu_cgspeed"
FPS = 50.0
WRIST, HIP = "right_wrist_yaw_link", "right_hip_roll_link"


@pytest.fixture(scope="module")
def robot():
    return placo.RobotWrapper(str(urdf_path(g1(), geometry=False)), placo.Flags.ignore_collisions)


def _pair_distances_m(robot, result, link_a: str, link_b: str) -> np.ndarray:
    """(T,) the signed distance of two links' exact shapes (embedded hulls, primitives; coal) along an IK result, m."""
    import coal

    shapes = body_collision_shapes(g1(), g1_collision_hulls(), (link_a, link_b))
    request, res = coal.DistanceRequest(), coal.DistanceResult()
    out = []
    for t in range(len(result.joint_pos_rad)):
        robot.state.q = _configuration(robot, result, t)
        robot.update_kinematics()
        placed = {}
        for link in (link_a, link_b):
            transform = robot.get_T_world_frame(link)
            placed[link] = [(shape, transform @ pose) for shape, pose in shapes[link]]
        best = np.inf
        for shape_a, pose_a in placed[link_a]:
            for shape_b, pose_b in placed[link_b]:
                res.clear()
                at_a = coal.Transform3s(pose_a[:3, :3], pose_a[:3, 3])
                at_b = coal.Transform3s(pose_b[:3, :3], pose_b[:3, 3])
                best = min(best, coal.distance(shape_a, at_a, shape_b, at_b, request, res))
        out.append(best)
    return np.array(out)


@pytest.fixture(scope="module")
def wrist_into_hip(robot):
    """Targets of the G1 itself: standing, then the right arm moving (1 s) into a pose with the wrist inside the hip,
    held for 0.4 s."""
    config = load_config(CONFIG)
    return config, frame_targets(robot, config, standing_then_moving_to(robot, config, INTO_HIP_RAD))


def test_avoidance_is_on_in_the_packaged_configs():
    for name in packaged_config_names():
        sc = load_config(name).solver.self_collision
        assert sc.enabled and 0 <= sc.margin_m < sc.trigger_m and sc.weight > 0, name


def test_a_wrist_asked_into_the_hip_is_pushed_out(robot, wrist_into_hip):
    config, targets = wrist_into_hip
    off = PlacoRetargetSolver(with_self_collision(config, False), FPS).solve(targets)
    on = PlacoRetargetSolver(config, FPS).solve(targets)
    d_off = _pair_distances_m(robot, off, WRIST, HIP)
    d_on = _pair_distances_m(robot, on, WRIST, HIP)
    assert d_off.min() < -0.02, f"without avoidance the wrist should go into the hip (min {d_off.min():.4f} m)"
    margin = config.solver.self_collision.margin_m
    assert d_on.min() > margin - 0.003, f"with avoidance: min hull distance {d_on.min():.4f} m"
    assert on.converged.mean() >= 0.9
    lower, upper, velocity = joint_limits(g1())
    q = on.joint_pos_rad
    assert np.all(q >= lower - 1e-6) and np.all(q <= upper + 1e-6)
    assert np.all(np.abs(np.diff(q, axis=0)) <= velocity * config.solver.velocity_limit_scale / FPS + 1e-6)
    # the avoidance moves the right arm and hip (and a little of the rest, the pelvis tilting), the feet stay put
    names = g1().actuated_joint_names
    left_arm = [i for i, n in enumerate(names) if n.startswith(("left_shoulder", "left_elbow", "left_wrist"))]
    assert np.abs(on.joint_pos_rad[:, left_arm] - off.joint_pos_rad[:, left_arm]).max() < 0.1
    for foot in ("left_ankle_roll_link", "right_ankle_roll_link"):
        k = config.frame_names.index(foot)
        error = np.linalg.norm(_frame_positions_m(robot, on, foot) - targets.pos_world_m[:, k], axis=1)
        assert error.max() < 0.01, (foot, error.max())


def _configuration(robot, result, t: int) -> np.ndarray:
    q = robot.state.q.copy()
    q[:3] = result.root_pos_world_m[t]
    w, x, y, z = result.root_quat_world_wxyz[t]
    q[3:7] = [x, y, z, w]
    for name, value in zip(g1().actuated_joint_names, result.joint_pos_rad[t]):
        q[robot.get_joint_offset(name)] = value
    return q


def _frame_positions_m(robot, result, frame: str) -> np.ndarray:
    out = []
    for t in range(len(result.joint_pos_rad)):
        robot.state.q = _configuration(robot, result, t)
        robot.update_kinematics()
        out.append(robot.get_T_world_frame(frame)[:3, 3])
    return np.array(out)


#: A left-arm pose (rad) whose upper arm is ~4 cm deep in the torso (hulls): the arm rolled in across the chest.
INTO_TORSO_RAD = {
    "left_shoulder_pitch_joint": 0.0,
    "left_shoulder_roll_joint": -0.3,
    "left_shoulder_yaw_joint": 0.0,
    "left_elbow_joint": 0.3,
}


def test_an_upper_arm_asked_into_the_torso_is_pushed_out(robot):
    config = load_config(CONFIG)
    targets = frame_targets(robot, config, standing_then_moving_to(robot, config, INTO_TORSO_RAD))
    off = PlacoRetargetSolver(with_self_collision(config, False), FPS).solve(targets)
    on = PlacoRetargetSolver(config, FPS).solve(targets)
    d_off = _pair_distances_m(robot, off, "left_shoulder_yaw_link", "torso_link")
    assert d_off.min() < -0.02, f"without avoidance the upper arm should go into the torso (min {d_off.min():.4f} m)"
    # (the soft rows, weight 1e4, trade a few mm of the margin against the target 4 cm deep: -1.4 mm at worst; 43 mm without)
    for link in ("left_shoulder_roll_link", "left_shoulder_yaw_link", "left_elbow_link"):
        d_on = _pair_distances_m(robot, on, link, "torso_link")
        assert d_on.min() > -0.003, f"with avoidance: {link} | torso min hull distance {d_on.min():.4f} m"
    assert on.converged.mean() >= 0.9


def test_output_is_deterministic(wrist_into_hip):
    config, targets = wrist_into_hip
    a = PlacoRetargetSolver(config, FPS).solve(targets)
    b = PlacoRetargetSolver(config, FPS).solve(targets)
    for field in ("root_pos_world_m", "root_quat_world_wxyz", "joint_pos_rad", "converged", "iterations"):
        assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), field


def test_a_reused_solver_gives_a_fresh_ones_output(wrist_into_hip):
    """retarget_human reuses one solver per thread and (config, rate): a solve in between changes nothing."""
    from wbdata.retarget.ik import reusable_solver

    config, targets = wrist_into_hip
    solver = reusable_solver(config, FPS)
    assert reusable_solver(config, FPS) is solver
    backwards = dataclasses.replace(
        targets, pos_world_m=targets.pos_world_m[::-1].copy(), quat_world_wxyz=targets.quat_world_wxyz[::-1].copy()
    )
    solver.solve(backwards)
    reused = solver.solve(targets)
    fresh = PlacoRetargetSolver(config, FPS).solve(targets)
    for field in ("root_pos_world_m", "root_quat_world_wxyz", "joint_pos_rad", "converged", "iterations"):
        assert getattr(reused, field).tobytes() == getattr(fresh, field).tobytes(), field


def test_a_motion_far_from_contact_is_unchanged(robot):
    """Arms out to the sides, swinging: no pair comes within the margin, so no frame is solved again and the output
    is the unconstrained solve's, bit for bit."""
    config = load_config(CONFIG)
    standing = standing_pose(robot, config)
    frames = np.repeat(standing[None], 40, axis=0)
    for name, sign in (("left_shoulder_roll_joint", 1.0), ("right_shoulder_roll_joint", -1.0)):
        frames[:, robot.get_joint_offset(name)] = sign * (1.2 + 0.2 * np.sin(np.arange(40) / 6.0))
    targets = frame_targets(robot, config, frames)
    solver = PlacoRetargetSolver(config, FPS)
    on = solver.solve(targets)
    off = PlacoRetargetSolver(with_self_collision(config, False), FPS).solve(targets)
    assert solver.resolved_frames == 0
    for field in ("root_pos_world_m", "root_quat_world_wxyz", "joint_pos_rad", "converged", "iterations"):
        assert getattr(on, field).tobytes() == getattr(off, field).tobytes(), field


def _single_constrained_pass(solver: PlacoRetargetSolver, targets: RetargetTargets) -> np.ndarray:
    """(T, nq) the trajectory solved in one pass with the constraint on every frame (the reference the two-pass
    solve stands for)."""
    from wbdata.retarget.ik import _Trajectory
    from wbdata.rotations import quat_wxyz_to_matrix

    n = targets.num_frames
    trajectory = _Trajectory(np.empty((n, solver.robot.model.nq)), np.zeros(n, bool), np.zeros(n, np.int64))
    pos, rot = targets.pos_world_m, quat_wxyz_to_matrix(targets.quat_world_wxyz)
    try:
        solver._solve_frames(pos, rot, trajectory, 0, True)
    finally:
        solver.set_box(solver.lower_rad, solver.upper_rad)
        for stage in solver.stages:
            stage.set_collision(False)
    return trajectory.q


def test_the_two_passes_give_the_single_constrained_pass(wrist_into_hip):
    """Solving without the constraint, then again from the first of the frames that come within the margin, gives
    the trajectory of one pass with the constraint everywhere, and solves only part of it twice."""
    config, targets = wrist_into_hip
    solver = PlacoRetargetSolver(config, FPS)
    two_pass = solver.solve(targets)
    assert 0 < solver.resolved_frames < targets.num_frames
    single = _single_constrained_pass(PlacoRetargetSolver(config, FPS), targets)
    np.testing.assert_allclose(two_pass.joint_pos_rad, single[:, solver.q_index], rtol=0, atol=1e-4)
    np.testing.assert_allclose(two_pass.root_pos_world_m, single[:, :3], rtol=0, atol=1e-4)


def test_the_clearance_check_reads_the_exact_shapes_distance(robot, wrist_into_hip):
    """MuJoCo's distance of the wrist and the hip (the clearance check's) equals coal's on the same shapes where it
    is under the threshold; beyond it, or with the pair excluded, the check does not report it."""
    from wbdata.retarget.clearance import ClearanceCheck

    config, targets = wrist_into_hip
    off = PlacoRetargetSolver(with_self_collision(config, False), FPS).solve(targets)
    exact = _pair_distances_m(robot, off, WRIST, HIP)
    qpos = np.concatenate([off.root_pos_world_m, off.root_quat_world_wxyz, off.joint_pos_rad], axis=1)
    only = _only_pair(HIP, WRIST)
    measured = ClearanceCheck.of_pairs(g1(), only, (), 0.03).min_distance_m(qpos)
    near = exact < 0.03
    assert near.any() and (~near).any()
    # pairs farther than half the threshold are reported too (MuJoCo's pair margin is the sum of the two geoms')
    assert (near & (exact > 0.015)).any()
    np.testing.assert_allclose(measured[near], exact[near], rtol=0, atol=2e-4)
    assert np.isinf(measured[~near]).all()
    excluded = ClearanceCheck.of_pairs(g1(), only, only.link_pairs, 0.03).min_distance_m(qpos)
    assert np.isinf(excluded).all()


def test_the_ik_flags_the_frames_mujoco_finds_near_contact(wrist_into_hip):
    """The IK's compiled check of a trajectory (which frames to solve again) flags exactly the frames where
    MuJoCo's collision pipeline on the same shapes and pairs finds a pair within the threshold."""
    from wbdata.retarget.clearance import ClearanceCheck

    config, targets = wrist_into_hip
    solver = PlacoRetargetSolver(config, FPS)
    off = PlacoRetargetSolver(with_self_collision(config, False), FPS).solve(targets)
    q = np.concatenate([off.root_pos_world_m, off.root_quat_world_wxyz[:, [1, 2, 3, 0]], off.joint_pos_rad], axis=1)
    qpos = np.concatenate([off.root_pos_world_m, off.root_quat_world_wxyz, off.joint_pos_rad], axis=1)
    for threshold in (0.0, 0.006):  # (overlapping; the IK's margin + 1 mm)
        flagged = solver.avoidance.near_frames(q, threshold)
        mujoco = ClearanceCheck.of_pairs(g1(), g1_collision_pairs(), (), threshold).min_distance_m(qpos)
        assert flagged.any() and not flagged.all()
        np.testing.assert_array_equal(flagged, np.isfinite(mujoco))


def _only_pair(a: str, b: str):
    from wbdata.robot.collision_pairs import CollisionPairs

    pairs = g1_collision_pairs()
    link_pair = (a, b) if (a, b) in pairs.link_pairs else (b, a)
    return CollisionPairs((link_pair,), np.zeros(1), pairs.path)


def test_option_off_is_the_config_without_the_block():
    path = load_config(CONFIG).path
    data = load_yaml(path)
    off = dict(data, solver=dict(data["solver"], self_collision=dict(data["solver"]["self_collision"], enabled=False)))
    without = dict(data, solver={k: v for k, v in data["solver"].items() if k != "self_collision"})
    assert parse_config(off, path).sha256 == parse_config(without, path).sha256
    assert parse_config(off, path).sha256 != parse_config(data, path).sha256


def test_pair_list_covers_the_wrist_and_hip(wrist_into_hip):
    assert tuple(sorted((WRIST, HIP))) in g1_collision_pairs().link_pairs


def test_bad_parameters_name_the_key():
    config = load_config(CONFIG)
    data = load_yaml(config.path)
    bad = dict(
        data,
        solver=dict(
            data["solver"],
            self_collision=dict(data["solver"]["self_collision"], excluded_pairs=[["pelvis", "no_such_link"]]),
        ),
    )
    with pytest.raises(SchemaError, match=r"solver\.self_collision\.excluded_pairs\[0\]\[1\]"):
        parse_config(bad, config.path)
    bad = dict(
        data, solver=dict(data["solver"], self_collision=dict(data["solver"]["self_collision"], trigger_m=0.001))
    )
    with pytest.raises(SchemaError, match=r"solver\.self_collision\.trigger_m"):
        parse_config(bad, config.path)


def test_the_cli_switch_turns_the_avoidance_off(tmp_path):
    """``wbdata retarget FILE --no-self-collision``: the recorded config has it off (another hash), the default on."""
    import subprocess
    import sys
    from pathlib import Path

    from wbdata.motion import RobotMotion
    from wbdata.sample_data import sample_capture_path

    repo = Path(__file__).resolve().parents[2]
    sources = {}
    for flag in ("--self-collision", "--no-self-collision"):
        out = tmp_path / f"{flag.strip('-')}.npz"
        done = subprocess.run(
            [sys.executable, "-m", "wbdata.cli", "retarget", str(sample_capture_path()), "-o", str(out), flag],
            capture_output=True,
            text=True,
            cwd=repo,
        )
        assert done.returncode in (0, 1), done.stderr
        sources[flag] = RobotMotion.load(out).source["retarget"]
    on, off = sources["--self-collision"], sources["--no-self-collision"]
    assert on["self_collision_avoidance"] is True and "self_collision_avoidance" not in off
    assert on["config_sha256"] == load_config(on["config_path"]).sha256 != off["config_sha256"]


def test_the_bundled_sample_converges_with_the_avoidance_on():
    """The sample's bend holds several binding pairs at once (pelvis | hip roll, upper arm | thigh); there the plain
    iteration cycled and 4.7 % of the frames were reported non-converged (the demo's verdict 'suspect')."""
    from wbdata.capture.registry import read_capture
    from wbdata.retarget.retarget import retarget_targets
    from wbdata.sample_data import sample_capture_path

    human = read_capture(sample_capture_path()).segments[0]
    targets, _, config, _ = retarget_targets(human, None)
    assert config.solver.self_collision.enabled
    solver = PlacoRetargetSolver(config, targets.fps)
    result = solver.solve(targets)
    assert solver.resolved_frames > 0
    assert result.converged.mean() >= 0.98
