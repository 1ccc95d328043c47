"""model/evaluate.py: the paper's metrics against hand-computed values, the per-field error sums, and the offline
evaluation of a checkpoint on held-out episodes (counts and errors recomputed here from the targets)."""

from __future__ import annotations

import numpy as np
import pytest

from model.evaluate import (
    FieldErrors,
    Trial,
    cross_wbc_variance,
    evaluate,
    summarize_trials,
    task_progress,
    task_success_rate,
    trial_progress,
)
from tests.model.trained import train_tiny


def test_task_success_rate_is_a_percentage_of_trials():
    assert task_success_rate([True, False, True, True]) == 75.0
    assert task_success_rate([False] * 20) == 0.0
    with pytest.raises(ValueError):
        task_success_rate([])


def test_task_progress_counts_stages_before_the_first_failure():
    assert trial_progress([True, True, False, True]) == 0.5  # the stage after the failure does not count
    assert trial_progress([True, True, True]) == 1.0
    assert trial_progress([False, True]) == 0.0
    assert task_progress([[True, True, False, True], [True, True, True, True]]) == pytest.approx(0.75)
    with pytest.raises(ValueError):
        trial_progress([])


def test_cross_wbc_variance_is_the_population_variance_in_pp2():
    # mean 90; deviations 0, -10, +10 -> (0 + 100 + 100) / 3 (population, not the sample variance 100)
    assert cross_wbc_variance({"amo": 90.0, "sonic": 80.0, "gear_wbc": 100.0}) == pytest.approx(200 / 3)
    assert cross_wbc_variance({"a": 50.0, "b": 50.0}) == 0.0
    with pytest.raises(ValueError):
        cross_wbc_variance({"amo": 90.0})


def test_summarize_trials_hand_computed():
    trials = [
        # amo: task A 2/2 successes, task B 1/2 -> TSRs 100, 50, mean 75
        Trial("A", "amo", True, (True, True)),
        Trial("A", "amo", True, (True, True)),
        Trial("B", "amo", True),
        Trial("B", "amo", False),
        # sonic: task A 1/2 (TP (1 + 0.5) / 2), task B 0/1 -> TSRs 50, 0, mean 25
        Trial("A", "sonic", True, (True, True)),
        Trial("A", "sonic", False, (True, False)),
        Trial("B", "sonic", False),
    ]
    s = summarize_trials(trials)
    amo, sonic = s["per_controller"]["amo"], s["per_controller"]["sonic"]
    assert amo["tasks"]["A"] == {"tsr": 100.0, "tp": 1.0, "trials": 2}
    assert amo["tasks"]["B"] == {"tsr": 50.0, "tp": None, "trials": 2}
    assert sonic["tasks"]["A"]["tp"] == pytest.approx(0.75) and sonic["tasks"]["B"]["tsr"] == 0.0
    assert amo["mean_tsr"] == 75.0 and sonic["mean_tsr"] == 25.0
    assert s["mean_tsr"] == 50.0
    assert s["cross_wbc_variance_pp2"] == pytest.approx(625.0)  # ((75-50)^2 + (25-50)^2) / 2
    assert summarize_trials([Trial("A", "amo", True)])["cross_wbc_variance_pp2"] is None


def test_field_errors_known_values():
    e = FieldErrors(dim=3)
    pred = np.array([[1.0, 2.0, 9.0], [3.0, 2.0, 9.0]])
    target = np.array([[0.0, 2.0, 0.0], [5.0, 4.0, 0.0]])
    valid = np.array([[True, True, False], [True, True, False]])
    e.add(pred, target, valid)
    table = e.table(["a", "b", "c"], ["m", "rad", "1"], np.array([True, True, True]))
    assert set(table) == {"a", "b"}  # c: no valid step
    assert table["a"]["count"] == 2 and table["a"]["mae"] == pytest.approx(1.5)  # |1-0|, |3-5|
    assert table["a"]["rmse"] == pytest.approx(np.sqrt((1 + 4) / 2))
    assert table["a"]["mean_predictor_rmse"] == pytest.approx(2.5)  # targets 0, 5: population std 2.5
    assert table["b"]["mae"] == pytest.approx(1.0) and table["b"]["mean_predictor_rmse"] == pytest.approx(1.0)
    assert table["b"]["unit"] == "rad" and table["b"]["slot"] == 1
    assert set(e.table(["a", "b", "c"], ["m", "rad", "1"], np.array([False, True, True]))) == {"b"}


def test_evaluate_on_held_out_episodes(published, tmp_path):
    from model.data.loader import WamDataset
    from model.data.source import open_pinned
    from model.predict import inference_batch, sample_physical
    from model.run import load_checkpoint

    loaded = load_checkpoint(train_tiny(published, tmp_path / "run"))
    report = evaluate(loaded, published.ref, published.root, frame_stride=5, batch_size=4, steps=2)
    assert report["episodes"] == [3, 4] and report["held_out"] is True
    assert report["frames"] == 2 + 8  # frames 0, 5 of episode 3 (9 frames); 0, 5, ..., 35 of episode 4

    # Recompute the errors of episode 4 at frames 0 and 20 from the physical targets.
    one = evaluate(loaded, published.ref, published.root, episodes=[4], frame_stride=20, batch_size=8, steps=2)
    source = open_pinned(published.ref, published.root, verify=False)
    raw = WamDataset(source, "amo", loaded.config.horizon, normalize=False, episodes=[4])
    norm = WamDataset(source, "amo", loaded.config.horizon, episodes=[4], normalizer=loaded.normalizer)
    batch = inference_batch([norm[0], norm[20]], norm.profile_mask)
    uwbc, _ = sample_physical(loaded, norm, batch, steps=2, seed=0)
    target = np.stack([raw[0]["uwbc"], raw[20]["uwbc"]])
    valid = np.stack([raw[0]["uwbc_mask"], raw[20]["uwbc_mask"]])
    names = source.uwbc_meta["slot_names"]
    fields = one["profiles"]["amo"]["fields"]
    assert set(fields) == {names[i] for i in np.flatnonzero(valid.any(axis=(0, 1)))}
    for name, f in fields.items():
        i = f["slot"]
        v = valid[..., i]
        assert f["count"] == int(v.sum())
        assert f["mae"] == pytest.approx(float(np.abs(uwbc[..., i] - target[..., i])[v].mean()), rel=1e-5)
        assert f["mean_predictor_rmse"] == pytest.approx(float(target[..., i][v].std()), rel=1e-4, abs=1e-7)
    assert one["held_out"] is True and one["profiles"]["amo"]["rmse_over_mean_predictor"] > 0
