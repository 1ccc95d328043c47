"""The bounded facts about a written dataset that the version record and the data card state."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from wbdata.dataset.episode import EpisodeInput


@dataclass
class DatasetSummary:
    """Bounded facts about a written dataset (for the version record and the data card).

    Attributes:
        episodes, frames, fps: totals and rate.
        robot_type, hand_model: as in info.json / the motions.
        tasks: task -> number of episodes.
        task_tags: task -> {tag: episodes} (tags from each episode's lineage ``task_tags``, the capture's annotation).
        episodes_without_task: episodes written with the spec's default task.
        sources: capture format -> {"episodes", "frames", "licences": {licence ("" = not recorded): episodes}}.
        quality: {"verdicts": {verdict: n}, "not_retargeted": n, "metrics": {name: {"mean", "max", "episodes"}}}.
        profiles: profile -> {"active_slots": [...], "episodes_providing": {slot name: n}}.
        uwbc_spec: slot table name and hash.
        data_files: relative paths of the data files.
        video_files: relative paths of the mp4 files of the video features.
        features: feature key -> {"shape", "dtype"}.
        stats: feature -> stat -> list (stats.json).
        lineage: the dataset-level record of meta/lineage.json (code version, robot model hash, feature spec, ...).
    """

    episodes: int = 0
    frames: int = 0
    fps: int = 0
    robot_type: str = ""
    hand_model: str = ""
    tasks: dict[str, int] = field(default_factory=dict)
    task_tags: dict[str, dict[str, int]] = field(default_factory=dict)
    episodes_without_task: int = 0
    sources: dict[str, dict[str, int]] = field(default_factory=dict)
    quality: dict[str, Any] = field(default_factory=lambda: {"verdicts": {}, "not_retargeted": 0, "metrics": {}})
    profiles: dict[str, Any] = field(default_factory=dict)
    uwbc_spec: dict[str, Any] = field(default_factory=dict)
    data_files: list[str] = field(default_factory=list)
    video_files: list[str] = field(default_factory=list)
    features: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    lineage: dict[str, Any] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return self.frames / self.fps if self.fps else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "duration_s": self.duration_s}


def add_quality(quality: dict[str, Any], episode: EpisodeInput) -> None:
    """Fold one episode's retarget quality into ``DatasetSummary.quality``: its verdict counted, every finite
    metric summed (the writer divides by ``episodes`` at the end) and maxed; an episode without a quality record
    counts as not retargeted."""
    if episode.quality is None:
        quality["not_retargeted"] += 1
        return
    verdict = str(episode.quality.get("verdict", "unknown"))
    quality["verdicts"][verdict] = quality["verdicts"].get(verdict, 0) + 1
    for name, value in (episode.quality.get("metrics") or {}).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            continue
        m = quality["metrics"].setdefault(name, {"sum": 0.0, "max": -np.inf, "episodes": 0})
        m["sum"] += float(value)
        m["max"] = max(m["max"], float(value))
        m["episodes"] += 1
