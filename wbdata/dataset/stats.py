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

``DatasetStats`` computes all of an episode's features at once (one matrix, one sort), with the float operations of
the per-feature functions above, so its numbers are theirs bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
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


def _order_positions(n: np.ndarray, quantiles: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """numpy's 'linear' quantile positions in each of R sorted samples of n[r] values: (Q, R) lower and upper
    indices (clipped to the valid values) and the interpolation weight (``np.quantile``'s arithmetic)."""
    q = np.asarray(quantiles, dtype=np.float64)[:, None]
    last = np.maximum(n - 1, 0)
    virtual = (n - 1) * q  # numpy's virtual index of method 'linear'
    below = np.floor(virtual)
    lo = np.clip(below, 0, last).astype(np.int64)
    hi = np.where(virtual >= n - 1, lo, np.minimum(lo + 1, last))
    return lo, hi, virtual - below


def sorted_quantiles(rows: np.ndarray, n: np.ndarray, quantiles: Sequence[float]) -> np.ndarray:
    """(Q, R) float64 quantiles of R samples given sorted: row r of ``rows`` (R, T), any real dtype, holds its n[r]
    values ascending first (what follows is ignored); 0 where n[r] == 0; NaN where row r ends in NaN (numpy's
    rule: NaN sorts last and makes every quantile NaN). Bit-identical to ``np.quantile`` of the float64 values."""
    lo, hi, gamma = _order_positions(n, quantiles)
    r = np.arange(len(rows))
    a, b = rows[r, lo].astype(np.float64), rows[r, hi].astype(np.float64)
    empty = n == 0
    if empty.any():
        a[:, empty], b[:, empty] = 0.0, 0.0
    with np.errstate(invalid="ignore"):  # inf - inf: a NaN row's padding, set to NaN below
        out = _lerp(a, b, gamma)
    if rows.dtype.kind == "f" and rows.shape[1]:
        out[:, np.isnan(rows[:, -1])] = np.nan
    return out


def binary_quantiles(ones: np.ndarray, n: np.ndarray, quantiles: Sequence[float]) -> np.ndarray:
    """(Q, R) float64 quantiles of R samples of 0/1 values with ones[r] ones among n[r] values (their sorted
    sample is n - ones zeros then the ones; no sort needed); 0 where n[r] == 0."""
    lo, hi, gamma = _order_positions(n, quantiles)
    first_one = np.where(n > 0, n - ones, np.iinfo(np.int64).max)
    return _lerp((lo >= first_one).astype(np.float64), (hi >= first_one).astype(np.float64), gamma)


def masked_quantiles(x: np.ndarray, valid: np.ndarray, quantiles: Sequence[float]) -> np.ndarray:
    """(len(quantiles), k) quantiles of each column of ``x`` over its valid rows (``np.quantile``'s linear method,
    vectorised over columns); 0 for a column without a valid row.

    Args:
        x: (T, k) float64.
        valid: (T, k) bool.
    """
    rows = np.where(valid, x, np.inf).T.copy()  # (k, T) C-contiguous: each column's sort is over contiguous memory
    rows.sort(axis=1)  # valid values first, in order (NaN after the padding: NaN quantiles, as numpy's)
    return sorted_quantiles(rows, valid.sum(axis=0), quantiles)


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


#: Distinct values up to which :meth:`CodeCounts.add` counts all components in one pass per value.
MAX_CODES_AT_ONCE = 32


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
        components = list(self._counts)
        block = x[:, components]
        block_valid = None if v is None else v[:, components]
        seen = np.unique(block if block_valid is None else block[block_valid])
        if len(seen) <= MAX_CODES_AT_ONCE and not np.isnan(seen).any():  # a few codes: one pass per code value
            for value, u in zip(seen.tolist(), seen):
                hits = block == u
                per = (hits if block_valid is None else hits & block_valid).sum(axis=0)
                for i, c in zip(components, per.tolist()):
                    if c:
                        self._counts[i][value] = self._counts[i].get(value, 0) + c
            return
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


@dataclass(frozen=True)
class _SortGroup:
    """Components whose quantiles come from one sort per episode: ``dtype`` the sort's (float32 values sort as
    float32: their order statistics are the float64 ones, at half the work), ``parts`` (key, local component
    indices, first row) and ``columns`` their (R,) places in the episode matrix."""

    dtype: np.dtype
    parts: tuple[tuple[str, np.ndarray, int], ...]
    columns: np.ndarray


@dataclass(frozen=True)
class _Layout:
    """Where each feature's components sit in one episode's (T, K) statistics matrix: the features without a
    validity feature first (columns ``[0, plain)``), then the masked ones, each feature contiguous."""

    blocks: Mapping[str, tuple[int, int]]
    plain: int
    width: int
    identity: np.ndarray  # (K,) bool: components published with identity statistics (by type)
    sorted_groups: tuple[_SortGroup, ...]
    binary: np.ndarray  # columns of bool features: quantiles from their counts
    single: tuple[int, ...]  # masked columns (from ``plain``) that are a whole one-component feature
    valid_keys: Mapping[str, str]  # masked feature -> its validity feature
    dtypes: Mapping[str, np.dtype]  # each feature's dtype (fixed by the first episode)


class DatasetStats:
    """Every feature's statistics of one dataset: per-episode numbers for the episodes parquet, folded into the
    stats.json numbers, with validity masks and types applied per :class:`ColumnPlan`.

    An episode's features are laid side by side in one (T, K) float64 matrix, so each statistic is one numpy pass
    over it and all quantiles come from one row-wise sort (bool features from their counts), whatever the number of
    features; the results are bit-identical to :func:`episode_stats` / :func:`masked_episode_stats` per feature
    (the same float operations in the same order, per component).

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
        self.codes = {k: CodeCounts(p) for k, p in self.plans.items() if p.code_components}
        self._identity = {k: ~p.normalize(self.contract) for k, p in self.plans.items()}
        self._columns = RunningStats(quantile_keys)  # every column key's components, laid out as in _layout
        self._external: dict[str, RunningStats] = {}
        self._layout: _Layout | None = None
        self._identity_values: dict[str, np.ndarray] = {}
        self._buffers: dict[str, np.ndarray] = {}

    def _valid_key(self, key: str) -> str | None:
        plan = self.plans.get(key)
        return None if plan is None else plan.valid_key

    def _plan_layout(self, columns: Mapping[str, np.ndarray], num_frames: int) -> _Layout:
        order = [k for k in self.keys if self._valid_key(k) is None]
        plain_keys = len(order)
        order += [k for k in self.keys if self._valid_key(k) is not None]
        blocks: dict[str, tuple[int, int]] = {}
        identity: list[np.ndarray] = []
        groups: dict[np.dtype, list[tuple[str, np.ndarray, int]]] = {}
        group_columns: dict[np.dtype, list[np.ndarray]] = {}
        binary: list[np.ndarray] = []
        start = plain = 0
        for i, key in enumerate(order):
            values = np.asarray(columns[key])
            width = int(np.prod(values.shape[1:], dtype=np.int64))
            blocks[key] = (start, start + width)
            fixed = self._identity.get(key, np.zeros(width, bool))
            if len(fixed) != width:
                raise ValueError(f"feature '{key}': {width} components, its column plan types {len(fixed)}")
            identity.append(fixed)
            computed = np.flatnonzero(~fixed)  # identity components: their statistics are replaced anyway
            if values.dtype == np.bool_:
                binary.append(start + computed)
            else:
                dtype = np.dtype(np.float32 if values.dtype in (np.float32, np.float16) else np.float64)
                rows = sum(len(c) for c in group_columns.get(dtype, []))
                groups.setdefault(dtype, []).append((key, computed, rows))
                group_columns.setdefault(dtype, []).append(start + computed)
            start += width
            if i + 1 == plain_keys:
                plain = start
        sorted_groups = tuple(
            _SortGroup(dtype, tuple(parts), np.concatenate(group_columns[dtype])) for dtype, parts in groups.items()
        )
        self._identity_values = self.contract.identity_stats(start, self.quantiles, self.quantile_keys)
        return _Layout(
            blocks,
            plain,
            start,
            np.concatenate(identity) if identity else np.zeros(0, bool),
            sorted_groups,
            np.concatenate(binary) if binary else np.zeros(0, np.int64),
            tuple(lo - plain for lo, hi in blocks.values() if lo >= plain and hi - lo == 1),
            {k: v for k in order if (v := self._valid_key(k)) is not None},
            {k: np.asarray(columns[k]).dtype for k in order},
        )

    def _buffer(self, name: str, shape: tuple[int, ...], dtype: Any = np.float64) -> np.ndarray:
        """A C-contiguous scratch array of ``shape``, reused from episode to episode: a fresh multi-MB array per
        step costs more in page faults than the arithmetic on it."""
        size = int(np.prod(shape))
        flat = self._buffers.get(name)
        if flat is None or flat.size < size or flat.dtype != dtype:
            flat = self._buffers[name] = np.empty(size + size // 4, dtype)
        return flat[:size].reshape(shape)

    def _matrix(
        self, columns: Mapping[str, np.ndarray], num_frames: int, layout: _Layout
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(T, plain) float64 values of the unmasked columns; (T, K - plain) float64 values of the masked ones (0.0
        at their invalid frames), their validity and its negation."""
        width = layout.width - layout.plain
        plain = self._buffer("plain", (num_frames, layout.plain))
        masked = self._buffer("masked", (num_frames, width))
        valid = self._buffer("valid", (num_frames, width), np.bool_)
        for key, (lo, hi) in layout.blocks.items():
            values = np.asarray(columns[key]).reshape(num_frames, -1)
            if values.shape[1] != hi - lo or values.dtype != layout.dtypes[key]:
                raise ValueError(
                    f"feature '{key}': {values.shape[1]} components of {values.dtype}, the first episode had "
                    f"{hi - lo} of {layout.dtypes[key]}"
                )
            if lo < layout.plain:
                plain[:, lo:hi] = values
                continue
            v = np.asarray(columns[layout.valid_keys[key]], dtype=np.bool_).reshape(num_frames, -1)
            if v.shape[1] not in (1, values.shape[1]):
                raise ValueError(f"validity of shape {v.shape} for values of shape {values.shape} ('{key}')")
            masked[:, lo - layout.plain : hi - layout.plain] = values
            valid[:, lo - layout.plain : hi - layout.plain] = v
        invalid = np.logical_not(valid, out=self._buffer("invalid", valid.shape, np.bool_))
        np.copyto(masked, 0.0, where=invalid)
        return plain, masked, valid, invalid

    def _quantiles(
        self,
        columns: Mapping[str, np.ndarray],
        num_frames: int,
        layout: _Layout,
        invalid: np.ndarray,
        n: np.ndarray,
        total: np.ndarray,
    ) -> np.ndarray:
        """(Q, K) quantiles over the valid frames (0 for the identity components, replaced later); ``total`` (K,):
        the sums over the valid frames (of a bool column: its True count)."""
        out = np.zeros((len(self.quantiles), layout.width))
        for group in layout.sorted_groups:
            rows = self._buffer(f"rows {group.dtype}", (len(group.columns), num_frames), group.dtype)
            for key, computed, first in group.parts:
                lo, hi = layout.blocks[key]
                values = np.asarray(columns[key]).reshape(num_frames, -1)
                every = len(computed) == hi - lo
                dest = rows[first : first + len(computed)]
                dest[...] = (values if every else values[:, computed]).T
                if lo >= layout.plain:  # invalid frames sort last, after every valid value
                    skip = invalid[:, lo - layout.plain : hi - layout.plain]
                    np.copyto(dest, np.inf, where=(skip if every else skip[:, computed]).T)
            rows.sort(axis=1)
            out[:, group.columns] = sorted_quantiles(rows, n[group.columns], self.quantiles)
        if len(layout.binary):
            ones = total[layout.binary].astype(np.int64)
            out[:, layout.binary] = binary_quantiles(ones, n[layout.binary], self.quantiles)
        return out

    def add_episode(self, columns: Mapping[str, np.ndarray], num_frames: int) -> dict[str, dict[str, np.ndarray]]:
        """Fold one episode's columns (key -> (T, ...) arrays); returns key -> its episode statistics."""
        if self._layout is None:
            self._layout = self._plan_layout(columns, num_frames)
        layout = self._layout
        plain, masked, valid, invalid = self._matrix(columns, num_frames, layout)
        width, p = layout.width, layout.plain
        n = np.empty(width, np.int64)
        n[:p] = num_frames
        n[p:] = valid.sum(axis=0)
        safe_n = np.maximum(n[p:], 1)
        total, mean, std = np.empty(width), np.empty(width), np.empty(width)
        lowest, highest = np.empty(width), np.empty(width)
        # per column the float operations of x.mean(0) / x.std(0) (plain) and masked_episode_stats (masked)
        total[:p] = plain.sum(axis=0)
        mean[:p] = total[:p] / num_frames
        dev = np.subtract(plain, mean[:p], out=self._buffer("dev plain", plain.shape))
        np.multiply(dev, dev, out=dev)
        std[:p] = np.sqrt(dev.sum(axis=0) / num_frames)
        lowest[:p], highest[:p] = plain.min(axis=0), plain.max(axis=0)
        total[p:] = masked.sum(axis=0)
        mean[p:] = total[p:] / safe_n
        dev = np.subtract(masked, mean[p:], out=self._buffer("dev masked", masked.shape))
        np.multiply(dev, dev, out=dev)
        np.copyto(dev, 0.0, where=invalid)
        sq = dev.sum(axis=0)
        for j in layout.single:  # a one-component feature's own sums run along contiguous memory: numpy's pairwise
            total[p + j] = np.ascontiguousarray(masked[:, j]).sum()
            mean[p + j] = total[p + j] / safe_n[j]
            sq[j] = np.square(np.ascontiguousarray(np.where(valid[:, j], masked[:, j] - mean[p + j], 0.0))).sum()
        std[p:] = np.sqrt(sq / safe_n)
        np.copyto(dev, masked)
        np.copyto(dev, np.inf, where=invalid)
        lowest[p:] = dev.min(axis=0)
        np.copyto(dev, -np.inf, where=invalid)
        highest[p:] = dev.max(axis=0)
        qs = self._quantiles(columns, num_frames, layout, invalid, n, total)
        stats = {"min": lowest, "max": highest, "mean": mean, "std": std, "count": np.array([num_frames], np.int64)}
        stats.update(zip(self.quantile_keys, qs))
        identity = layout.identity.copy()
        identity[p:] |= n[p:] == 0  # no valid frame: identity statistics
        if identity.any():
            for stat, value in self._identity_values.items():
                stats[stat] = np.where(identity, value, stats[stat])
        self._columns.add(stats, n)
        for key, counts in self.codes.items():
            valid_key = self._valid_key(key)
            counts.add(columns[key], None if valid_key is None else columns[valid_key])
        return {
            key: {
                stat: np.array([num_frames], np.int64) if stat == "count" else value[slice(*layout.blocks[key])]
                for stat, value in stats.items()
            }
            for key in self.keys
        }

    def add_external(self, key: str, stats: Mapping[str, np.ndarray]) -> None:
        """Fold statistics computed elsewhere (video features) under a new or existing key."""
        if key in self.keys:
            raise ValueError(f"'{key}' is a column of the episodes: its statistics are computed here")
        if key not in self._external:
            self._external[key] = RunningStats(self.quantile_keys)
        self._external[key].add(stats)

    def result(self) -> dict[str, dict[str, np.ndarray]]:
        """key -> stats.json statistics (identity for non-normalised components and those without a valid frame)."""
        out = {}
        if self.keys:
            if self._layout is None:
                raise ValueError("no episode was added")
            columns = self._columns.result(self.contract, self.quantiles)
            for key in self.keys:
                lo, hi = self._layout.blocks[key]
                out[key] = {stat: v if stat == "count" else v[lo:hi] for stat, v in columns.items()}
        for key, acc in self._external.items():
            out[key] = acc.result(self.contract, self.quantiles)
        for key, st in out.items():
            if key in self._identity and self._identity[key].any():
                out[key] = with_identity(st, self._identity[key], self.quantiles, self.quantile_keys, self.contract)
        return out

    def _valid_counts(self, key: str) -> tuple[np.ndarray, int]:
        if key in self._external:
            return self._external[key].valid_counts, self._external[key].count
        if self._layout is None:
            raise ValueError("no episode was added")
        lo, hi = self._layout.blocks[key]
        return self._columns.valid_counts[lo:hi], self._columns.count

    def normalization(self, slot_names: Mapping[str, Sequence[str]] | None = None) -> dict[str, Any]:
        """meta/uwbc.json ``normalization``: per planned feature, per component: type, normalize, reason, valid
        frames and (binary / categorical) frames per code; plus the rule.

        Args:
            slot_names: key -> component names (default: component indices).
        """
        features: dict[str, Any] = {}
        for key, plan in self.plans.items():
            valid, frames = self._valid_counts(key)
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
            features[key] = {"valid_feature": plan.valid_key, "frames": frames, "components": comps}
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
