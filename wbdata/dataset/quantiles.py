"""Exact quantiles of more values than should be held at once: ``np.quantile`` (method linear, the same numbers)
of values read again pass by pass, in memory bounded by a histogram and a small sort, not by the number of values.

Used for dataset-wide distributions over every frame of a version (the data card's gate distribution), which at
15K episodes would otherwise load ~13.5M frames. numpy has no streaming quantile and the sketch libraries
(t-digest, DDSketch) are approximate; this is a radix-style selection: each pass histograms the values inside every
needed order statistic's interval, cuts the interval to its bin's own min and max, and sorts a bin once it is small.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np

#: Histogram bins per pass, and the most values sorted in memory per order statistic.
SELECT_BINS = 4096
SELECT_SORT_AT_MOST = 1 << 16


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """numpy's linear-interpolation kernel of ``np.quantile`` (bit-identical results)."""
    diff = b - a
    return np.where(t >= 0.5, b - diff * (1 - t), a + diff * t)


def order_statistics(
    passes: Callable[[], Iterable[np.ndarray]], ranks: Sequence[int], lo: float, hi: float
) -> dict[int, float]:
    """The values at 0-based ``ranks`` of the sorted values ``passes()`` yields (1-D float64 batches, NaN-free, all
    within [lo, hi]); ``passes`` is called once per pass (about two for a dataset's frames)."""
    # per rank: interval [a, b] holding it, values below a, values in [a, b] (None: not counted yet), its value
    state: dict[int, list] = {int(r): [float(lo), float(hi), 0, None, float(lo) if lo == hi else None] for r in ranks}
    while True:
        groups: dict[tuple[float, float, int], list[int]] = {}
        for r, (a, b, below, _, value) in state.items():
            if value is None:
                groups.setdefault((a, b, below), []).append(r)
        if not groups:
            return {r: s[4] for r, s in state.items()}
        sort = {key: all(state[r][3] is not None and state[r][3] <= SELECT_SORT_AT_MOST for r in rs)
                for key, rs in groups.items()}  # fmt: skip
        kept: dict[tuple[float, float, int], list[np.ndarray]] = {key: [] for key in groups}
        hist = {key: np.zeros(SELECT_BINS, np.int64) for key in groups}
        mins = {key: np.full(SELECT_BINS, np.inf) for key in groups}
        maxs = {key: np.full(SELECT_BINS, -np.inf) for key in groups}
        for batch in passes():
            x = np.asarray(batch, dtype=np.float64)
            for key in groups:
                a, b, _ = key
                inside = x[(x >= a) & (x <= b)]
                if sort[key]:
                    kept[key].append(inside)
                    continue
                idx = np.minimum(((inside - a) * (SELECT_BINS / (b - a))).astype(np.int64), SELECT_BINS - 1)
                hist[key] += np.bincount(idx, minlength=SELECT_BINS)
                np.minimum.at(mins[key], idx, inside)
                np.maximum.at(maxs[key], idx, inside)
        for key, rs in groups.items():
            below = key[2]
            if sort[key]:
                values = np.sort(np.concatenate(kept[key]))
                for r in rs:
                    state[r][4] = float(values[r - below])
                continue
            cum = np.cumsum(hist[key])
            for r in rs:
                k = int(np.searchsorted(cum, r - below, side="right"))
                a, b = float(mins[key][k]), float(maxs[key][k])
                state[r] = [a, b, below + (int(cum[k - 1]) if k else 0), int(hist[key][k]), a if a == b else None]


def streamed_quantiles(
    passes: Callable[[], Iterable[np.ndarray]], quantiles: Sequence[float], count: int, lo: float, hi: float
) -> np.ndarray:
    """``np.quantile(values, quantiles)`` (method linear) of the ``count`` values ``passes()`` yields, whose min and
    max are ``lo`` and ``hi`` (the caller's first read); (len(quantiles),) float64.

    Raises:
        ValueError: no values (``count`` 0).
    """
    if count < 1:
        raise ValueError("quantiles of no values")
    virtual = (count - 1) * np.asarray(quantiles, dtype=np.float64)  # numpy's virtual index of method 'linear'
    below = np.clip(np.floor(virtual), 0, count - 1).astype(np.int64)
    above = np.where(virtual >= count - 1, below, np.minimum(below + 1, count - 1))
    value = order_statistics(passes, sorted({int(r) for r in np.concatenate([below, above])}), lo, hi)
    return _lerp(
        np.array([value[int(r)] for r in below]), np.array([value[int(r)] for r in above]), virtual - np.floor(virtual)
    )
