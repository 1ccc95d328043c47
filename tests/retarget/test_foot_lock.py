"""Foot locking: planted feet do not move, sit on the ground, blend continuously, and nothing else changes."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.errors import MotionValidationError, SchemaError
from wbdata.retarget.foot_lock import lock_feet, lock_weights

from .synthetic_gait import true_runs, walking_gait


def skating_gait(noise_m: float = 0.003):
    """A gait whose planted feet slide 3 cm forward during each stance (and jitter by ``noise_m``)."""
    gait = walking_gait(noise_m=noise_m, seed=8)
    feet = gait.foot_pos_world_m.copy()
    for foot in range(2):
        slide_per_frame = np.zeros(len(feet))
        for s, e in true_runs(gait.stance[:, foot]):
            slide_per_frame[s + 1 : e] = 0.03 / (e - s - 1)
        feet[:, foot, 0] += np.cumsum(slide_per_frame)  # continuous: each swing starts where the slide ended
    return gait, feet


def test_planted_feet_do_not_move_and_sit_on_the_ground():
    gait, feet = skating_gait()
    locked = lock_feet(feet, gait.stance, gait.fps, ground_height_m=0.08)
    for foot in range(2):
        for s, e in true_runs(gait.stance[:, foot]):
            phase = locked[s:e, foot]
            assert np.all(np.diff(phase[:, :2], axis=0) == 0.0)  # horizontal speed exactly zero
            assert np.all(phase[:, 2] == 0.08)
            np.testing.assert_allclose(phase[0, :2], np.median(feet[s:e, foot, :2], axis=0))


def test_continuous_at_phase_boundaries():
    gait, feet = skating_gait(noise_m=0.0)
    locked = lock_feet(feet, gait.stance, gait.fps, ground_height_m=0.08)
    hard = lock_feet(feet, gait.stance, gait.fps, {"blend_s": 0.0}, ground_height_m=0.08)
    # Pinning without a blend jumps by half the 3 cm stance slide at each phase boundary: a step 1.5 cm larger than
    # the input's there, and an acceleration (second difference) spike several times the input's largest.
    step_in, acc_in = (np.linalg.norm(np.diff(feet, n, axis=0), axis=-1) for n in (1, 2))
    step_hard, acc_hard = (np.linalg.norm(np.diff(hard, n, axis=0), axis=-1) for n in (1, 2))
    step_locked, acc_locked = (np.linalg.norm(np.diff(locked, n, axis=0), axis=-1) for n in (1, 2))
    assert (step_hard - step_in).max() > 0.014 and acc_hard.max() > 3.0 * acc_in.max()
    # The smoothstep blend removes the jump: steps and accelerations stay of the input's size.
    assert (step_locked - step_in).max() < 0.007
    assert step_locked.max() < 1.15 * step_in.max()
    assert acc_locked.max() < 1.3 * acc_in.max()


def test_outside_phases_and_blends_nothing_changes():
    gait, feet = skating_gait()
    params = {"blend_s": 0.05}
    locked = lock_feet(feet, gait.stance, gait.fps, params, ground_height_m=0.08)
    blend = round(0.05 * gait.fps)
    for foot in range(2):
        weight, _ = lock_weights(gait.stance[:, foot], blend)
        free = weight == 0.0
        assert free.sum() > 0.2 * len(free)
        np.testing.assert_array_equal(locked[free, foot], feet[free, foot])


def test_blends_of_close_phases_do_not_overlap():
    contact = np.zeros(40, bool)
    contact[5:15] = contact[18:30] = True  # a 3-frame swing, much shorter than two 10-frame blends
    weight, phase = lock_weights(contact, 10)
    # each phase gets half the swing (1 frame) to blend in, towards its own pin; the middle frame stays free
    assert 0.0 < weight[15] < 1.0 and 0.0 < weight[17] < 1.0 and weight[16] == 0.0
    assert phase[15] == 0 and phase[16] == -1 and phase[17] == 1
    assert np.all(np.abs(np.diff(weight)) <= 1.0)
    feet = np.zeros((40, 2, 3))
    feet[:, 0, 0] = np.linspace(0.0, 1.0, 40)
    locked = lock_feet(feet, np.stack([contact, contact], axis=1), 100.0, {"blend_s": 0.1}, ground_height_m=0.0)
    assert np.abs(np.diff(locked[:, 0, 0])).max() < 0.2  # continuous even across the short swing


def test_pin_first_and_estimated_ground():
    gait, feet = skating_gait()
    locked = lock_feet(feet, gait.stance, gait.fps, {"pin_horizontal": "first"})
    s, e = true_runs(gait.stance[:, 0])[1]
    np.testing.assert_array_equal(locked[s:e, 0, :2], np.broadcast_to(feet[s, 0, :2], (e - s, 2)))
    assert locked[s, 0, 2] == pytest.approx(0.08, abs=0.001)  # the estimated contact level of these points


def test_no_contact_returns_the_input():
    feet = np.random.default_rng(9).normal(size=(50, 2, 3))
    np.testing.assert_array_equal(lock_feet(feet, np.zeros((50, 2), bool), 30.0), feet)


def test_bad_input():
    with pytest.raises(MotionValidationError, match="foot_target_pos_world_m"):
        lock_feet(np.zeros((10, 2, 2)), np.zeros((10, 2), bool), 30.0)
    with pytest.raises(MotionValidationError, match="ground_height_m"):
        lock_feet(np.zeros((10, 2, 3)), np.zeros((10, 2), bool), 30.0, ground_height_m=float("nan"))
    with pytest.raises(SchemaError, match=r"foot_lock\.pin_horizontal"):
        lock_feet(np.zeros((10, 2, 3)), np.zeros((10, 2), bool), 30.0, {"pin_horizontal": "mean"})
