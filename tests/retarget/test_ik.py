"""The placo IK: recovers known G1 configurations from their own FK keypoints, keeps the limits, is deterministic,
does not collapse on the first frame."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wbdata.errors import RetargetError
from wbdata.retarget.config import load_config, with_self_collision
from wbdata.retarget.ik import PlacoRetargetSolver, joint_limits
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot import g1
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import heading_rad, quat_wxyz_to_matrix

FPS = 30.0
LOWER, UPPER, VELOCITY = joint_limits(g1())


def smooth_g1_trajectory(num_frames: int, seed: int, amplitude: float = 0.35):
    """A seeded smooth trajectory well inside the limits and below half the speed limits: root walking along x
    and turning, every joint a sum of two slow sinusoids around the middle of a band of its range."""
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / FPS
    middle = 0.5 * (LOWER + UPPER)
    half = 0.5 * (UPPER - LOWER) * amplitude
    centre = middle + rng.uniform(-0.5, 0.5, size=29) * (0.5 * (UPPER - LOWER) - half)
    freq = rng.uniform(0.2, 0.8, size=(2, 29))
    phase = rng.uniform(0, 2 * np.pi, size=(2, 29))
    q = centre + half * 0.5 * (
        np.sin(2 * np.pi * freq[0] * t[:, None] + phase[0]) + np.sin(2 * np.pi * freq[1] * t[:, None] + phase[1])
    )
    assert np.all(np.abs(np.diff(q, axis=0)) * FPS < 0.5 * VELOCITY)
    yaw = 0.4 * np.sin(0.5 * t) + 1.0
    root_pos = np.stack([0.5 * t + 3.0, -2.0 + 0.1 * np.sin(t), 0.75 + 0.03 * np.sin(2 * t)], axis=1)
    root_quat = np.stack([np.cos(yaw / 2), 0.02 * np.sin(t), 0.03 * np.cos(t), np.sin(yaw / 2)], axis=1)
    root_quat /= np.linalg.norm(root_quat, axis=1, keepdims=True)
    return root_pos, root_quat, np.clip(q, LOWER, UPPER)


def fk_targets(config, root_pos, root_quat, q) -> RetargetTargets:
    """The config's target frames, placed exactly where the robot in these configurations has them."""
    poses = forward_kinematics(g1(), root_pos, root_quat, q)
    idx = [poses.index(f) for f in config.frame_names]
    from wbdata.rotations import matrix_to_quat_wxyz

    return RetargetTargets(
        frame_names=config.frame_names,
        pos_world_m=poses.pos_world_m[:, idx],
        quat_world_wxyz=matrix_to_quat_wxyz(poses.rot_world[:, idx]),
        pos_weight=config.stage_costs(1)[0],
        ori_weight=config.stage_costs(1)[1],
        fps=FPS,
    )


@pytest.fixture(scope="module")
def config():
    # Self-collision avoidance off: these random configurations are not checked for self-contact (the avoidance
    # would rightly move a colliding one off its targets); the avoidance has its own tests (test_self_collision.py).
    return with_self_collision(load_config("smpl24_pico"), False)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ik_recovers_known_configurations_from_their_fk_keypoints(config, seed):
    root_pos, root_quat, q = smooth_g1_trajectory(90, seed)
    result = PlacoRetargetSolver(config, FPS).solve(fk_targets(config, root_pos, root_quat, q))
    err = np.abs(result.joint_pos_rad - q)
    # The first frame starts from the standing pose, elsewhere, and converges; then every frame tracks.
    assert err.max() < 5e-3, f"max joint error {err.max():.4f} rad at joint {np.unravel_index(err.argmax(), err.shape)}"
    assert err.mean() < 2e-4
    np.testing.assert_allclose(result.root_pos_world_m, root_pos, atol=1e-4)
    assert np.all(np.abs(np.sum(result.root_quat_world_wxyz * root_quat, axis=1)) > np.cos(np.radians(0.5) / 2))
    assert result.converged.mean() > 0.95
    assert result.solve_seconds > 0 and result.iterations[0] > result.iterations[1:].max()


def test_tight_tolerance_recovers_the_joints_to_a_microradian(config):
    root_pos, root_quat, q = smooth_g1_trajectory(30, 3)
    tight = dataclasses.replace(
        config, solver=dataclasses.replace(config.solver, convergence_tol=1e-9, max_iterations_per_frame=(0, 30))
    )
    result = PlacoRetargetSolver(tight, FPS).solve(fk_targets(config, root_pos, root_quat, q))
    assert np.abs(result.joint_pos_rad - q).max() < 1e-5


def test_limits_hold_even_for_targets_the_robot_cannot_follow(config):
    """Targets that jump (teleport half a metre, flip the arms) and leave the joint range: the IK output stays
    inside the position limits and moves no joint faster than its speed limit between frames."""
    root_pos, root_quat, q = smooth_g1_trajectory(60, 4, amplitude=0.6)
    q = q.copy()
    q[30:] = np.clip(q[30:] + 1.5 * np.sign(np.random.default_rng(0).normal(size=29)), LOWER - 0.5, UPPER + 0.5)
    root_pos = root_pos.copy()
    root_pos[30:, 0] += 0.5
    targets = fk_targets(config, root_pos, root_quat, q)
    result = PlacoRetargetSolver(config, FPS).solve(targets)
    out = result.joint_pos_rad
    assert np.all(out >= LOWER - 1e-9) and np.all(out <= UPPER + 1e-9)
    step = np.abs(np.diff(out, axis=0))
    # The per-frame box is widened by a 1e-7 rad numerical margin (see ik._BOX_MARGIN_RAD).
    assert np.all(step <= VELOCITY / FPS + 2e-7)
    assert step.max() > 0.5 * (VELOCITY / FPS).min()  # the jump really was velocity-limited, not trivially slow


def test_same_input_gives_identical_arrays(config):
    targets = fk_targets(config, *smooth_g1_trajectory(40, 5))
    a = PlacoRetargetSolver(config, FPS).solve(targets)
    solver = PlacoRetargetSolver(config, FPS)
    b = solver.solve(targets)
    c = solver.solve(targets)  # a reused solver starts afresh
    for other in (b, c):
        np.testing.assert_array_equal(a.joint_pos_rad, other.joint_pos_rad)
        np.testing.assert_array_equal(a.root_pos_world_m, other.root_pos_world_m)
        np.testing.assert_array_equal(a.root_quat_world_wxyz, other.root_quat_world_wxyz)
    # The per-frame box lives in the model's position limits while solving; afterwards they are the limits again.
    np.testing.assert_array_equal(solver.model.lowerPositionLimit[solver.q_index], LOWER)
    np.testing.assert_array_equal(solver.model.upperPositionLimit[solver.q_index], UPPER)


def test_first_frame_starts_standing_under_the_pelvis_with_its_heading(config):
    """A clip that starts far from the origin and facing backwards converges on its first frame (no collapse)."""
    root_pos, root_quat, q = smooth_g1_trajectory(5, 6)
    yaw = np.pi - 0.2
    root_quat[:] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    root_pos[:, :2] += [40.0, -25.0]
    result = PlacoRetargetSolver(config, FPS).solve(fk_targets(config, root_pos, root_quat, q))
    assert result.converged[0]
    assert np.abs(result.joint_pos_rad[0] - q[0]).max() < 0.02
    assert float(heading_rad(quat_wxyz_to_matrix(result.root_quat_world_wxyz[0]))) == pytest.approx(yaw, abs=1e-3)


def test_targets_for_other_frames_are_refused(config):
    targets = fk_targets(config, *smooth_g1_trajectory(3, 7))
    other = RetargetTargets(
        targets.frame_names[:-1],
        targets.pos_world_m[:, :-1],
        targets.quat_world_wxyz[:, :-1],
        targets.pos_weight[:-1],
        targets.ori_weight[:-1],
        FPS,
    )
    with pytest.raises(RetargetError, match="frames"):
        PlacoRetargetSolver(config, FPS).solve(other)
    with pytest.raises(RetargetError, match="fps"):
        PlacoRetargetSolver(config, 2 * FPS).solve(targets)


def _unreachable_ankle_targets(config, stretch_m: float) -> RetargetTargets:
    """FK targets of a trajectory with nearly straight knees (0.15 rad), whose ankle targets are then pushed
    ``stretch_m`` further from their hips: beyond the leg's reach, so the best the IK can do is a straight knee,
    where the ankle's Jacobian along the knee vanishes (the straight-knee case of wbdata/retarget/ik.py)."""
    names = g1().actuated_joint_names
    root_pos, root_quat, q = smooth_g1_trajectory(60, 8)
    q = q.copy()
    for side in ("left", "right"):
        q[:, names.index(f"{side}_knee_joint")] = 0.15
        q[:, names.index(f"{side}_hip_pitch_joint")] = -0.1
        q[:, names.index(f"{side}_ankle_pitch_joint")] = -0.05
    targets = fk_targets(config, root_pos, root_quat, q)
    poses = forward_kinematics(g1(), root_pos, root_quat, q)
    pos = np.array(targets.pos_world_m)
    for side in ("left", "right"):
        k = targets.frame_names.index(f"{side}_ankle_roll_link")
        hip = poses.pos(f"{side}_hip_pitch_link")
        away = pos[:, k] - hip
        pos[:, k] = hip + away * (1.0 + stretch_m / np.linalg.norm(away, axis=1, keepdims=True))
    return RetargetTargets(
        targets.frame_names, pos, targets.quat_world_wxyz, targets.pos_weight, targets.ori_weight, FPS
    )


def test_adaptive_damping_converges_where_plain_steps_jump_across_a_straight_knee(config):
    """Plain damped steps (the solver without the option, 8 steps) oscillate across the straight knee on every
    frame; with adaptive damping most frames converge and the knee stops jittering from frame to frame."""
    from wbdata.retarget.config import ADAPTIVE_DAMPING_OFF

    targets = _unreachable_ankle_targets(config, 0.03)
    plain = dataclasses.replace(
        config,
        solver=dataclasses.replace(
            config.solver, adaptive_damping=ADAPTIVE_DAMPING_OFF, max_iterations_per_frame=(0, 8)
        ),
    )
    knee = g1().actuated_joint_names.index("left_knee_joint")
    old = PlacoRetargetSolver(plain, FPS).solve(targets)
    new = PlacoRetargetSolver(config, FPS).solve(targets)
    assert old.converged[1:].mean() < 0.1  # the case really defeats plain steps
    assert new.converged[1:].mean() > 0.75
    jitter = [np.std(np.diff(r.joint_pos_rad[5:, knee])) for r in (old, new)]
    assert jitter[1] < 0.6 * jitter[0], jitter


def test_constant_velocity_start_continues_the_last_change_and_stays_in_the_box(config):
    """Known answers: the base moves on by the same rigid motion in its own frame (yaw 0.2 -> 0.5 gives 0.8; the
    translation turns with it), each joint by its last change, clipped to the box."""
    from wbdata.retarget.ik import extrapolated_configuration

    solver = PlacoRetargetSolver(config, FPS)
    nq = solver.model.nq

    def base(xyz, yaw):  # placo configuration: xyz, quaternion xyzw, joints
        q = np.zeros(nq)
        q[:3], q[3:7] = xyz, [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]
        return q

    q_a, q_b = base([0.0, 0.0, 0.7], 0.2), base([0.1, 0.05, 0.7], 0.5)
    q_a[solver.q_index], q_b[solver.q_index] = 0.1, 0.2
    q_a[solver.q_index[3]], q_b[solver.q_index[3]] = 0.3, 0.5  # would go to 0.7, beyond its box
    lower, upper = np.full(29, -1.0), np.full(29, 1.0)
    upper[3] = 0.6
    q = extrapolated_configuration(solver.model, q_a, q_b, solver.q_index, lower, upper)
    rot = lambda yaw: np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    # T_c = T_b T_a^-1 T_b: p_c = p_b + R_b R_a^T (p_b - p_a)
    want_xyz = q_b[:3] + rot(0.5) @ rot(0.2).T @ (q_b[:3] - q_a[:3])
    np.testing.assert_allclose(q[:3], want_xyz, atol=1e-12)
    assert abs(float(q[3:7] @ [0.0, 0.0, np.sin(0.4), np.cos(0.4)])) == pytest.approx(1.0, abs=1e-12)
    want = np.full(29, 0.3)
    want[3] = 0.6
    np.testing.assert_allclose(q[solver.q_index], want, atol=1e-12)


def test_constant_velocity_start_tracks_as_well_in_fewer_steps(config):
    """On known configurations the constant-velocity start reaches the same accuracy as starting from the previous
    frame, with fewer QP steps per warm frame."""
    from wbdata.retarget.config import SolverConfig

    root_pos, root_quat, q = smooth_g1_trajectory(90, 0)
    targets = fk_targets(config, root_pos, root_quat, q)
    results = {}
    for start in ("previous", "constant_velocity"):
        solver_config: SolverConfig = dataclasses.replace(config.solver, warm_start=start)
        results[start] = PlacoRetargetSolver(dataclasses.replace(config, solver=solver_config), FPS).solve(targets)
    for result in results.values():
        err = np.abs(result.joint_pos_rad - q)
        assert err.max() < 5e-3 and err.mean() < 2e-4
        assert result.converged.mean() > 0.95
    steps = {k: r.iterations[2:].mean() for k, r in results.items()}
    assert steps["constant_velocity"] < 0.85 * steps["previous"], steps
