"""The one adapter between model/ and wbdata's dataset API: every ``wbdata.dataset`` import of model/ is here.

A training run opens a *pinned* published version (``NAME@X.Y.Z``; a bare name, ``latest`` or a version range is
refused), verifies every file hash against the version record before the first step (a file changed after
publishing refuses the run, naming the file) and records the version's content hash in its checkpoints.
:class:`DatasetSource` holds what the loader needs of the version (metadata only: info, stats, uwbc meta, the
episodes table, tasks); the per-frame data stay in the parquet files and are read on demand (model/data/loader.py).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.dataset.arrow import column_to_numpy
from wbdata.dataset.errors import DatasetError, IntegrityError, RegistryError, VersionNotFoundError
from wbdata.dataset.metadata import UWBC_PATH
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.refs import VersionRef
from wbdata.dataset.registry import open_version
from wbdata.dataset.uwbc_view import (
    RESIDUALS_FEATURE,
    RESIDUALS_VALID_FEATURE,
    UWBC_FEATURE,
    UWBC_VALID_FEATURE,
)
from wbdata.dataset.uwbc_view import uwbc_for_profile as _uwbc_for_profile

__all__ = [
    "DatasetError",
    "DatasetSource",
    "IntegrityError",
    "RESIDUALS_FEATURE",
    "RESIDUALS_VALID_FEATURE",
    "RegistryError",
    "UWBC_FEATURE",
    "UWBC_VALID_FEATURE",
    "VersionNotFoundError",
    "column_to_numpy",
    "open_pinned",
    "parse_pinned",
]


def parse_pinned(ref: str) -> VersionRef:
    """``NAME@X.Y.Z`` -> VersionRef; anything else (a bare name, ``NAME@latest``, ``NAME@1.2``) is refused.

    Raises:
        RegistryError: the reference does not pin one exact version (the message says what to write).
    """
    text = str(ref)
    name, sep, version = text.partition("@")
    if not sep:
        raise RegistryError(
            f"dataset '{text}' is not pinned: a training run needs an exact published version NAME@X.Y.Z "
            f"(e.g. {text}@1.0.0; `wbdata datasets list --root DIR` shows them)"
        )
    try:
        return VersionRef.parse(text)
    except RegistryError as exc:
        raise RegistryError(f"dataset '{text}' is not pinned to one version: {exc}") from None


@dataclass
class DatasetSource:
    """A published version opened for training: metadata in memory, data files on disk.

    Attributes:
        ref: ``NAME@X.Y.Z``.
        path: the version directory (a LeRobot v3.0 root).
        content_hash: the version's content hash (sha256 hex), recorded in checkpoints.
        verified: True when every file hash was recomputed on open (``verify=True``).
        info, stats, uwbc_meta: meta/info.json, meta/stats.json, meta/uwbc.json.
        tasks: task strings by task_index.
        episodes: per episode (index order) ``episode_index, length, dataset_from_index, dataset_to_index,
            data_file`` (absolute path of its data parquet).
    """

    ref: str
    path: Path
    content_hash: str
    verified: bool
    info: Mapping[str, Any]
    stats: Mapping[str, Any]
    uwbc_meta: Mapping[str, Any]
    tasks: Sequence[str]
    episodes: Sequence[Mapping[str, Any]]
    video_keys: Sequence[str] = field(default_factory=tuple)

    @property
    def fps(self) -> int:
        return int(self.info["fps"])

    @property
    def features(self) -> Mapping[str, Any]:
        return self.info["features"]

    @property
    def target_profile(self) -> str:
        return str(self.uwbc_meta.get("target_profile"))

    @property
    def profiles(self) -> list[str]:
        return sorted((self.uwbc_meta.get("profiles") or {}).keys())

    def profile_mask(self, profile: str) -> np.ndarray:
        """(56,) bool: the dataset's capability mask of ``profile`` (consumed AND provided by every episode).

        Raises:
            DatasetError: the profile is not in the dataset (the message lists those that are).
        """
        profiles = self.uwbc_meta.get("profiles") or {}
        if profile not in profiles:
            raise DatasetError(
                f"{self.ref}: meta/uwbc.json has no profile '{profile}' (profiles: {', '.join(sorted(profiles))})"
            )
        return np.asarray(profiles[profile]["mask"], dtype=bool)

    def uwbc_columns(self, profile: str) -> list[str]:
        """The columns :meth:`uwbc_for_profile` needs for ``profile``."""
        cols = [UWBC_FEATURE, UWBC_VALID_FEATURE]
        if profile != self.target_profile and RESIDUALS_FEATURE in self.features:
            cols += [RESIDUALS_FEATURE, RESIDUALS_VALID_FEATURE]
        return cols

    def uwbc_for_profile(
        self, columns: Mapping[str, np.ndarray], profile: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``profile``'s (T, 56) values, (T, 56) validity and (56,) mask from rows of :meth:`uwbc_columns`."""
        names: tuple[str, ...] = ()
        if RESIDUALS_FEATURE in self.features:
            names = tuple(self.features[RESIDUALS_FEATURE]["names"])
        return _uwbc_for_profile(columns, self.uwbc_meta, profile, names)

    def normalization_flags(self, key: str, width: int) -> np.ndarray:
        """(width,) bool: which components of feature ``key`` the version's statistics mark normalisable.

        meta/uwbc.json ``normalization.features[key].components[i].normalize`` where the feature is listed there
        (binary / categorical / unassigned slots and components without a valid frame are False); a feature not
        listed is continuous throughout (every component True).
        """
        listed = ((self.uwbc_meta.get("normalization") or {}).get("features") or {}).get(key)
        flags = np.ones(width, dtype=bool)
        if listed is not None:
            for comp in listed["components"]:
                flags[int(comp["index"])] = bool(comp["normalize"])
        return flags

    def video_file(self, episode_index: int, key: str) -> tuple[Path, float, float]:
        """(mp4 path, from_timestamp_s, to_timestamp_s) of an episode's camera ``key``."""
        return LeRobotReader(self.path).video_file(episode_index, key)


def open_pinned(ref: str, root: str | Path, *, verify: bool = True) -> DatasetSource:
    """Open the pinned published version ``ref`` under registry ``root`` for training.

    Args:
        ref: ``NAME@X.Y.Z`` (refused otherwise: a run must name the exact data it trained on).
        root: the registry root.
        verify: recompute every file's sha256 against the version record first (the default; call it so before a
            training run's first step). False runs only the cheap check (sizes, links, mtimes) of every open.

    Raises:
        RegistryError: unpinned reference, or ``root`` is not a registry.
        VersionNotFoundError: no such version (lists the published ones).
        IntegrityError: a file of the version was changed, added or removed after publishing (names the file).
    """
    version = open_version(parse_pinned(ref), root, verify=verify)
    reader = version.reader()
    info = reader.info
    data_path = info["data_path"]
    episodes = []
    for row in reader.episodes:
        episodes.append(
            {
                "episode_index": int(row["episode_index"]),
                "length": int(row["length"]),
                "dataset_from_index": int(row["dataset_from_index"]),
                "dataset_to_index": int(row["dataset_to_index"]),
                "data_file": str(
                    version.path
                    / data_path.format(chunk_index=row["data/chunk_index"], file_index=row["data/file_index"])
                ),
            }
        )
    uwbc_meta = reader.meta_json(UWBC_PATH) if (version.path / UWBC_PATH).is_file() else {}
    video_keys = tuple(k for k, f in info["features"].items() if f.get("dtype") == "video")
    return DatasetSource(
        ref=str(version.ref),
        path=Path(version.path),
        content_hash=version.content_hash,
        verified=verify,
        info=info,
        stats=reader.stats,
        uwbc_meta=uwbc_meta,
        tasks=list(reader.tasks),
        episodes=episodes,
        video_keys=video_keys,
    )
