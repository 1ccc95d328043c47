"""Foot contact detection: known stance phases of a synthetic gait, hysteresis, minimum durations, bad input."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from wbdata.errors import MotionValidationError, SchemaError
from wbdata.retarget.contacts import (
    ContactParams,
    contact_params,
    detect_foot_contacts,
    drop_short_runs,
    fill_short_gaps,
    hysteresis,
)

from .synthetic_gait import true_runs, walking_gait

#: Detected phase boundaries may differ from the true ones by this many frames (0.05 s at 100 fps): a swing starts
#: and ends with zero velocity at stance height, so its first/last frames are indistinguishable from stance.
BOUNDARY_FRAMES = 5


@pytest.mark.parametrize("noise_m", [0.0, 0.003])
def test_synthetic_gait_phases_are_found(noise_m):
    gait = walking_gait(noise_m=noise_m, seed=1)
    contacts = detect_foot_contacts(gait.foot_pos_world_m, gait.fps)
    assert contacts.shape == gait.stance.shape and contacts.dtype == bool
    for foot in range(2):
        truth, found = true_runs(gait.stance[:, foot]), true_runs(contacts[:, foot])
        assert len(found) == len(truth), (foot, truth, found)
        for (ts, te), (fs, fe) in zip(truth, found):
            assert abs(fs - ts) <= BOUNDARY_FRAMES and abs(fe - te) <= BOUNDARY_FRAMES, (foot, truth, found)
    assert (contacts == gait.stance).mean() > 0.95


def test_contacts_are_relative_to_the_clip_floor():
    gait = walking_gait(noise_m=0.002, seed=2)
    lifted = gait.foot_pos_world_m + np.array([3.0, -1.0, 1.25])  # another floor height and place in the world
    np.testing.assert_array_equal(
        detect_foot_contacts(lifted, gait.fps), detect_foot_contacts(gait.foot_pos_world_m, gait.fps)
    )


def test_standing_still_is_contact_throughout():
    rng = np.random.default_rng(3)
    feet = np.array([[0.0, 0.1, 0.08], [0.0, -0.1, 0.08]]) + rng.normal(scale=0.002, size=(300, 2, 3))
    assert detect_foot_contacts(feet, 100.0).all()


def test_a_raised_moving_foot_is_never_in_contact():
    t = np.arange(200) / 100.0
    feet = np.zeros((200, 2, 3))
    feet[:, 0] = [0.0, 0.1, 0.08]  # left planted
    feet[:, 1, 0] = 1.5 * t  # right moves at 1.5 m/s ...
    feet[:, 1, 2] = 0.3  # ... 22 cm above the left foot
    contacts = detect_foot_contacts(feet, 100.0)
    assert contacts[:, 0].all() and not contacts[:, 1].any()


def test_hysteresis_turns_on_at_enter_and_off_when_hold_ends():
    hold = np.array([0, 1, 1, 1, 1, 0, 1, 1, 0, 1, 1, 1], bool)
    enter = np.array([0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1], bool)
    expected = np.array([0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1], bool)
    np.testing.assert_array_equal(hysteresis(enter, hold), expected)
    assert not hysteresis(np.zeros(5, bool), np.zeros(5, bool)).any()


def test_short_runs_and_gaps():
    mask = np.array([1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 0], bool)
    np.testing.assert_array_equal(fill_short_gaps(mask, 2), np.array([1, 1, 1, 1, 1, 1, 0, 0, 0, 1, 0, 0], bool))
    # a gap at the clip edge is not "between two contacts": never filled
    np.testing.assert_array_equal(fill_short_gaps(np.array([0, 1, 1, 0], bool), 5), np.array([0, 1, 1, 0], bool))
    np.testing.assert_array_equal(drop_short_runs(mask, 2), np.array([1, 1, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0], bool))


def test_no_flicker_on_a_foot_hovering_at_the_threshold():
    rng = np.random.default_rng(4)
    fps = 100.0
    feet = np.zeros((1000, 2, 3))
    feet[:, 0, 2] = 0.08
    feet[:, 1, 2] = 0.08 + np.where(np.arange(1000) % 200 < 100, 0.0, 0.04) + rng.normal(scale=0.01, size=1000)
    p = contact_params()
    raw = detect_foot_contacts(feet, fps, {"min_contact_s": 0.0, "min_swing_s": 0.0})
    assert min(e - s for s, e in true_runs(raw[:, 1])) <= 2  # the case does flicker without minimum durations
    contacts = detect_foot_contacts(feet, fps)
    min_contact, min_swing = round(p.min_contact_s * fps), round(p.min_swing_s * fps)
    for foot in range(2):
        runs = true_runs(contacts[:, foot])
        assert all(e - s >= min_contact for s, e in runs)
        gaps = [(e0, s1) for (_, e0), (s1, _) in pairwise(runs)]
        assert all(s1 - e0 >= min_swing for e0, s1 in gaps)


def test_params_override_and_validation():
    gait = walking_gait()
    strict = detect_foot_contacts(gait.foot_pos_world_m, gait.fps, {"enter_height_m": 0.0, "exit_height_m": 0.0})
    assert strict.sum() < detect_foot_contacts(gait.foot_pos_world_m, gait.fps).sum()
    assert isinstance(contact_params({"min_contact_s": 0.2}), ContactParams)
    with pytest.raises(SchemaError, match=r"contacts\.bogus"):
        contact_params({"bogus": 1.0})
    with pytest.raises(SchemaError, match=r"contacts\.exit_height_m"):
        contact_params({"exit_height_m": 0.01})
    with pytest.raises(SchemaError, match=r"contacts\.enter_speed_m_s.*number"):
        contact_params({"enter_speed_m_s": "fast"})


def test_bad_input_is_a_typed_error():
    with pytest.raises(MotionValidationError, match=r"foot_pos_world_m.*\(T, 2, 3\)"):
        detect_foot_contacts(np.zeros((10, 3)), 100.0)
    feet = np.zeros((10, 2, 3))
    feet[7, 1, 2] = np.nan
    with pytest.raises(MotionValidationError, match="frame 7"):
        detect_foot_contacts(feet, 100.0)
    with pytest.raises(MotionValidationError, match="fps"):
        detect_foot_contacts(np.zeros((10, 2, 3)), 0.0)
