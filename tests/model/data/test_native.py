"""The no-UWBC ablation's data side: ``native_command`` / ``native_command_mask`` of a sample are export-native's
mapping (wbdata.uwbc.native) of the physical UWBC window, masked where invalid or padded, normalised with
statistics of the training frames that the normaliser (and so every checkpoint) carries; ``train_run`` sets
``ablation.native_dim`` from the profile, ``wbdata train --ablation`` maps to the config, and prediction refuses
such a checkpoint."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner

from model.data.loader import WamDataset, collate
from model.data.normalize import NATIVE_KEY, Normalizer
from model.data.samples import window
from model.data.source import open_pinned

PROFILE = "amo"
HORIZON = 8


@pytest.fixture(scope="module")
def source(published):
    return open_pinned(published.ref, published.root, verify=False)


@pytest.fixture(scope="module")
def amo():
    from wbdata.uwbc.profiles import load_profile

    return load_profile(PROFILE)


def _samples(ds: WamDataset):
    """Sample indices covering every episode: its first, a middle and its last frames (the last are padded)."""
    starts = ds.episode_starts
    out = []
    for k in range(len(ds.episodes)):
        lo, hi = int(starts[k]), int(starts[k + 1])
        out += sorted({lo, (lo + hi) // 2, hi - 2, hi - 1})
    return out


def test_the_native_chunk_is_export_natives_mapping_of_the_physical_uwbc_window(source, amo):
    from wbdata.uwbc.native import native_valid, uwbc_to_native

    physical = WamDataset(source, PROFILE, HORIZON, normalize=False)
    native = WamDataset(source, PROFILE, HORIZON, normalize=False, native=True)
    assert native.native_names == [c.name for c in amo.native]
    seen_valid = seen_masked = seen_pad = 0
    for i in _samples(native):
        k, t = native.locate(i)
        arrays = physical.episode_arrays(k)
        rows, is_pad = window(t, arrays.length, native.offsets)
        valid = arrays.uwbc_valid[rows] & native.profile_mask[None, :]
        expected = uwbc_to_native(arrays.uwbc[rows].astype(np.float64), amo, valid)
        expected_mask = native_valid(valid, amo) & np.isfinite(expected) & ~is_pad[:, None]
        sample = native[i]
        assert sample["native_command"].shape == (HORIZON, amo.native_dim)
        assert sample["native_command"].dtype == np.float32
        np.testing.assert_array_equal(sample["native_command_mask"], expected_mask)
        np.testing.assert_allclose(
            sample["native_command"][expected_mask], expected[expected_mask].astype(np.float32), rtol=0, atol=0
        )
        assert (sample["native_command"][~expected_mask] == 0).all()
        assert not sample["native_command_mask"][is_pad].any()
        seen_valid += int(expected_mask.sum())
        seen_masked += int((~expected_mask & ~is_pad[:, None]).sum())
        seen_pad += int(is_pad.sum())
    assert seen_valid > 0 and seen_pad > 0 and seen_masked > 0  # valid, invalid and padded steps
    batch = collate([native[i] for i in _samples(native)[:3]])
    assert batch["native_command"].shape == (3, HORIZON, amo.native_dim)
    assert batch["native_command_mask"].dtype.is_floating_point is False
    assert "native_command" not in collate([physical[0]])  # the UWBC interface has no native keys


def test_native_commands_are_normalised_with_the_training_frames_statistics(source, amo):
    episodes = [0, 1, 2]
    physical = WamDataset(source, PROFILE, HORIZON, normalize=False, native=True, episodes=episodes)
    ds = WamDataset(source, PROFILE, HORIZON, native=True, episodes=episodes)
    values = np.concatenate([physical.episode_arrays(k).native for k in range(3)]).astype(np.float64)
    valid = np.concatenate([physical.episode_arrays(k).native_valid for k in range(3)])
    scale = ds.normalizer.scales[NATIVE_KEY]
    categorical = np.array([c.from_uwbc.op == "code_map" for c in amo.native])
    for j in range(amo.native_dim):
        col = values[valid[:, j], j]
        if categorical[j] or col.size == 0:
            assert not scale.normalize[j] and scale.offset[j] == 0 and scale.scale[j] == 1
            continue
        assert scale.normalize[j]
        np.testing.assert_allclose(scale.offset[j], col.mean(), rtol=1e-5, atol=1e-6)
        std = col.std()
        np.testing.assert_allclose(scale.scale[j], std if std >= ds.spec.normalization.min_scale else 1.0, rtol=1e-4)
    for i in _samples(ds)[:8]:
        raw, norm = physical[i], ds[i]
        np.testing.assert_array_equal(norm["native_command_mask"], raw["native_command_mask"])
        m = raw["native_command_mask"]
        expected = np.where(
            scale.normalize, (raw["native_command"] - scale.offset) / scale.scale, raw["native_command"]
        )
        np.testing.assert_allclose(norm["native_command"][m], expected[m], rtol=1e-5, atol=1e-5)
        assert (norm["native_command"][~m] == 0).all()
    # the statistics travel with the normaliser's state (checkpoints, predictions) and are reused as given
    back = Normalizer.from_state_dict(ds.normalizer.state_dict())
    np.testing.assert_array_equal(back.scales[NATIVE_KEY].offset, scale.offset)
    again = WamDataset(source, PROFILE, HORIZON, native=True, episodes=[4], normalizer=back)
    assert again.normalizer.scales[NATIVE_KEY] is back.scales[NATIVE_KEY]


def test_a_no_uwbc_run_trains_with_finite_losses_and_prediction_refuses_it(published, amo, tmp_path):
    from model.predict import predict_frame
    from model.run import RunError, ablation_overrides, load_checkpoint, train_run

    out = tmp_path / "run"
    result = train_run(
        published.ref,
        published.root,
        profile=PROFILE,
        steps=2,
        out=out,
        episodes=[0, 1, 2],
        overrides=ablation_overrides("no-uwbc"),
    )
    assert result.steps == 2
    assert np.isfinite(result.loss_first) and np.isfinite(result.loss_last)
    loaded = load_checkpoint(out)
    assert loaded.config.ablation.wbc_interface == "native"
    assert loaded.config.ablation.native_dim == amo.native_dim
    assert loaded.normalizer.scales[NATIVE_KEY].width == amo.native_dim
    assert loaded.data_record["native_names"] == [c.name for c in amo.native]
    with pytest.raises(RunError, match="no-UWBC ablation checkpoint"):
        predict_frame(loaded, published.ref, published.root, 0, 0)


def test_a_native_dim_other_than_the_profiles_width_is_refused(published, amo, tmp_path):
    from model.run import RunError, train_run

    wrong = amo.native_dim + 1
    with pytest.raises(RunError, match=f"profile 'amo' has {amo.native_dim} native"):
        train_run(
            published.ref,
            published.root,
            profile=PROFILE,
            steps=1,
            out=tmp_path / "run",
            overrides={"ablation": {"wbc_interface": "native", "native_dim": wrong}},
        )


@pytest.mark.parametrize(
    ("name", "check"),
    [
        ("no-uwbc", lambda c: c.ablation.wbc_interface == "native" and c.ablation.structured_streams),
        ("no-casa", lambda c: c.casa_beta == 0 and c.ablation.wbc_interface == "uwbc"),
        ("monolithic", lambda c: not c.ablation.structured_streams and c.casa_beta > 0),
    ],
)
def test_the_cli_ablation_option_maps_to_the_config(name, check, monkeypatch, tmp_path):
    import model.run
    from model.config import load_preset
    from wbdata.cli import cli

    seen = {}

    def fake_train_run(ref, root, **kwargs):
        seen.update(kwargs)
        return SimpleNamespace(checkpoint=tmp_path, steps=1, loss_first=1.0, loss_last=1.0,
                               dataset_content_hash="0" * 64, metrics=tmp_path / "m.jsonl")  # fmt: skip

    monkeypatch.setattr(model.run, "train_run", fake_train_run)
    args = ["train", "--dataset", "x@1.0.0", "--root", str(tmp_path), "--profile", PROFILE, "--steps", "1",
            "--out", str(tmp_path / "run"), "--ablation", name]  # fmt: skip
    result = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert check(load_preset("tiny-cpu", **seen["overrides"]))
    seen.clear()
    result = CliRunner().invoke(cli, args[:-2], catch_exceptions=False)
    assert result.exit_code == 0 and seen["overrides"] is None
