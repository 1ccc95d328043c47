"""The bounded facts the writer keeps about a dataset (version record, data card)."""

from __future__ import annotations

import dataclasses

import pytest

from tests.dataset.helpers import episode
from wbdata.dataset.summary import DatasetSummary, add_quality


def test_quality_is_counted_summed_and_maxed():
    quality = DatasetSummary().quality
    metric = "keypoint_pos_err_m.mean"
    for seed, value in ((1, 0.02), (2, 0.05), (3, "n/a")):
        add_quality(quality, dataclasses.replace(episode(seed), quality={"verdict": "ok", "metrics": {metric: value}}))
    add_quality(quality, dataclasses.replace(episode(4), quality={"verdict": "suspect", "metrics": {"flag": True}}))
    add_quality(quality, dataclasses.replace(episode(5), quality=None))
    assert quality["verdicts"] == {"ok": 3, "suspect": 1} and quality["not_retargeted"] == 1
    # the string and the bool are skipped
    assert quality["metrics"] == {metric: {"sum": pytest.approx(0.07), "max": 0.05, "episodes": 2}}


def test_duration_and_dict():
    summary = DatasetSummary(episodes=2, frames=150, fps=50)
    assert summary.duration_s == 3.0 and DatasetSummary().duration_s == 0.0
    assert summary.as_dict()["duration_s"] == 3.0 and summary.as_dict()["frames"] == 150
