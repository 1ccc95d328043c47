"""model/data/normalize.py: only the components the statistics mark normalisable are scaled; normalised continuous
slots have mean 0 and std 1 over their valid frames (known answer); the inverse gives physical units back; the
normaliser round-trips through a checkpoint's tensors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from model.data.loader import WamDataset
from model.data.normalize import Normalizer, feature_scale
from model.data.samples import load_batch_spec
from model.data.source import open_pinned


@pytest.fixture(scope="module")
def source(published):
    return open_pinned(published.ref, published.root, verify=False)


def _all_uwbc(published):
    values = np.concatenate([ep.labels.uwbc for ep in published.episodes]).astype(np.float32)
    valid = np.concatenate([ep.labels.uwbc_valid for ep in published.episodes])
    return values, valid


def test_only_normalisable_uwbc_slots_are_scaled(published, source):
    norm = Normalizer.from_source(source, load_batch_spec())
    flags = norm.scales["action.uwbc"].normalize
    assert flags[:46].all() and not flags[46:].any()  # residual slots: binary, categorical, unassigned
    values, valid = _all_uwbc(published)
    y = norm.normalize("action.uwbc", values)
    np.testing.assert_array_equal(y[:, 46:], values[:, 46:])  # 0/1 flags and category codes unchanged
    for slot in range(46):
        v = y[valid[:, slot], slot].astype(np.float64)
        assert abs(v.mean()) < 1e-5 and abs(v.std() - 1) < 1e-5, slot


def test_state_and_manipulation_are_normalised_over_the_dataset(published, source):
    norm = Normalizer.from_source(source, load_batch_spec())
    q = np.concatenate([ep.labels.manipulation for ep in published.episodes]).astype(np.float32)
    y = norm.normalize("action.manipulation", q).astype(np.float64)
    np.testing.assert_allclose(y.mean(axis=0), 0, atol=1e-5)
    np.testing.assert_allclose(y.std(axis=0), 1, atol=1e-5)
    assert norm.state_dim == 82 and norm.scales["observation.state"].normalize.all()


def test_the_inverse_gives_physical_units_back(published, source):
    norm = Normalizer.from_source(source, load_batch_spec())
    values, _ = _all_uwbc(published)
    back = norm.denormalize("action.uwbc", norm.normalize("action.uwbc", values))
    np.testing.assert_allclose(back, values, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(back[:, 46:], values[:, 46:])


def test_torch_and_numpy_agree_and_keep_dtype(source):
    norm = Normalizer.from_source(source, load_batch_spec())
    x = np.random.default_rng(0).normal(size=(3, 5, 56)).astype(np.float32)
    t = norm.normalize("action.uwbc", torch.from_numpy(x))
    assert t.dtype == torch.float32
    np.testing.assert_allclose(t.numpy(), norm.normalize("action.uwbc", x), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(norm.denormalize("action.uwbc", t).numpy(), x, rtol=1e-5, atol=1e-5)


def test_the_checkpoint_tensors_rebuild_the_same_normaliser(source):
    from safetensors.torch import load as st_load
    from safetensors.torch import save as st_save

    norm = Normalizer.from_source(source, load_batch_spec())
    state = norm.state_dict()
    assert all(isinstance(v, torch.Tensor) for v in state.values())
    again = Normalizer.from_state_dict(st_load(st_save(state)))
    assert again.state_features == norm.state_features
    for key, s in norm.scales.items():
        for field in ("offset", "scale", "normalize"):
            np.testing.assert_array_equal(getattr(again.scales[key], field), getattr(s, field), err_msg=key)


def test_the_dataset_normalises_what_it_reads(published, source):
    raw = WamDataset(source, "sonic", 8, normalize=False)
    ds = WamDataset(source, "sonic", 8)
    spec = load_batch_spec()
    for i in (0, 45, 140):
        a, b = raw[i], ds[i]
        np.testing.assert_allclose(b["state"], ds.normalizer.normalize_state(a["state"]), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(
            b["manipulation"], ds.normalizer.normalize(spec.manipulation.feature, a["manipulation"]), atol=1e-6
        )
        np.testing.assert_array_equal(b["uwbc_mask"], a["uwbc_mask"])
        assert (b["uwbc"][~b["uwbc_mask"]] == 0).all()  # exactly 0 where masked, after normalising too
        np.testing.assert_allclose(
            ds.normalizer.denormalize("action.uwbc", b["uwbc"])[b["uwbc_mask"]], a["uwbc"][a["uwbc_mask"]], atol=1e-5
        )


def test_min_max_maps_the_range_to_minus_one_one_and_constants_are_only_shifted():
    stats = {"min": [0.0, 2.0, 5.0], "max": [4.0, 2.0, 6.0], "mean": [1.0, 2.0, 5.5], "std": [1.0, 0.0, 0.1]}
    flags = np.array([True, True, False])
    s = feature_scale(stats, flags, "min_max", 1e-6)
    np.testing.assert_array_equal(s.offset, [2.0, 2.0, 0.0])
    np.testing.assert_array_equal(s.scale, [2.0, 1.0, 1.0])  # constant component: scale 1; unflagged: identity
    m = feature_scale(stats, flags, "mean_std", 1e-6)
    np.testing.assert_array_equal(m.offset, [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(m.scale, [1.0, 1.0, 1.0])


def test_bad_statistics_name_the_feature():
    with pytest.raises(ValueError, match="meta/stats.json: action.uwbc.std has 2 components, expected 3"):
        feature_scale({"mean": [0, 0, 0], "std": [1, 1]}, np.ones(3, bool), "mean_std", 1e-6, "action.uwbc")
    with pytest.raises(ValueError, match="non-finite statistics at component 1"):
        feature_scale({"mean": [0, float("nan")], "std": [1, 1]}, np.ones(2, bool), "mean_std", 1e-6, "x")


def test_a_prediction_comes_out_in_physical_units_with_masked_fields_zero(published, source):
    ds = WamDataset(source, "amo", 8)
    raw = WamDataset(source, "amo", 8, normalize=False)
    s, r = ds[20], raw[20]
    for y in (s["uwbc"], torch.from_numpy(s["uwbc"])):
        x = ds.normalizer.to_physical("action.uwbc", y, s["uwbc_mask"])
        x = x.numpy() if isinstance(x, torch.Tensor) else x
        np.testing.assert_allclose(x, r["uwbc"], rtol=1e-5, atol=1e-5)
        assert (x[~s["uwbc_mask"]] == 0).all()
