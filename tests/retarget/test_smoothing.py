"""Joint smoothing: removes jitter, keeps position and velocity limits exactly, leaves smooth motion alone."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbdata.errors import MotionValidationError, SchemaError
from wbdata.retarget.smoothing import (
    project_to_limits,
    smooth_joint_trajectory,
    smoothing_params,
)
from wbdata.robot import g1

FPS = 120.0


def g1_limits():
    joints = g1().actuated_joints
    lower = np.array([j.position_limits_rad[0] for j in joints])
    upper = np.array([j.position_limits_rad[1] for j in joints])
    velocity = np.array([j.velocity_limit_rad_s for j in joints])
    return lower, upper, velocity


def human_like(num_frames: int, seed: int) -> np.ndarray:
    """(T, 29) sums of 0.2-1.2 Hz sinusoids, well inside the G1 limits."""
    lower, upper, _ = g1_limits()
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames)[:, None] / FPS
    mid, half = (lower + upper) / 2, (upper - lower) / 2
    wave = sum(
        rng.uniform(0.1, 0.3, 29) * np.sin(2 * np.pi * rng.uniform(0.2, 1.2, 29) * t + rng.uniform(0, 6, 29))
        for _ in range(2)
    )
    return mid + 0.6 * half * np.clip(wave / 0.6, -1, 1)


def mean_abs_jerk(q: np.ndarray) -> float:
    return float(np.abs(np.diff(q, 3, axis=0)).mean() * FPS**3)


def assert_within_limits(q, lower, upper, velocity):
    assert np.all(q >= lower) and np.all(q <= upper)
    assert np.all(np.abs(np.diff(q, axis=0)) * FPS <= velocity)  # exact float comparison, no tolerance


def test_injected_noise_is_removed():
    lower, upper, velocity = g1_limits()
    clean = human_like(1200, seed=0)
    noisy = clean + np.random.default_rng(1).normal(scale=0.01, size=clean.shape)
    out = smooth_joint_trajectory(noisy, FPS, lower, upper, velocity)
    assert mean_abs_jerk(noisy) / mean_abs_jerk(out) > 50.0  # measured ~300
    rms = lambda a: float(np.sqrt(np.mean(a**2)))
    assert rms(out - clean) < 0.5 * rms(noisy - clean)  # closer to the true motion than the input was
    assert_within_limits(out, lower, upper, velocity)


def test_smooth_input_is_nearly_unchanged():
    lower, upper, velocity = g1_limits()
    clean = human_like(1200, seed=2)
    out = smooth_joint_trajectory(clean, FPS, lower, upper, velocity)
    dev = np.abs(out - clean)
    assert dev[60:-60].max() < 1e-4  # interior: the 8 Hz low-pass passes <= 1.2 Hz motion untouched
    assert dev.max() < 0.005  # edges (odd extension): a few mrad at most


def test_a_velocity_violation_becomes_a_ramp_within_limits():
    lower, upper, velocity = np.full(1, -1.0), np.full(1, 1.0), np.full(1, 2.0)
    q = np.zeros((240, 1))
    q[120:] = 0.5  # a 0.5 rad step: 60 rad/s for one frame
    out = smooth_joint_trajectory(q, FPS, lower, upper, velocity, {"max_deviation_rad": 1.0})
    assert_within_limits(out, lower, upper, velocity)
    assert out[0, 0] == pytest.approx(0.0, abs=1e-9) and out[-1, 0] == pytest.approx(0.5, abs=1e-9)
    # a ramp at the speed limit (0.25 s for 0.5 rad at 2 rad/s), centred on the step, with < 1 % ringing
    assert out[120, 0] == pytest.approx(0.25, abs=0.01)
    assert out.min() > -0.005 and out.max() < 0.505


def test_positions_outside_the_limits_are_brought_inside():
    lower, upper, velocity = g1_limits()
    q = human_like(300, seed=3)
    q[100:110, 3] = upper[3] + 0.3  # knee beyond its upper limit
    q[200, 0] = lower[0] - 1.0
    out = smooth_joint_trajectory(q, FPS, lower, upper, velocity)
    assert_within_limits(out, lower, upper, velocity)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    num_frames=st.integers(2, 400),
    num_joints=st.integers(1, 8),
    noise=st.floats(0.0, 0.5),
    spikes=st.integers(0, 5),
    max_dev=st.floats(0.0, 0.5),
)
def test_limits_hold_exactly_for_any_input(seed, num_frames, num_joints, noise, spikes, max_dev):
    rng = np.random.default_rng(seed)
    lower = rng.uniform(-3.0, 0.0, num_joints)
    upper = lower + rng.uniform(0.0, 4.0, num_joints)
    velocity = rng.uniform(0.1, 40.0, num_joints)
    q = np.cumsum(rng.normal(scale=0.05, size=(num_frames, num_joints)), axis=0) + rng.normal(
        scale=noise, size=(num_frames, num_joints)
    )
    for _ in range(spikes):
        q[rng.integers(num_frames), rng.integers(num_joints)] += rng.normal(scale=3.0)
    out = smooth_joint_trajectory(q, FPS, lower, upper, velocity, {"max_deviation_rad": max_dev})
    assert out.shape == q.shape and np.all(np.isfinite(out))
    assert_within_limits(out, lower, upper, velocity)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), num_frames=st.integers(2, 400), max_dev=st.floats(0.0, 0.3))
def test_deviation_is_bounded_for_a_feasible_input(seed, num_frames, max_dev):
    rng = np.random.default_rng(seed)
    lower, upper, velocity = np.full(3, -1.0), np.full(3, 1.0), np.array([1.0, 5.0, 30.0])
    # a feasible input: bounded steps, inside the box, with noise that the low-pass will move by more than max_dev
    steps = rng.uniform(-1.0, 1.0, size=(num_frames, 3)) * velocity / FPS
    q = project_to_limits(np.cumsum(steps, axis=0), lower, upper, velocity / FPS)
    assert_within_limits(q, lower, upper, velocity)
    out = smooth_joint_trajectory(q, FPS, lower, upper, velocity, {"max_deviation_rad": max_dev})
    assert np.abs(out - q).max() <= max_dev + 1e-9
    assert_within_limits(out, lower, upper, velocity)


def test_params_and_bad_input():
    lower, upper, velocity = g1_limits()
    q = human_like(50, seed=4)
    assert smoothing_params().cutoff_hz > 0
    with pytest.raises(SchemaError, match=r"smoothing\.cutoff_hz"):
        smooth_joint_trajectory(q, FPS, lower, upper, velocity, {"cutoff_hz": 0.0})
    with pytest.raises(SchemaError, match=r"smoothing\.filter_order.*integer"):
        smoothing_params({"filter_order": 2.5})
    bad = q.copy()
    bad[7, 4] = np.nan
    with pytest.raises(MotionValidationError, match="frame 7, joint 4"):
        smooth_joint_trajectory(bad, FPS, lower, upper, velocity)
    with pytest.raises(MotionValidationError, match=r"lower_rad: expected shape \(29,\)"):
        smooth_joint_trajectory(q, FPS, lower[:5], upper, velocity)
    with pytest.raises(MotionValidationError, match="lower_rad > upper_rad"):
        smooth_joint_trajectory(q, FPS, upper, lower, velocity)
    with pytest.raises(MotionValidationError, match="velocity_limit_rad_s"):
        smooth_joint_trajectory(q, FPS, lower, upper, np.zeros(29))
