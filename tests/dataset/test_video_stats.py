"""lerobot's image statistics of the camera videos."""

from __future__ import annotations

import numpy as np

from wbdata.dataset.video_stats import ChannelHistogram


def test_channel_histogram_matches_numpy():
    rng = np.random.default_rng(0)
    hist, frames = ChannelHistogram(), [rng.integers(0, 256, (20, 30, 3), dtype=np.uint8) for _ in range(4)]
    for f in frames:
        hist.add(f)
    got = hist.stats([0.01, 0.1, 0.5, 0.9, 0.99], ["q01", "q10", "q50", "q90", "q99"])
    x = np.concatenate([f.reshape(-1, 3) for f in frames]).astype(np.float64) / 255
    np.testing.assert_allclose(got["mean"], x.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(got["std"], x.std(axis=0), rtol=1e-12)
    np.testing.assert_array_equal(got["min"], x.min(axis=0))
    np.testing.assert_array_equal(got["max"], x.max(axis=0))
    for q, key in [(0.01, "q01"), (0.1, "q10"), (0.5, "q50"), (0.99, "q99")]:
        np.testing.assert_allclose(got[key], np.quantile(x, q, axis=0), rtol=1e-12, atol=1e-12)
    assert got["count"].tolist() == [4]
