"""Feature statistics of stats.json and of the episodes parquet, computed the way LeRobot 0.6.1 defines them but
without holding the data, restricted to valid frames and aware of value types.

Per episode (``episode_stats``): min, max, mean, std (population), count and the quantiles q01..q99 of each
component over the episode's frames, in float64 from the stored values (LeRobot estimates the quantiles from a
5000-bin histogram; ours are exact, ``numpy.quantile`` with linear interpolation).

Validity (``masked_episode_stats``): a feature whose spec entry names a ``valid`` feature has each component's
statistics computed over the frames where that component is valid only (the validity is per component, (T, k), or
per frame, (T, 1)). ``count`` keeps LeRobot's shape (1,) and meaning (the frames of the episode); the per-component
valid counts travel beside it and weight the aggregation. A component with no valid frame gets the identity
statistics of ``schemas/dataset/normalization.yaml``.

Types (``ColumnPlan``, :mod:`wbdata.dataset.normalization`): binary and categorical components (the UWBC residual registry's ``type``) are published with
identity statistics (mean 0, std 1, min -1, max 1, quantiles -1/0/1), so any LeRobot normalisation leaves them
unchanged, and with frame counts per code (``CodeCounts``) for meta/uwbc.json.

Dataset (``RunningStats``): LeRobot's ``aggregate_stats`` folds the episodes together count-weighted: min of mins,
max of maxes, count-weighted mean, the pooled variance ``sum c_i (std_i^2 + (mean_i - mean)^2) / N``, and the
count-weighted mean of each per-episode quantile (an approximation of the pooled quantile, LeRobot's convention).
``RunningStats`` computes the same numbers in one pass, adding one episode at a time (Chan's parallel update for the
variance), per component with that component's valid counts as weights, so memory does not grow with the number of
episodes. For unmasked features the result equals lerobot's ``aggregate_stats`` of the episode statistics; for
masked ones stats.json is exact and authoritative (lerobot would weight by the (1,) frame count).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from wbdata.dataset.normalization import ColumnPlan, Normalization, load_normalization


def episode_stats(
    values: np.ndarray, quantiles: Sequence[float], quantile_keys: Sequence[str]
) -> dict[str, np.ndarray]:
    """Statistics of one episode's column.

    Args:
        values: (T, k) values (any numeric or bool dtype; computed in float64).
        quantiles, quantile_keys: fractions and their stat names (``0.01`` -> ``q01``).

    Returns:
        stat name -> (k,) float64 array; ``count`` -> (1,) int64 = [T].
    """
    x = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    out = {
        "min": x.min(axis=0),
        "max": x.max(axis=0),
        "mean": x.mean(axis=0),
        "std": x.std(axis=0),
        "count": np.array([x.shape[0]], dtype=np.int64),
    }
    qs = np.quantile(x, np.asarray(quantiles, dtype=np.float64), axis=0)
    for key, q in zip(quantile_keys, qs):
        out[key] = q
    return out


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """numpy's linear-interpolation kernel of ``np.quantile`` (bit-identical results)."""
    diff = b - a
    out = a + diff * t
    return np.where(t >= 0.5, b - diff * (1 - t), out)


def masked_quantiles(x: np.ndarray, valid: np.ndarray, quantiles: Sequence[float]) -> np.ndarray:
    """(len(quantiles), k) quantiles of each column of ``x`` over its valid rows (``np.quantile``'s linear method,
    vectorised over columns); 0 for a column without a valid row.

    Args:
        x: (T, k) float64.
        valid: (T, k) bool.
    """
    n = valid.sum(axis=0)
    s = np.sort(np.where(valid, x, np.inf), axis=0)  # valid values first, in order
    s = np.where(np.isinf(s) & (np.arange(len(s))[:, None] >= n), 0.0, s)  # the padding (no inf - inf below)
    cols = np.arange(x.shape[1])
    last = np.maximum(n - 1, 0)
    out = np.zeros((len(quantiles), x.shape[1]))
    for i, q in enumerate(np.asarray(quantiles, dtype=np.float64)):
        virtual = (n - 1) * q  # numpy's virtual index of method 'linear'
        lo = np.clip(np.floor(virtual), 0, last).astype(np.int64)
        hi = np.where(virtual >= n - 1, lo, np.minimum(lo + 1, last))
        gamma = virtual - np.floor(virtual)
        out[i] = np.where(n > 0, _lerp(s[lo, cols], s[hi, cols], gamma), 0.0)
    return out


def masked_episode_stats(
    values: np.ndarray,
    valid: np.ndarray,
    quantiles: Sequence[float],
    quantile_keys: Sequence[str],
    contract: Normalization | None = None,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Statistics of one episode's column over the valid frames of each component.

    Args:
        values: (T, k) values.
        valid: (T, k) or (T, 1) / (T,) bool: which frames of each component (or of all) count.
        contract: identity statistics for components without a valid frame (default: the packaged contract).

    Returns:
        (stats, valid_counts): stat name -> (k,) float64 (``count`` -> (1,) int64 = [T], LeRobot's shape), and
        (k,) int64 valid frames per component.
    """
    x = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    v = np.asarray(valid, dtype=bool).reshape(len(values), -1)
    if v.shape[1] == 1 and x.shape[1] != 1:
        v = np.broadcast_to(v, x.shape)
    if v.shape != x.shape:
        raise ValueError(f"validity of shape {v.shape} for values of shape {x.shape}")
    n = v.sum(axis=0).astype(np.int64)
    safe_n = np.maximum(n, 1)
    mean = np.where(v, x, 0.0).sum(axis=0) / safe_n
    var = np.where(v, (x - mean) ** 2, 0.0).sum(axis=0) / safe_n
    out = {
        "min": np.where(v, x, np.inf).min(axis=0),
        "max": np.where(v, x, -np.inf).max(axis=0),
        "mean": mean,
        "std": np.sqrt(var),
        "count": np.array([x.shape[0]], dtype=np.int64),
    }
    for key, q in zip(quantile_keys, masked_quantiles(x, v, quantiles)):
        out[key] = q
    empty = n == 0
    if empty.any():
        ident = (contract or load_normalization()).identity_stats(x.shape[1], quantiles, quantile_keys)
        for key, value in ident.items():
            out[key] = np.where(empty, value, out[key])
    return out, n


def with_identity(
    stats: Mapping[str, np.ndarray],
    components: np.ndarray,
    quantiles: Sequence[float],
    quantile_keys: Sequence[str],
    contract: Normalization,
) -> dict[str, np.ndarray]:
    """A copy of ``stats`` with the identity statistics at the True entries of ``components`` ((k,) bool);
    ``count`` unchanged."""
    width = len(components)
    ident = contract.identity_stats(width, quantiles, quantile_keys)
    return {k: (v if k == "count" else np.where(components, ident[k], v)) for k, v in stats.items()}


class RunningStats:
    """Dataset statistics of one feature, folded from per-episode statistics (LeRobot's aggregation, streamed),
    weighted per component by its valid frames."""

    def __init__(self, quantile_keys: Sequence[str]):
        self.quantile_keys = tuple(quantile_keys)
        self.count = 0  # frames (LeRobot's count)
        self._n: np.ndarray | None = None  # (k,) valid frames per component folded so far
        self._mean: np.ndarray | None = None
        self._m2: np.ndarray | None = None  # per component: sum over valid frames of squared deviations from mean
        self._min: np.ndarray | None = None
        self._max: np.ndarray | None = None
        self._qsum: dict[str, np.ndarray] = {}

    @property
    def valid_counts(self) -> np.ndarray:
        """(k,) int64 valid frames per component over the episodes added."""
        if self._n is None:
            raise ValueError("no episode was added")
        return self._n.copy()

    def add(self, stats: Mapping[str, np.ndarray], valid_counts: np.ndarray | None = None) -> None:
        """Fold in one episode's statistics; ``valid_counts`` (k,): its valid frames per component (None: every
        component has all ``count`` frames). Components with 0 valid frames leave the result unchanged."""
        frames = int(stats["count"][0])
        width = np.shape(stats["mean"])
        c = np.broadcast_to(np.asarray(frames if valid_counts is None else valid_counts, dtype=np.int64), width)
        mean, var = np.asarray(stats["mean"], np.float64), np.asarray(stats["std"], np.float64) ** 2
        has = c > 0
        if self._n is None:
            self._n = np.zeros(width, np.int64)
            self._mean, self._m2 = np.zeros(width), np.zeros(width)
            self._min, self._max = np.full(width, np.inf), np.full(width, -np.inf)
            self._qsum = {k: np.zeros(width) for k in self.quantile_keys}
        n = self._n + c
        safe_n = np.maximum(n, 1)
        delta = mean - self._mean
        self._mean = np.where(has, self._mean + delta * (c / safe_n), self._mean)
        self._m2 = np.where(has, self._m2 + var * c + delta**2 * (self._n * c / safe_n), self._m2)
        self._min = np.where(has, np.minimum(self._min, stats["min"]), self._min)
        self._max = np.where(has, np.maximum(self._max, stats["max"]), self._max)
        for k in self.quantile_keys:
            self._qsum[k] = self._qsum[k] + np.where(has, np.asarray(stats[k], np.float64) * c, 0.0)
        self._n = n
        self.count += frames

    def result(
        self, contract: Normalization | None = None, quantiles: Sequence[float] | None = None
    ) -> dict[str, np.ndarray]:
        """stat name -> (k,) float64 (``count`` -> (1,) int64 = frames), as stats.json stores them. Components
        without a valid frame get the contract's identity statistics (``quantiles``: the fractions of the
        quantile keys; default: read from the keys, ``q01`` -> 0.01)."""
        if self._n is None:
            raise ValueError("no episode was added")
        n = np.maximum(self._n, 1)
        out = {
            "min": self._min,
            "max": self._max,
            "mean": self._mean,
            "std": np.sqrt(np.maximum(self._m2 / n, 0.0)),
            "count": np.array([self.count], dtype=np.int64),
        }
        for k in self.quantile_keys:
            out[k] = self._qsum[k] / n
        empty = self._n == 0
        if empty.any():
            qs = quantiles if quantiles is not None else [int(k[1:]) / 100 for k in self.quantile_keys]
            out = with_identity(
                out,
                np.broadcast_to(empty, np.shape(self._mean)),
                qs,
                self.quantile_keys,
                contract or load_normalization(),
            )
        return out


class CodeCounts:
    """Frames per code of the binary / categorical components of one feature, over their valid frames (streamed:
    memory bounded by the number of distinct values)."""

    def __init__(self, plan: ColumnPlan):
        self.plan = plan
        self._counts: dict[int, dict[float, int]] = {i: {} for i in plan.code_components}

    def add(self, values: np.ndarray, valid: np.ndarray | None) -> None:
        """Count one episode: values (T, k); valid (T, k), (T, 1), (T,) or None."""
        x = np.asarray(values).reshape(len(values), -1)
        v = None if valid is None else np.broadcast_to(np.asarray(valid, bool).reshape(len(values), -1), x.shape)
        for i, counts in self._counts.items():
            col = x[:, i] if v is None else x[v[:, i], i]
            uniq, cnt = np.unique(col, return_counts=True)
            for u, c in zip(uniq.tolist(), cnt.tolist()):
                counts[u] = counts.get(u, 0) + int(c)

    def result(self) -> dict[int, dict[str, int]]:
        """component -> {code label: frames}: every code of the component (0 when absent), then any value that is
        no code of it, as its number (``"7.0"``)."""
        out: dict[int, dict[str, int]] = {}
        for i, counts in self._counts.items():
            codes = self.plan.codes[i] or {}
            by_value = {float(code): label for label, code in codes.items()}
            row = {label: 0 for label in codes}
            for value, c in sorted(counts.items()):
                label = by_value.get(float(value), repr(float(value)))
                row[label] = row.get(label, 0) + c
            out[i] = row
        return out


class DatasetStats:
    """Every feature's statistics of one dataset: per-episode numbers for the episodes parquet, folded into the
    stats.json numbers, with validity masks and types applied per :class:`ColumnPlan`.

    Args:
        keys: the per-frame columns (stats.json keys, in order).
        plans: :func:`column_plans` (features without a plan get plain statistics).
        quantiles, quantile_keys: the spec's quantiles.
        contract: the normalisation contract (default: packaged).
    """

    def __init__(
        self,
        keys: Sequence[str],
        plans: Mapping[str, ColumnPlan],
        quantiles: Sequence[float],
        quantile_keys: Sequence[str],
        contract: Normalization | None = None,
    ):
        self.keys = tuple(keys)
        self.plans = dict(plans)
        self.quantiles, self.quantile_keys = tuple(quantiles), tuple(quantile_keys)
        self.contract = contract or load_normalization()
        self.running: dict[str, RunningStats] = {k: RunningStats(quantile_keys) for k in self.keys}
        self.codes = {k: CodeCounts(p) for k, p in self.plans.items() if p.code_components}
        self._identity = {k: ~p.normalize(self.contract) for k, p in self.plans.items()}

    def add_episode(self, columns: Mapping[str, np.ndarray], num_frames: int) -> dict[str, dict[str, np.ndarray]]:
        """Fold one episode's columns (key -> (T, ...) arrays); returns key -> its episode statistics."""
        plain = [k for k in self.keys if self.plans.get(k) is None or self.plans[k].valid_key is None]
        out: dict[str, dict[str, np.ndarray]] = {}
        counts: dict[str, np.ndarray | None] = {}
        if plain:  # one pass over one (T, K) float64 matrix: one quantile call per episode
            blocks = [np.asarray(columns[k], dtype=np.float64).reshape(num_frames, -1) for k in plain]
            all_stats = episode_stats(np.concatenate(blocks, axis=1), self.quantiles, self.quantile_keys)
            offsets = np.cumsum([0] + [b.shape[1] for b in blocks])
            for key, lo, hi in zip(plain, offsets[:-1], offsets[1:]):
                out[key] = {stat: v if stat == "count" else v[lo:hi] for stat, v in all_stats.items()}
                counts[key] = None
        for key in self.keys:
            plan = self.plans.get(key)
            if plan is not None and plan.valid_key is not None:
                out[key], counts[key] = masked_episode_stats(
                    columns[key], columns[plan.valid_key], self.quantiles, self.quantile_keys, self.contract
                )
            if plan is not None and self._identity[key].any():
                out[key] = with_identity(
                    out[key], self._identity[key], self.quantiles, self.quantile_keys, self.contract
                )
            if key in self.codes:
                self.codes[key].add(columns[key], None if plan.valid_key is None else columns[plan.valid_key])
            self.running[key].add(out[key], counts[key])
        return {k: out[k] for k in self.keys}

    def add_external(self, key: str, stats: Mapping[str, np.ndarray]) -> None:
        """Fold statistics computed elsewhere (video features) under a new or existing key."""
        if key not in self.running:
            self.running[key] = RunningStats(self.quantile_keys)
        self.running[key].add(stats)

    def result(self) -> dict[str, dict[str, np.ndarray]]:
        """key -> stats.json statistics (identity for non-normalised components and those without a valid frame)."""
        out = {}
        for key, acc in self.running.items():
            st = acc.result(self.contract, self.quantiles)
            if key in self._identity and self._identity[key].any():
                st = with_identity(st, self._identity[key], self.quantiles, self.quantile_keys, self.contract)
            out[key] = st
        return out

    def normalization(self, slot_names: Mapping[str, Sequence[str]] | None = None) -> dict[str, Any]:
        """meta/uwbc.json ``normalization``: per planned feature, per component: type, normalize, reason, valid
        frames and (binary / categorical) frames per code; plus the rule.

        Args:
            slot_names: key -> component names (default: component indices).
        """
        features: dict[str, Any] = {}
        for key, plan in self.plans.items():
            valid = self.running[key].valid_counts
            codes = self.codes[key].result() if key in self.codes else {}
            names = (slot_names or {}).get(key) or [str(i) for i in range(len(plan.types))]
            comps = []
            for i, typ in enumerate(plan.types):
                decision = self.contract.decision(typ)
                if decision.normalize and valid[i] == 0:
                    decision = self.contract.no_valid_frame
                entry: dict[str, Any] = {
                    "index": i,
                    "name": names[i],
                    "type": typ,
                    "normalize": decision.normalize,
                    "reason": decision.reason,
                    "valid_frames": int(valid[i]),
                }
                if i in codes:
                    entry["code_counts"] = codes[i]
                comps.append(entry)
            features[key] = {"valid_feature": plan.valid_key, "frames": self.running[key].count, "components": comps}
        return {
            "rule": (
                "statistics of a feature with a valid_feature use, per component, only its valid frames "
                "(valid_frames); count in stats.json stays LeRobot's (1,) = all frames. Components with "
                "normalize false carry identity statistics in stats.json (mean 0, std 1, min -1, max 1, "
                "quantiles -1/0/1: every LeRobot normalisation mode leaves them unchanged); binary and "
                "categorical ones carry code_counts over their valid frames instead "
                "(schemas/dataset/normalization.yaml)"
            ),
            "features": features,
        }


def stats_to_json(stats: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, list]]:
    """feature -> stat -> list (JSON-able; ints stay ints)."""
    return {feat: {k: v.tolist() for k, v in by_stat.items()} for feat, by_stat in stats.items()}
