"""The per-stage progress bar: done / failed / cached counts and the frames/s of the frames processed."""

from __future__ import annotations

import io

from pipelines.progress import StageProgress, frames_of


def test_counts_outcomes_and_only_processed_frames():
    with StageProgress("retarget", unit="segment", file=io.StringIO(), disable=False) as bar:
        bar.set_total(4)
        bar("done", 500)
        bar("cached", 900)
        bar("failed", 0)
        bar("done", 250)
        assert dict(bar.counts) == {"done": 2, "cached": 1, "failed": 1}
        assert bar.frames == 750, "cached frames cost nothing: not in the rate"
        assert bar.postfix().startswith("done 2 failed 1 cached 1, ") and bar.postfix().endswith(" frames/s")
        assert bar.bar.n == 4


def test_frames_of_a_summary_with_frames_or_segments():
    assert frames_of({"frames": 430}) == 430
    assert frames_of({"segments": [{"frames": 100}, {"frames": 30}]}) == 130
    assert frames_of({}) == 0
