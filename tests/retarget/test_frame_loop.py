"""The compiled frame loop (wbdata.retarget.frame_loop): its free-flyer integration and warm start against
pinocchio's, and the IK through it against the IK's Python loop, including the frames it hands back to placo."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import placo
import pytest

from tests.retarget.g1_motions import INTO_HIP_RAD, frame_targets, standing_then_moving_to
from wbdata.retarget import frame_loop
from wbdata.retarget.config import load_config
from wbdata.retarget.ik import PlacoRetargetSolver, extrapolated_configuration
from wbdata.robot.description import g1
from wbdata.robot.urdf import urdf_path

CONFIG = "bvh_cmu_cgspeed"
FPS = 50.0


@pytest.fixture(scope="module")
def model():
    return PlacoRetargetSolver(load_config(CONFIG), FPS).model


def _random_configuration(model, rng) -> np.ndarray:
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    q[7:] = np.clip(rng.normal(size=model.nq - 7), model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    return q


@pytest.mark.parametrize("scale", [1.0, -0.5, 1e-5, 1e-9])
def test_integration_is_pinocchios(model, scale):
    """q (+) scale v for random configurations and steps, large and small (the exponential's series branches)."""
    rng = np.random.default_rng(5)
    out = np.empty(model.nq)
    for _ in range(50):
        q = _random_configuration(model, rng)
        v = rng.normal(size=model.nv) * rng.choice([1e-6, 1e-2, 1.0])
        frame_loop.integrate(q, v, scale, out)
        np.testing.assert_allclose(out, pin.integrate(model, q, scale * v), rtol=0, atol=1e-13)


def test_the_warm_start_is_the_ik_s(model):
    """The constant-velocity prediction equals ``extrapolated_configuration`` (pinocchio's difference, then
    integrate) before the box's clip."""
    rng = np.random.default_rng(6)
    out = np.empty(model.nq)
    joints = slice(7, model.nq)
    wide = np.full(model.nq - 7, 1e9)
    for _ in range(50):
        q_last = _random_configuration(model, rng)
        q_before = pin.integrate(model, q_last, rng.normal(size=model.nv) * 0.05)
        frame_loop.extrapolate(q_before, q_last, out)
        expected = extrapolated_configuration(model, q_before, q_last, joints, -wide, wide)
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


def test_frames_handed_back_match_the_python_loop(monkeypatch):
    """A wrist driven into the hip, solved with the avoidance: the compiled loop is made to hand every 5th frame
    back (as it does when a step needs placo: an overlapping pair EPA does not resolve), and the whole solve is still
    the Python loop's (compiled steps: the same steps, 1e-9). Against placo's every step it agrees within the IK's
    tolerance (1e-3 rad): where faces are parallel the nearest points are not unique, and coal and the compiled GJK
    pick different ones, so the rows' linearisations differ."""
    robot = placo.RobotWrapper(str(urdf_path(g1(), geometry=False)), placo.Flags.ignore_collisions)
    config = load_config(CONFIG)
    targets = frame_targets(robot, config, standing_then_moving_to(robot, config, INTO_HIP_RAD))
    real = frame_loop.solve_frames
    handed = []

    def every_fifth(**arguments):
        q_out, start = arguments["q_out"], arguments["start"]
        stop = min(start + 5, len(q_out))
        for name in ("pos", "rot", "q_out", "converged", "iterations", "merge_with"):
            arguments[name] = arguments[name][:stop]
        t, outcome = real(**arguments)
        if t < stop or stop == len(q_out):
            return t, outcome
        handed.append(stop)
        return stop, frame_loop.NEEDS_PLACO

    monkeypatch.setattr(frame_loop, "solve_frames", every_fifth)
    result = PlacoRetargetSolver(config, FPS).solve(targets)
    assert len(handed) > 10
    monkeypatch.setattr(frame_loop, "solve_frames", real)
    python_loop = PlacoRetargetSolver(config, FPS)
    python_loop._compiled_loop = lambda avoid: False
    reference = python_loop.solve(targets)
    placo_only = PlacoRetargetSolver(config, FPS, compiled_steps=False).solve(targets)
    np.testing.assert_allclose(result.joint_pos_rad, reference.joint_pos_rad, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.root_pos_world_m, reference.root_pos_world_m, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(result.iterations, reference.iterations)
    np.testing.assert_allclose(result.joint_pos_rad, placo_only.joint_pos_rad, rtol=0, atol=1e-3)
