"""model/predict.py: predictions in physical units with only the target controller's fields, independent of the
recorded future, and their native commands through export-native's mapping (known answers)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from model.predict import (
    FramePrediction,
    inference_batch,
    predict_frame,
    save_native_prediction,
    snap_categorical,
    to_native,
)
from tests.model.trained import train_tiny
from wbdata.uwbc.profiles import load_profile

FAST = {"steps": 2}


@pytest.fixture(scope="module")
def loaded(published, tmp_path_factory):
    from model.run import load_checkpoint

    return load_checkpoint(train_tiny(published, tmp_path_factory.mktemp("predict") / "run"))


def test_prediction_carries_only_the_profiles_fields_in_physical_units(loaded, published):
    from model.data.source import open_pinned

    source = open_pinned(published.ref, published.root, verify=False)
    pred = predict_frame(loaded, published.ref, published.root, 2, 50, **FAST)  # 4 steps before the end: padded
    mask = source.profile_mask("amo")
    assert pred.profile == "amo" and pred.uwbc.shape == (8, 56) and pred.uwbc.dtype == np.float32
    np.testing.assert_array_equal(pred.mask, mask)
    assert (pred.uwbc[:, ~mask] == 0).all()
    assert (pred.uwbc[:, mask] != 0).all()  # every active field predicted on every step, padded ones included
    assert pred.manipulation.shape == (8, len(pred.manipulation_names))
    # Physical units: the normalised sample is O(1); the denormalised heading (sin, cos) slots stay in [-1.5, 1.5]
    # only because the normaliser maps them back from the statistics.
    norm = loaded.normalizer.normalize("action.uwbc", pred.uwbc[None])[0]
    back = loaded.normalizer.to_physical("action.uwbc", norm, np.broadcast_to(mask, norm.shape))
    np.testing.assert_allclose(back, pred.uwbc, rtol=1e-5, atol=1e-6)
    # Another target profile: its own mask.
    sonic = predict_frame(loaded, published.ref, published.root, 2, 50, profile="sonic", **FAST)
    np.testing.assert_array_equal(sonic.mask, source.profile_mask("sonic"))
    assert (sonic.uwbc[:, ~sonic.mask] == 0).all()


def test_prediction_is_seeded_and_does_not_read_the_recorded_future(loaded, published):
    from model.run import open_dataset

    a = predict_frame(loaded, published.ref, published.root, 1, 3, seed=7, **FAST)
    b = predict_frame(loaded, published.ref, published.root, 1, 3, seed=7, **FAST)
    c = predict_frame(loaded, published.ref, published.root, 1, 3, seed=8, **FAST)
    np.testing.assert_array_equal(a.uwbc, b.uwbc)
    assert not np.array_equal(a.uwbc, c.uwbc)
    _, data = open_dataset(published.ref, published.root, "amo", loaded.config, episodes=[1], verify=False,
                           normalizer=loaded.normalizer)  # fmt: skip
    sample = data[3]
    tampered = {**sample, "uwbc": sample["uwbc"] + 5.0, "manipulation": sample["manipulation"] - 3.0}
    tampered["uwbc_mask"] = np.zeros_like(sample["uwbc_mask"])
    for s in (sample, tampered):
        batch = inference_batch([s], data.profile_mask)
        assert batch["uwbc_mask"][0].all(dim=0).tolist() == data.profile_mask.tolist()
        assert (batch["uwbc"] == 0).all() and batch["manipulation_mask"].all()
    import torch

    outs = []
    for s in (sample, tampered):
        pred = loaded.model.sample(inference_batch([s], data.profile_mask), steps=2,
                                   generator=torch.Generator().manual_seed(0))  # fmt: skip
        outs.append(pred.uwbc)
    assert torch.equal(outs[0], outs[1])


def _prediction(uwbc: np.ndarray, mask: np.ndarray, profile: str = "amo") -> FramePrediction:
    h = uwbc.shape[0]
    return FramePrediction(profile, 0, 0, uwbc.astype(np.float32), mask, np.zeros((h, 2), np.float32), ("a", "b"), 50.0)


def test_snap_categorical_rounds_active_code_slots_to_the_nearest_code():
    sonic = load_profile("sonic")
    uwbc = np.zeros((4, 56))
    uwbc[:, 48] = [0.4, 1.6, 4.9, -3.0]
    mask = np.zeros(56, bool)
    mask[48] = True
    np.testing.assert_array_equal(snap_categorical(uwbc, mask, sonic)[:, 48], [0, 2, 5, 0])
    np.testing.assert_array_equal(snap_categorical(uwbc, ~mask, sonic)[:, 48], uwbc[:, 48])  # inactive: untouched


def test_to_native_known_answer_for_amo(tmp_path):
    """Zero pelvis tilt: body-frame velocity = heading-frame velocity, torso rpy over the heading frame = relative
    to the pelvis; AMO's height command is h - 0.75; an inactive slot a component reads makes it invalid."""
    u = np.zeros((2, 56))
    u[:, 0:3] = [0.3, -0.1, 0.0]
    u[:, 6:8] = [np.sin(0.5), np.cos(0.5)]
    u[:, 10] = 0.8
    u[:, 13:16] = [0.1, 0.2, 0.3]
    u[:, 46] = 1.0
    mask = np.zeros(56, bool)
    mask[[0, 1, 2, 6, 7, 10, 11, 12, 13, 14, 15]] = True  # not the turning flag (46)
    native, valid, profile = to_native(_prediction(u, mask))
    names = list(profile.native_names)
    expected = {"vx": 0.3, "vy": -0.1, "target_yaw": 0.5, "height_offset": 0.05, "torso_yaw": 0.3,
                "torso_pitch": 0.2, "torso_roll": 0.1}  # fmt: skip
    for name, value in expected.items():
        k = names.index(name)
        assert valid[:, k].all(), name
        np.testing.assert_allclose(native[:, k], value, atol=1e-6, err_msg=name)
    k = names.index("turning_flag")  # slot 46 inactive
    assert not valid[:, k].any() and np.isnan(native[:, k]).all()
    # The native file export-native writes, from the prediction: the same values.
    save_native_prediction(tmp_path / "native.npz", _prediction(u, mask), {"source": "test"})
    with np.load(tmp_path / "native.npz") as f:
        assert list(f["native_names"]) == names
        np.testing.assert_array_equal(f["native_valid"], valid)
        np.testing.assert_allclose(f["native"][valid], native[valid].astype(np.float32))


def test_to_native_of_a_sampled_sonic_mode_is_a_code(loaded):
    sonic = load_profile("sonic")
    u = np.zeros((3, 56))
    u[:, 48] = [1.2, 2.7, 4.6]
    mask = np.zeros(56, bool)
    mask[48] = True
    native, valid, _ = to_native(dataclasses.replace(_prediction(u, mask, "sonic")))
    k = list(sonic.native_names).index("planner_mode")
    np.testing.assert_array_equal(native[:, k], [2, 4, 8])  # codes 1, 3, 5 -> SONIC modes walk, squat, crawl
