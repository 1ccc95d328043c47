"""Offline evaluation on held-out episodes, and the paper's metrics from per-trial results.

Offline: :func:`evaluate` samples the checkpoint at frames of held-out episodes and reports, per profile and per
active UWBC field, the error of the prediction in the field's physical units (MAE, RMSE over the horizon steps
whose recorded label is valid), beside the error of the per-field mean predictor on the same frames (its RMSE is
the targets' population std), so a number can be judged.

Paper metrics (section Experiments, "Metrics"; all from trials, 20 per method and task in the paper):

- Task Success Rate (TSR): percentage of trials completing all task objectives, averaged over trials.
- Task Progress (TP): normalised progress along the ordered task stages before the first failure or
  irreversible deviation, i.e. (stages completed in order before the first failed one) / (stages), averaged over
  trials.
- Cross-WBC variance: the population variance (ddof 0) of the controller-wise mean TSRs (percent), in pp^2.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


# --------------------------------------------------------------------------------------------- paper metrics
def task_success_rate(successes: Sequence[bool]) -> float:
    """TSR in percent: 100 * (successful trials) / (trials).

    Raises:
        ValueError: no trial.
    """
    s = np.asarray(successes, dtype=bool)
    if s.size == 0:
        raise ValueError("task success rate of no trial")
    return float(100.0 * s.mean())


def trial_progress(stages: Sequence[bool]) -> float:
    """TP of one trial in [0, 1]: the stages passed in order before the first failed one, over the stage count
    (``[True, True, False, True]`` -> 0.5: a stage after a failure does not count).

    Raises:
        ValueError: no stage.
    """
    s = list(bool(x) for x in stages)
    if not s:
        raise ValueError("task progress of a trial without stages")
    passed = next((i for i, ok in enumerate(s) if not ok), len(s))
    return passed / len(s)


def task_progress(trials: Sequence[Sequence[bool]]) -> float:
    """TP in [0, 1] averaged over trials (each a sequence of ordered stage outcomes, see :func:`trial_progress`)."""
    if not trials:
        raise ValueError("task progress of no trial")
    return float(np.mean([trial_progress(t) for t in trials]))


def cross_wbc_variance(tsr_by_controller: Mapping[str, float]) -> float:
    """Population variance (pp^2) of the controller-wise mean TSRs given in percent.

    Raises:
        ValueError: fewer than two controllers.
    """
    values = np.asarray(list(tsr_by_controller.values()), dtype=np.float64)
    if values.size < 2:
        raise ValueError(f"cross-WBC variance needs at least two controllers, found {values.size}")
    return float(np.var(values, ddof=0))


@dataclass(frozen=True)
class Trial:
    """One evaluation trial: ``task``, ``controller``, ``success`` and optionally its ordered ``stages``."""

    task: str
    controller: str
    success: bool
    stages: tuple[bool, ...] = ()


def summarize_trials(trials: Iterable[Trial]) -> dict[str, Any]:
    """The paper's table of a method from its trials.

    Returns:
        ``{"per_controller": {controller: {"tasks": {task: {"tsr", "tp", "trials"}}, "mean_tsr"}},
        "mean_tsr"`` (over controllers), ``"cross_wbc_variance_pp2"`` (None with one controller)``}``; TP is None
        for a task whose trials carry no stages. A controller's mean TSR is the mean of its tasks' TSRs.
    """
    grouped: dict[str, dict[str, list[Trial]]] = {}
    for t in trials:
        grouped.setdefault(t.controller, {}).setdefault(t.task, []).append(t)
    if not grouped:
        raise ValueError("no trial to summarise")
    per: dict[str, Any] = {}
    for controller, tasks in sorted(grouped.items()):
        rows = {}
        for task, ts in sorted(tasks.items()):
            staged = [t.stages for t in ts if t.stages]
            rows[task] = {
                "tsr": task_success_rate([t.success for t in ts]),
                "tp": task_progress(staged) if staged else None,
                "trials": len(ts),
            }
        per[controller] = {"tasks": rows, "mean_tsr": float(np.mean([r["tsr"] for r in rows.values()]))}
    means = {c: v["mean_tsr"] for c, v in per.items()}
    return {
        "per_controller": per,
        "mean_tsr": float(np.mean(list(means.values()))),
        "cross_wbc_variance_pp2": cross_wbc_variance(means) if len(means) > 1 else None,
    }


# --------------------------------------------------------------------------------------------- field errors
@dataclass
class FieldErrors:
    """Running per-slot error sums over (prediction, target, valid) chunks in physical units.

    ``count`` (56,) valid steps; ``abs_sum``, ``sq_sum`` of the prediction error; ``target_sum``,
    ``target_sq_sum`` of the targets (the mean predictor's RMSE is the targets' population std)."""

    dim: int = 56
    count: np.ndarray = field(init=False)
    abs_sum: np.ndarray = field(init=False)
    sq_sum: np.ndarray = field(init=False)
    target_sum: np.ndarray = field(init=False)
    target_sq_sum: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.count = np.zeros(self.dim, np.int64)
        for name in ("abs_sum", "sq_sum", "target_sum", "target_sq_sum"):
            setattr(self, name, np.zeros(self.dim, np.float64))

    def add(self, prediction: np.ndarray, target: np.ndarray, valid: np.ndarray) -> None:
        """Accumulate (..., dim) predictions and targets where ``valid`` (..., dim) is True."""
        p = np.asarray(prediction, np.float64).reshape(-1, self.dim)
        y = np.asarray(target, np.float64).reshape(-1, self.dim)
        v = np.asarray(valid, bool).reshape(-1, self.dim)
        err = np.where(v, p - y, 0.0)
        yv = np.where(v, y, 0.0)
        self.count += v.sum(axis=0)
        self.abs_sum += np.abs(err).sum(axis=0)
        self.sq_sum += (err**2).sum(axis=0)
        self.target_sum += yv.sum(axis=0)
        self.target_sq_sum += (yv**2).sum(axis=0)

    def table(self, slot_names: Sequence[str], slot_units: Sequence[str], active: np.ndarray) -> dict[str, Any]:
        """``{slot name: {"slot", "unit", "count", "mae", "rmse", "mean_predictor_rmse"}}`` for the active slots
        with at least one valid step."""
        out = {}
        for i in np.flatnonzero(np.asarray(active, bool) & (self.count > 0)):
            n = int(self.count[i])
            mean = self.target_sum[i] / n
            out[str(slot_names[i])] = {
                "slot": int(i),
                "unit": str(slot_units[i]),
                "count": n,
                "mae": float(self.abs_sum[i] / n),
                "rmse": float(np.sqrt(self.sq_sum[i] / n)),
                "mean_predictor_rmse": float(np.sqrt(max(self.target_sq_sum[i] / n - mean**2, 0.0))),
            }
        return out


def held_out_episodes(loaded, episodes_in_version: Sequence[int]) -> tuple[list[int], bool]:
    """(episodes to evaluate, whether they are held out): the version's episodes the run did not train on; every
    episode (not held out) when it trained on all."""
    trained = loaded.trained_episodes
    every = [int(e) for e in episodes_in_version]
    if trained is None:
        return every, False
    rest = [e for e in every if e not in set(trained)]
    return (rest, True) if rest else (every, False)


def evaluate(
    loaded,
    ref: str,
    root: str | Path,
    *,
    episodes: Sequence[int] | None = None,
    profiles: Sequence[str] | None = None,
    frame_stride: int = 1,
    batch_size: int = 16,
    sampler: str | None = None,
    steps: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Per-field UWBC errors of ``loaded`` on episodes of the pinned version ``ref``, per profile.

    Args:
        loaded: a model.run.LoadedCheckpoint.
        episodes: default the held-out ones (:func:`held_out_episodes`).
        profiles: default the checkpoint's profile.
        frame_stride: evaluate every this-many-th conditioning frame of each episode.
        sampler, steps, seed: the sampler (default the preset's) and its seed.

    Returns:
        ``{"dataset", "checkpoint", "step", "episodes", "held_out", "frames", "profiles": {profile: {"fields":
        {name: errors}, "active_fields", "rmse_over_mean_predictor"}}}``; the last is the mean over fields of
        model RMSE / mean-predictor RMSE (below 1: better than the mean).
    """
    from model.data.loader import WamDataset
    from model.data.source import open_pinned
    from model.predict import inference_batch, require_uwbc_interface, sample_physical
    from model.run import open_dataset

    require_uwbc_interface(loaded)
    if frame_stride < 1:
        raise ValueError(f"frame_stride must be >= 1, found {frame_stride}")
    source = open_pinned(ref, root, verify=False)
    if episodes is None:
        chosen, held_out = held_out_episodes(loaded, [e["episode_index"] for e in source.episodes])
    else:
        chosen = [int(e) for e in episodes]
        trained = loaded.trained_episodes
        held_out = trained is not None and not set(chosen) & set(trained)
    meta = source.uwbc_meta
    names, units = meta["slot_names"], meta["slot_units"]
    report: dict[str, Any] = {
        "dataset": source.ref,
        "checkpoint": str(loaded.path),
        "step": loaded.step,
        "episodes": chosen,
        "held_out": bool(held_out),
        "profiles": {},
    }
    for profile in profiles or [loaded.profile]:
        src, dataset = open_dataset(
            ref, root, profile, loaded.config, episodes=chosen, verify=False, normalizer=loaded.normalizer
        )
        raw = WamDataset(src, profile, loaded.config.horizon, normalize=False, episodes=chosen, image_offsets=(0,))
        errors = FieldErrors(len(names))
        indices = [
            int(dataset.episode_starts[k]) + t
            for k, ep in enumerate(dataset.episodes)
            for t in range(0, int(ep["length"]), frame_stride)
        ]
        for start in range(0, len(indices), batch_size):
            chunk = indices[start : start + batch_size]
            batch = inference_batch([dataset[i] for i in chunk], dataset.profile_mask)
            uwbc, _ = sample_physical(loaded, dataset, batch, sampler=sampler, steps=steps, seed=seed + start)
            targets = [raw[i] for i in chunk]
            errors.add(uwbc, np.stack([t["uwbc"] for t in targets]), np.stack([t["uwbc_mask"] for t in targets]))
        fields = errors.table(names, units, dataset.profile_mask)
        ratios = [f["rmse"] / f["mean_predictor_rmse"] for f in fields.values() if f["mean_predictor_rmse"] > 0]
        report["frames"] = len(indices)
        report["profiles"][profile] = {
            "fields": fields,
            "active_fields": int(np.asarray(dataset.profile_mask).sum()),
            "rmse_over_mean_predictor": float(np.mean(ratios)) if ratios else None,
        }
    return report
