"""Timestamps of irregularly sampled captures: duplicates, monotonicity, gaps, segments, uniform resampling.

Pure numpy, vectorised over frames (and over joints). Any reader whose source has no fixed rate (PICO: one
packet per display frame) or whose timestamps need checking goes through these steps:

1. :func:`dedupe_timestamps` -- keep the first of each run of identical timestamps; a backwards jump is an error
   (never sorted silently).
2. :func:`plan_timeline` -- the above, then split at gaps longer than ``max_gap_s`` (or reject, by policy) and drop
   segments shorter than ``min_segment_s``, with a repair note for every change.
3. :func:`resample_uniform` -- each segment onto a uniform grid: positions linear, rotations SLERP (shorter arc),
   validity flags true only where every source frame that contributes is valid.

Units: times in seconds (s), rates in Hz. Arrays carry time on axis 0. Errors are
:class:`~wbdata.errors.CaptureError` naming the file and the sample (and the source's own numbering, e.g. the line
of a text file, through :class:`SourceLabels`).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wbdata.errors import CaptureError
from wbdata.rotations import slerp_pairs_wxyz

#: Tolerance (s) when counting how many samples of a uniform grid fit in a time span (float round-off).
_GRID_EPS_S = 1e-9


@dataclass(frozen=True)
class SourceLabels:
    """How errors name the samples of one source.

    Attributes:
        path: the capture file.
        numbers: optional (T,) source number of each sample (e.g. the 1-based line of a text file); the sample
            index is used when None.
        unit: what a number counts ("line", "frame", ...).
    """

    path: str | Path
    numbers: np.ndarray | None = None
    unit: str = "frame"

    def describe(self, index: int) -> str:
        """'line 57' / 'frame 12' for sample ``index``."""
        number = int(self.numbers[index]) if self.numbers is not None else int(index)
        return f"{self.unit} {number}"


@dataclass(frozen=True)
class Gap:
    """A stretch without samples longer than ``max_gap_s``.

    Attributes:
        after_index: index (into the original samples) of the last sample before the gap.
        start_s: time of that sample, s.
        duration_s: time to the next sample, s.
    """

    after_index: int
    start_s: float
    duration_s: float


@dataclass(frozen=True)
class Segment:
    """A run of samples with no gap longer than ``max_gap_s``.

    Attributes:
        indices: (N,) int indices into the original samples (duplicates already removed), increasing.
        start_s: time of the first sample, s.
        end_s: time of the last sample, s.
    """

    indices: np.ndarray
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class TimelinePlan:
    """What :func:`plan_timeline` decided.

    Attributes:
        kept: (K,) indices of the samples that survive deduplication.
        duplicates_dropped: number of samples dropped because their timestamp repeats the previous one.
        gaps: gaps longer than ``max_gap_s``, in time order.
        segments: the segments kept (>= ``min_segment_s``), in time order.
        dropped_segments: the segments dropped for being too short.
        repairs: a human-readable note per change.
    """

    kept: np.ndarray
    duplicates_dropped: int
    gaps: list[Gap]
    segments: list[Segment]
    dropped_segments: list[Segment] = field(default_factory=list)
    repairs: list[str] = field(default_factory=list)


def _as_times(timestamps_s: np.ndarray, labels: SourceLabels) -> np.ndarray:
    t = np.asarray(timestamps_s, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"timestamps_s must be 1-D, got shape {t.shape}")
    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        raise CaptureError(labels.path, f"non-finite timestamp at {labels.describe(k)}", frame=k, field="timestamp")
    return t


def dedupe_timestamps(timestamps_s: np.ndarray, labels: SourceLabels) -> tuple[np.ndarray, int]:
    """Indices of the samples to keep: the first of each run of identical timestamps.

    Args:
        timestamps_s: (T,) sample times, s, in recording order.
        labels: how to name samples in errors.

    Returns:
        (kept indices (K,), number of samples dropped).

    Raises:
        CaptureError: on a non-finite timestamp, or where a timestamp is earlier than the one before it (the error
            names that sample; nothing is sorted).
    """
    t = _as_times(timestamps_s, labels)
    steps = np.diff(t)
    back = steps < 0
    if back.any():
        k = int(np.argmax(back)) + 1
        raise CaptureError(
            labels.path,
            f"timestamps go backwards at {labels.describe(k)}: {t[k]:.6f} s after {t[k - 1]:.6f} s at "
            f"{labels.describe(k - 1)} (a clock jump or reordered frames; refusing to sort)",
            frame=k,
            field="timestamp",
        )
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1:] = steps > 0
    kept = np.flatnonzero(keep)
    return kept, int(t.shape[0] - kept.shape[0])


def find_gaps(timestamps_s: np.ndarray, max_gap_s: float) -> np.ndarray:
    """Indices i (into ``timestamps_s``) where ``t[i+1] - t[i] > max_gap_s``; times must be increasing."""
    t = np.asarray(timestamps_s, dtype=np.float64)
    return np.flatnonzero(np.diff(t) > max_gap_s)


def plan_timeline(
    timestamps_s: np.ndarray,
    *,
    max_gap_s: float,
    gap_policy: str,
    min_segment_s: float,
    labels: SourceLabels,
) -> TimelinePlan:
    """Deduplicate, check monotonicity, find gaps and cut the samples into segments.

    Args:
        timestamps_s: (T,) sample times, s, in recording order.
        max_gap_s: a step between consecutive (deduplicated) samples longer than this is a gap, s.
        gap_policy: "split" (each gap ends a segment) or "reject" (a gap is a CaptureError).
        min_segment_s: segments shorter than this are dropped (with a repair note), s.
        labels: how to name samples in errors and notes.

    Raises:
        CaptureError: non-finite or backwards timestamps; a gap under policy "reject"; fewer than two samples.
    """
    if gap_policy not in ("split", "reject"):
        raise ValueError(f"gap_policy must be 'split' or 'reject', got {gap_policy!r}")
    t = _as_times(timestamps_s, labels)
    if t.shape[0] < 2:
        raise CaptureError(labels.path, f"a capture needs at least 2 samples, found {t.shape[0]}")
    kept, dropped = dedupe_timestamps(t, labels)
    repairs = []
    if dropped:
        repairs.append(
            f"dropped {dropped} repeated sample(s) with the same timestamp as the previous one (kept the first)"
        )
    tk = t[kept]
    gap_at = find_gaps(tk, max_gap_s)
    gaps = [Gap(int(kept[i]), float(tk[i]), float(tk[i + 1] - tk[i])) for i in gap_at]
    if gaps and gap_policy == "reject":
        g = gaps[0]
        nxt = int(kept[gap_at[0] + 1])
        raise CaptureError(
            labels.path,
            f"tracking gap of {g.duration_s:.3f} s (> max_gap_s {max_gap_s} s) between {labels.describe(g.after_index)} "
            f"and {labels.describe(nxt)}, and gap_policy is 'reject' (use gap_policy 'split' to keep the pieces)",
            frame=nxt,
            field="timestamp",
        )
    bounds = np.concatenate([[0], gap_at + 1, [kept.shape[0]]])
    segments, short = [], []
    for a, b in itertools.pairwise(bounds):
        seg = Segment(kept[a:b], float(tk[a]), float(tk[b - 1]))
        (segments if seg.duration_s >= min_segment_s and b - a >= 2 else short).append(seg)
    for g in gaps:
        repairs.append(
            f"split at a {g.duration_s:.3f} s gap after {labels.describe(g.after_index)} (t = {g.start_s:.3f} s)"
        )
    for seg in short:
        repairs.append(
            f"dropped a {seg.duration_s:.3f} s segment ({labels.describe(int(seg.indices[0]))} to "
            f"{labels.describe(int(seg.indices[-1]))}): shorter than min_segment_s {min_segment_s} s"
            + (" (a single sample)" if seg.indices.shape[0] < 2 else "")
        )
    return TimelinePlan(kept, dropped, gaps, segments, short, repairs)


def uniform_grid(start_s: float, end_s: float, fps: float) -> np.ndarray:
    """Absolute times ``start_s + arange(n) / fps`` covering [start_s, end_s] (n >= 1), s."""
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps}")
    n = int(np.floor((end_s - start_s) * fps + _GRID_EPS_S)) + 1
    return start_s + np.arange(max(n, 1)) / fps


def bracket(timestamps_s: np.ndarray, query_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bracketing source samples of each query time.

    Args:
        timestamps_s: (T,) strictly increasing source times, s (T >= 2).
        query_s: (N,) query times inside [timestamps_s[0], timestamps_s[-1]], s.

    Returns:
        lo: (N,) int index of the sample at or before each query (clipped to [0, T-2]).
        frac: (N,) weight of sample lo+1 in [0, 1]; the query is ``(1-frac) t[lo] + frac t[lo+1]``.
    """
    t = np.asarray(timestamps_s, dtype=np.float64)
    q = np.asarray(query_s, dtype=np.float64)
    lo = np.clip(np.searchsorted(t, q, side="right") - 1, 0, t.shape[0] - 2)
    frac = np.clip((q - t[lo]) / (t[lo + 1] - t[lo]), 0.0, 1.0)
    return lo, frac


def _weights(frac: np.ndarray, ndim: int) -> np.ndarray:
    """frac (N,) reshaped to broadcast against an (N, ...) array of ``ndim`` dimensions."""
    return frac.reshape((-1,) + (1,) * (ndim - 1))


def lerp_bracketed(values: np.ndarray, lo: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Linear interpolation of (T, ...) values at the bracketed queries -> (N, ...)."""
    v = np.asarray(values, dtype=np.float64)
    w = _weights(frac, v.ndim)
    return (1.0 - w) * v[lo] + w * v[lo + 1]


def slerp_bracketed(quats_wxyz: np.ndarray, lo: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Spherical interpolation of (T, ..., 4) unit quaternions (wxyz) at the bracketed queries -> (N, ..., 4).

    Vectorised over queries and any middle axes (joints): :func:`wbdata.rotations.slerp_pairs_wxyz` (shorter arc,
    normalised lerp where the two rotations are closer than ~1e-6 rad).
    """
    q = np.asarray(quats_wxyz, dtype=np.float64)
    return slerp_pairs_wxyz(q[lo], q[lo + 1], _weights(frac, q.ndim))


def flags_bracketed(flags: np.ndarray, lo: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """(T, ...) bool flags at the bracketed queries -> (N, ...): True only where every source sample with a
    non-zero interpolation weight is True (a query landing exactly on a sample needs only that sample)."""
    f = np.asarray(flags, dtype=bool)
    w = _weights(frac, f.ndim)
    return (f[lo] | (w >= 1.0)) & (f[lo + 1] | (w <= 0.0))


@dataclass(frozen=True)
class Resampled:
    """Channels resampled onto a uniform grid.

    Attributes:
        timestamps_s: (N,) ``arange(N) / fps``: time since the first source sample, s.
        source_times_s: (N,) the same instants on the source clock, s.
        fps: the grid rate, Hz.
        positions: name -> (N, ..., 3) (or any trailing shape) linearly interpolated values.
        quaternions_wxyz: name -> (N, ..., 4) SLERP-interpolated unit quaternions.
        flags: name -> (N, ...) bool, True where every contributing source sample was True.
    """

    timestamps_s: np.ndarray
    source_times_s: np.ndarray
    fps: float
    positions: dict[str, np.ndarray]
    quaternions_wxyz: dict[str, np.ndarray]
    flags: dict[str, np.ndarray]

    @property
    def num_frames(self) -> int:
        return int(self.timestamps_s.shape[0])


def resample_uniform(
    timestamps_s: np.ndarray,
    fps: float,
    *,
    positions: Mapping[str, np.ndarray] | None = None,
    quaternions_wxyz: Mapping[str, np.ndarray] | None = None,
    flags: Mapping[str, np.ndarray] | None = None,
) -> Resampled:
    """Resample channels sampled at ``timestamps_s`` onto ``t0 + arange(N) / fps`` (t0 = first sample).

    The bracketing indices and fractions are computed once and shared by every channel.

    Args:
        timestamps_s: (T,) strictly increasing source times, s (T >= 2; deduplicate first).
        fps: output rate, Hz.
        positions: name -> (T, ...) values interpolated linearly (positions, m; any real-valued channel).
        quaternions_wxyz: name -> (T, ..., 4) unit quaternions (wxyz), SLERP with sign correction.
        flags: name -> (T, ...) bool validity; an output sample is True only if both bracketing source samples
            are True (a source sample with zero weight does not count).

    Returns:
        :class:`Resampled` with N = floor((t[-1] - t[0]) * fps) + 1 samples; the grid never extrapolates.
    """
    t = np.asarray(timestamps_s, dtype=np.float64)
    if t.ndim != 1 or t.shape[0] < 2:
        raise ValueError(f"need at least 2 timestamps in a 1-D array, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("timestamps_s must be finite and strictly increasing (deduplicate first)")
    grid = uniform_grid(float(t[0]), float(t[-1]), float(fps))
    lo, frac = bracket(t, grid)

    def check(name: str, arr: np.ndarray) -> np.ndarray:
        if arr.shape[0] != t.shape[0]:
            raise ValueError(f"channel '{name}' has {arr.shape[0]} samples for {t.shape[0]} timestamps")
        return arr

    pos_out = {k: lerp_bracketed(check(k, np.asarray(v)), lo, frac) for k, v in (positions or {}).items()}
    quat_out = {}
    for k, v in (quaternions_wxyz or {}).items():
        v = check(k, np.asarray(v, dtype=np.float64))
        if v.shape[-1] != 4:
            raise ValueError(f"quaternion channel '{k}' must end in 4 (wxyz), got shape {v.shape}")
        quat_out[k] = slerp_bracketed(v, lo, frac)
    flag_out = {k: flags_bracketed(check(k, np.asarray(v)), lo, frac) for k, v in (flags or {}).items()}
    return Resampled(np.arange(grid.shape[0]) / float(fps), grid, float(fps), pos_out, quat_out, flag_out)


def hold_fill(values: np.ndarray, valid: np.ndarray, default: np.ndarray | None = None) -> np.ndarray:
    """Replace invalid samples by the last valid one (samples before the first valid take the first valid).

    Args:
        values: (T, ...) samples.
        valid: (T,) bool.
        default: value (broadcast to one sample) used everywhere when no sample is valid; when None the values
            are returned unchanged in that case.

    Returns:
        (T, ...) a new array; valid samples are untouched.
    """
    v = np.asarray(values)
    ok = np.asarray(valid, dtype=bool)
    if ok.shape != v.shape[:1]:
        raise ValueError(f"valid has shape {ok.shape}, expected ({v.shape[0]},)")
    if not ok.any():
        out = v.copy()
        if default is not None:
            out[...] = default
        return out
    idx = np.where(ok, np.arange(ok.shape[0]), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.argmax(ok))
    return v[idx]
