"""The compiled IK step (wbdata.retarget.qp_step) against placo's solve of the same QP, its bound-constrained least
squares against scipy's, its rotation log against pinocchio's, and the IK with it against the IK through placo."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import lsq_linear

from wbdata.retarget.config import load_config, with_self_collision
from wbdata.retarget.ik import PlacoRetargetSolver
from wbdata.retarget.qp_step import KinematicTree, _bounded_least_squares, _log3_into, qp_step
from wbdata.retarget.targets import RetargetTargets
from wbdata.rotations import matrix_to_quat_wxyz

CONFIG = "bvh_cmu_cgspeed"
FPS = 50.0


@pytest.fixture(scope="module")
def solver():
    return PlacoRetargetSolver(load_config(CONFIG), FPS, compiled_steps=False)


def _random_state(solver, rng, spread_rad: float = 0.3) -> np.ndarray:
    """A configuration near the standing pose (joints within their limits), the pelvis moved and turned."""
    q = solver.robot.state.q.copy()
    q[:3] = [0.1, -0.2, 0.75] + rng.normal(size=3) * 0.05
    quat = rng.normal(size=4) * 0.2 + [0.0, 0.0, 0.0, 1.0]
    q[3:7] = quat / np.linalg.norm(quat)
    joints = np.asarray(solver.config.solver.initial_joint_pos_rad) + rng.normal(size=len(solver.q_index)) * spread_rad
    q[solver.q_index] = np.clip(joints, solver.lower_rad + 0.01, solver.upper_rad - 0.01)
    return q


def _frame_targets(solver, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The config's frames' (K, 3) positions and (K, 3, 3) rotations at ``q``."""
    robot = solver.robot
    robot.state.q = q
    robot.update_kinematics()
    transforms = [robot.get_T_world_frame(name) for name in solver.config.frame_names]
    return np.array([t[:3, 3] for t in transforms]), np.array([t[:3, :3] for t in transforms])


def _placo_step(solver, stage, q, pos, rot, damping) -> np.ndarray:
    """placo's step from ``q`` for damping ``damping``, through the IK's own stage (``_StageSolver.step``)."""
    stage.set_targets(pos, rot)
    stage.damping, stage.lm_damping = damping, 0.0
    solver.robot.state.q = q
    solver.robot.update_kinematics()
    return stage.step()


@pytest.mark.parametrize("box_rad", [None, 0.02])
def test_the_step_is_placos(solver, box_rad):
    """Targets a little away from random configurations: the same step as placo's KinematicsSolver.solve to 1e-10,
    with the joints free and with a tight box around them (many bounds active)."""
    rng = np.random.default_rng(11)
    stage = solver.stages[-1]
    tree = KinematicTree.of_model(solver.model, solver.config.frame_names)
    active, configured = 0, stage.damping
    try:
        for _ in range(8):
            q = _random_state(solver, rng)
            pos, rot = _frame_targets(solver, q)
            pos = pos + rng.normal(size=pos.shape) * 0.03
            rot = np.array([r @ pin.exp3(rng.normal(size=3) * 0.1) for r in rot])
            joints = q[solver.q_index]
            if box_rad is None:
                solver.set_box(solver.lower_rad, solver.upper_rad)
            else:
                solver.set_box(
                    np.maximum(solver.lower_rad, joints - box_rad), np.minimum(solver.upper_rad, joints + box_rad)
                )
            lambda_weight = 0.5 * rng.uniform(1.0, 4.0)
            expected = _placo_step(solver, stage, q, pos, rot, lambda_weight)
            got = qp_step(
                tree,
                q,
                pos,
                rot,
                stage.pos_weight,
                stage.ori_weight,
                stage.regularization_magnitude * lambda_weight,
                solver._lower_joints,
                solver._upper_joints,
                solver._step_bound_rad,
            )
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10)
            low = np.maximum(solver._lower_joints - q[7:], -solver._step_bound_rad)
            high = np.minimum(solver._upper_joints - q[7:], solver._step_bound_rad)
            active += int(np.sum(np.isclose(got[6:], low) | np.isclose(got[6:], high)))
    finally:
        solver.set_box(solver.lower_rad, solver.upper_rad)
        stage.damping = configured
    if box_rad is not None:
        assert active >= 8, active  # (the box binds: the active-set path is exercised)


def test_the_bounded_least_squares_is_scipys():
    """Random problems, bounds on some variables: the same minimiser as scipy's lsq_linear (BVLS)."""
    rng = np.random.default_rng(5)
    for trial in range(20):
        n = 35
        a = rng.normal(size=(50, n))
        b = rng.normal(size=50) * 3
        low = np.full(n, -np.inf)
        high = np.full(n, np.inf)
        bounded = rng.random(n) < 0.8
        low[bounded] = -rng.uniform(0.0, 0.2, bounded.sum())
        high[bounded] = rng.uniform(0.0, 0.2, bounded.sum())
        got = _bounded_least_squares(a.T @ a, a.T @ b, low, high)
        reference = lsq_linear(a, b, bounds=(low, high), method="bvls", tol=1e-14).x
        np.testing.assert_allclose(got, reference, rtol=0, atol=1e-9, err_msg=f"trial {trial}")
        assert np.all(got >= low) and np.all(got <= high)


def test_the_rotation_log_is_pinocchios():
    rng = np.random.default_rng(2)
    out = np.empty(3)
    vectors = [rng.normal(size=3) * s for s in (1e-7, 1e-3, 0.5, 2.0, 3.0)]
    vectors += [a / np.linalg.norm(a) * (np.pi - e) for a, e in zip(rng.normal(size=(4, 3)), (1e-2, 1e-3, 1e-4, 1e-6))]
    for w in vectors:
        rotation = pin.exp3(w)
        _log3_into(rotation, out)
        np.testing.assert_allclose(out, pin.log3(rotation), rtol=0, atol=1e-6 if np.linalg.norm(w) > 3.1 else 1e-12)


def test_a_model_the_step_does_not_cover_is_refused():
    model = pin.buildSampleModelManipulator()  # (a fixed base)
    with pytest.raises(ValueError, match="free-flyer|revolute"):
        KinematicTree.of_model(model, ())


def _moving_targets(solver) -> RetargetTargets:
    """2 s of the G1's own frames while its arms and legs swing (frames it can track exactly)."""
    config = solver.config
    base = solver.robot.state.q.copy()
    base[:] = 0.0
    base[2], base[6] = 0.75, 1.0
    base[solver.q_index] = config.solver.initial_joint_pos_rad
    names = list(solver.description.actuated_joint_names)
    frames = []
    for t in range(100):
        q = base.copy()
        for name, amplitude in (
            ("left_shoulder_pitch_joint", 0.8),
            ("right_elbow_joint", 0.6),
            ("left_knee_joint", 0.5),
        ):
            q[solver.q_index[names.index(name)]] += amplitude * np.sin(t / 12.0)
        q[0] = 0.01 * t
        frames.append(_frame_targets(solver, q))
    pos = np.array([p for p, _ in frames])
    rot = np.array([r for _, r in frames])
    pos_cost, ori_cost = config.stage_costs(config.num_stages - 1)
    return RetargetTargets(config.frame_names, pos, matrix_to_quat_wxyz(rot), pos_cost, ori_cost, FPS)


def test_the_ik_with_the_compiled_step_is_the_ik_through_placo(solver):
    """The whole solve, self-collision avoidance off and on: the same trajectory (1e-6 rad) and step counts."""
    targets = _moving_targets(solver)
    for enabled in (False, True):
        config = with_self_collision(load_config(CONFIG), enabled)
        compiled = PlacoRetargetSolver(config, FPS).solve(targets)
        reference = PlacoRetargetSolver(config, FPS, compiled_steps=False).solve(targets)
        np.testing.assert_allclose(compiled.joint_pos_rad, reference.joint_pos_rad, rtol=0, atol=1e-6)
        np.testing.assert_allclose(compiled.root_pos_world_m, reference.root_pos_world_m, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(compiled.iterations, reference.iterations)
        assert compiled.converged.all()
