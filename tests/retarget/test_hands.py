"""Finger retargeting: known-answer angles on synthetic hands built by rotating bones, limits, tracking gaps, and
the bundled PICO sample's right-hand grasp."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.capture.registry import read_capture
from wbdata.errors import MotionValidationError
from wbdata.retarget.hands import derived_angles_rad, finger_angles
from wbdata.robot.hands import hand_model, hand_model_names
from wbdata.sample_data import sample_capture_path

from .synthetic_hands import FINGERS, flat_hands, synthetic_hands

MODELS = hand_model_names()


def _active(num_frames: int) -> np.ndarray:
    return np.ones((num_frames, 2), bool)


def _random_pose(num_frames: int, seed: int, flexion=(-0.3, 1.5), spread=(-0.3, 0.3), thumb=(0.0, 1.2)):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(*flexion, size=(num_frames, 2, 4, 3)),
        rng.uniform(*spread, size=(num_frames, 2, 4)),
        rng.uniform(*thumb, size=(num_frames, 2, 3)),
    )


def _column(model, name: str) -> int:
    return model.joint_names.index(name)


@pytest.mark.parametrize("name", MODELS)
def test_flat_open_hand_gives_the_open_pose(name):
    model = hand_model(name)
    pos, quat = flat_hands(20, seed=3)
    angles, ok = derived_angles_rad(pos, model)
    assert ok.all() and np.abs(angles).max() < 1e-12
    values, valid = finger_angles(pos, quat, _active(20), model)
    assert valid.all()
    np.testing.assert_allclose(values, np.tile(model.open_pose, (20, 1)), atol=1e-12)


def test_dex3_derived_angles_equal_the_bone_rotations():
    flexion, spread, thumb = _random_pose(50, seed=1)
    pos, _ = synthetic_hands(flexion, spread, thumb, seed=2)
    model = hand_model("dex3")
    angles, ok = derived_angles_rad(pos, model)
    assert ok.all()
    for side, prefix in ((0, "left"), (1, "right")):
        for f, finger in enumerate(FINGERS[:2]):
            lower = finger.lower()
            mcp = angles[:, _column(model, f"{prefix}_hand_{lower}_0_joint")]
            distal = angles[:, _column(model, f"{prefix}_hand_{lower}_1_joint")]
            np.testing.assert_allclose(mcp, flexion[:, side, f, 0], atol=1e-9)
            np.testing.assert_allclose(distal, flexion[:, side, f, 1:].mean(axis=1), atol=1e-9)
        for k in range(3):
            np.testing.assert_allclose(
                angles[:, _column(model, f"{prefix}_hand_thumb_{k}_joint")], thumb[:, side, k], atol=1e-9
            )


def test_known_answers_of_the_three_hands():
    # One pose: every finger MCP 0.6 rad, PIP 0.8, DIP 0.4; thumb opposition 0.5, MCP 0.3, IP 0.5.
    flexion = np.tile([0.6, 0.8, 0.4], (1, 2, 4, 1))
    thumb = np.tile([0.5, 0.3, 0.5], (1, 2, 1))
    pos, quat = synthetic_hands(flexion, np.zeros((1, 2, 4)), thumb, seed=5)
    dex3 = dict(zip(hand_model("dex3").joint_names, finger_angles(pos, quat, _active(1), hand_model("dex3"))[0][0]))
    assert dex3["left_hand_index_0_joint"] == pytest.approx(-0.6)
    assert dex3["right_hand_index_0_joint"] == pytest.approx(0.6)
    assert dex3["right_hand_middle_1_joint"] == pytest.approx(0.6)  # mean of PIP 0.8 and DIP 0.4
    assert dex3["left_hand_thumb_1_joint"] == pytest.approx(0.3)
    assert dex3["right_hand_thumb_2_joint"] == pytest.approx(-0.5)
    assert dex3["right_hand_thumb_0_joint"] == pytest.approx(0.5)
    inspire_model = hand_model("inspire")
    inspire = dict(zip(inspire_model.sdk_names, finger_angles(pos, quat, _active(1), inspire_model)[0][0]))
    assert inspire["kLeftHandIndex"] == pytest.approx(1.0 - 0.7 / 1.7)  # mean(MCP, PIP) = 0.7 rad
    assert inspire["kRightHandThumbBend"] == pytest.approx(1.0 - 0.4)  # mean(MCP, IP) = 0.4 rad
    assert inspire["kRightHandThumbRotation"] == pytest.approx((1.3 - 0.5) / 1.4)
    brainco_model = hand_model("brainco_revo2")
    brainco = dict(zip(brainco_model.sdk_names, finger_angles(pos, quat, _active(1), brainco_model)[0][0]))
    assert brainco["kLeftHandPinky"] == pytest.approx(0.7 / (1.0775 * 1.4661))
    assert brainco["kRightHandThumb"] == pytest.approx(0.5 / 1.5184)
    assert brainco["kRightHandThumbAux"] == pytest.approx(0.4 / 1.0472)


def test_finger_spread_does_not_bend_the_robot_fingers():
    flexion, spread, thumb = _random_pose(30, seed=7)
    pos_a, quat = synthetic_hands(flexion, spread, thumb, seed=8)
    pos_b, _ = synthetic_hands(flexion, np.zeros_like(spread), thumb, seed=8)
    for name in MODELS:
        model = hand_model(name)
        a, _ = finger_angles(pos_a, quat, _active(30), model)
        b, _ = finger_angles(pos_b, quat, _active(30), model)
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_hyperextension_is_negative_flexion_and_clipped():
    flexion = np.full((1, 2, 4, 3), -0.3)
    pos, quat = synthetic_hands(flexion, np.zeros((1, 2, 4)), np.zeros((1, 2, 3)), seed=9)
    model = hand_model("dex3")
    angles, _ = derived_angles_rad(pos, model)
    assert angles[0, _column(model, "right_hand_index_0_joint")] == pytest.approx(-0.3)
    values, _ = finger_angles(pos, quat, _active(1), model)
    assert values[0, _column(model, "right_hand_index_0_joint")] == 0.0  # lower limit
    assert values[0, _column(model, "left_hand_index_0_joint")] == 0.0  # upper limit


@pytest.mark.parametrize("name", MODELS)
def test_values_stay_within_limits(name):
    model = hand_model(name)
    flexion, spread, thumb = _random_pose(400, seed=11, flexion=(-1.0, 3.0), spread=(-1.0, 1.0), thumb=(-1.0, 3.0))
    pos, quat = synthetic_hands(flexion, spread, thumb, seed=12)
    pos = pos + np.random.default_rng(13).normal(scale=0.005, size=pos.shape)  # 5 mm tracking noise
    values, valid = finger_angles(pos, quat, _active(400), model)
    assert valid.all()
    assert np.all(values >= model.lower) and np.all(values <= model.upper)
    assert np.all(values == np.clip(values, model.lower, model.upper))
    hit = (values == model.lower) | (values == model.upper)
    assert hit.any(axis=0).all()  # every joint reaches a limit on these extreme poses: the clip is exercised


def test_inactive_frames_are_flagged_and_hold_the_last_value():
    model = hand_model("dex3")
    flexion, spread, thumb = _random_pose(10, seed=21)
    pos, quat = synthetic_hands(flexion, spread, thumb, seed=22)
    active = _active(10)
    active[:2, 0] = False  # the left hand is tracked from frame 2 ...
    active[5:8, 0] = False  # ... and lost for frames 5-7
    pos[5:8, 0] = 0.0  # an untracked hand may carry any pose
    values, valid = finger_angles(pos, quat, active, model)
    left, right = model.side_index == 0, model.side_index == 1
    assert np.array_equal(valid[:, left], np.repeat(active[:, :1], left.sum(), axis=1))
    assert valid[:, right].all()
    np.testing.assert_array_equal(values[:2, left], np.tile(model.open_pose[left], (2, 1)))
    np.testing.assert_array_equal(values[5:8, left], np.tile(values[4, left], (3, 1)))
    reference, _ = finger_angles(pos, quat, _active(10), model)
    np.testing.assert_array_equal(values[:, right], reference[:, right])
    np.testing.assert_array_equal(values[8:, left], reference[8:, left])


def test_degenerate_or_non_finite_geometry_is_not_valid():
    model = hand_model("inspire")
    pos, quat = flat_hands(4)
    pos[1, 1] = 0.0  # an "active" hand with every joint at the origin
    pos[2, 0, 7] = np.nan
    values, valid = finger_angles(pos, quat, _active(4), model)
    right, left = model.side_index == 1, model.side_index == 0
    assert not valid[1, right].any() and valid[1, left].all()
    assert not valid[2, left].any() and valid[2, right].all()
    assert np.isfinite(values).all()
    np.testing.assert_allclose(values[1], values[0], atol=1e-12)  # the right hand holds frame 0's value


def test_bad_arrays_are_named():
    model = hand_model("dex3")
    pos, quat = flat_hands(3)
    with pytest.raises(MotionValidationError, match="hand_pos_world_m: expected shape \\(T, 2, 26, 3\\)"):
        finger_angles(pos[:, :, :25], quat, _active(3), model)
    with pytest.raises(MotionValidationError, match="hand_quat_world_wxyz"):
        finger_angles(pos, quat[:2], _active(3), model)
    with pytest.raises(MotionValidationError, match="hand_active: expected a bool array"):
        finger_angles(pos, quat, np.ones((3, 2)), model)


def test_deterministic():
    flexion, spread, thumb = _random_pose(40, seed=31)
    pos, quat = synthetic_hands(flexion, spread, thumb, seed=32)
    first = finger_angles(pos, quat, _active(40), hand_model("brainco_revo2"))
    second = finger_angles(pos.copy(), quat.copy(), _active(40), hand_model("brainco_revo2"))
    assert all(np.array_equal(a, b) for a, b in zip(first, second))


# ---- the bundled PICO sample ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sample():
    return read_capture(sample_capture_path()).segments[0]


def _mean_over(values: np.ndarray, times_s: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    window = (times_s >= start_s) & (times_s <= end_s)
    return values[window].mean(axis=0)


@pytest.mark.parametrize("name", MODELS)
def test_sample_right_hand_closes_during_the_pick(sample, name):
    # Sample README: the right hand opens (5.2-5.8 s) and closes around the object (5.95-6.35 s).
    model = hand_model(name)
    values, _ = finger_angles(
        sample.hand_joint_pos_world_m, sample.hand_joint_quat_world_wxyz, sample.hand_active, model
    )
    t = sample.timestamps_s
    opened, closed = _mean_over(values, t, 5.7, 5.8), _mean_over(values, t, 6.4, 6.5)
    right = model.side_index == 1
    fingers = right & np.array([j.derive_kind == "flexion" for j in model.joints])
    closing = np.sign([j.gain for j in model.joints]) * (closed - opened)  # > 0: toward the closed end
    span = model.upper - model.lower
    assert np.all(closing[fingers] > 0.3 * span[fingers]), closing
    assert np.all(closing[right] > 0.0)
    left_change = np.abs(_mean_over(values, t, 6.4, 6.5) - _mean_over(values, t, 5.7, 5.8))[~right]
    assert np.all(left_change < 0.05 * span[~right])  # the left hand stays relaxed


def test_sample_dex3_right_finger_angles_increase(sample):
    model = hand_model("dex3")
    values, _ = finger_angles(
        sample.hand_joint_pos_world_m, sample.hand_joint_quat_world_wxyz, sample.hand_active, model
    )
    t = sample.timestamps_s
    columns = [_column(model, f"right_hand_{f}_{k}_joint") for f in ("index", "middle") for k in (0, 1)]
    opened, closed = _mean_over(values, t, 5.7, 5.8)[columns], _mean_over(values, t, 6.4, 6.5)[columns]
    assert np.all(opened < 0.15) and np.all(closed > 0.7)  # rad; the sample's grip: MCP 0.05 -> 0.95 rad


def test_sample_left_hand_gap_is_flagged(sample):
    model = hand_model("dex3")
    _, valid = finger_angles(
        sample.hand_joint_pos_world_m, sample.hand_joint_quat_world_wxyz, sample.hand_active, model
    )
    t = sample.timestamps_s
    gap = ~sample.hand_active[:, 0]
    assert t[gap].min() == pytest.approx(1.9, abs=0.03) and t[gap].max() == pytest.approx(2.5, abs=0.03)  # README
    left = model.side_index == 0
    assert not valid[np.ix_(gap, left)].any()
    assert valid[np.ix_(~gap, left)].all() and valid[:, ~left].all()
