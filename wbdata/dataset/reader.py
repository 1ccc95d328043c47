"""A pyarrow reader of a LeRobot v3.0 dataset (what :mod:`wbdata.dataset.writer` writes, or any v3.0 dataset)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from wbdata.dataset import uwbc_view as view
from wbdata.dataset.arrow import column_to_numpy
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.metadata import CODEBASE_VERSION, INFO_PATH, STATS_PATH, TASKS_PATH, UWBC_PATH


class LeRobotReader:
    """Reads a dataset this module wrote (or any LeRobot v3.0 dataset) with pyarrow; video features are not decoded
    (:meth:`video_file` gives an episode's mp4 and its time range).

    Attributes:
        root: dataset root.
        info: meta/info.json.
        stats: meta/stats.json (lists).
        tasks: task strings by task_index.
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)
        try:
            self.info = json.loads((self.root / INFO_PATH).read_text())
            self.stats = json.loads((self.root / STATS_PATH).read_text())
            tasks = pd.read_parquet(self.root / TASKS_PATH)
        except (OSError, ValueError, KeyError) as exc:
            raise DatasetError(f"{self.root}: not a readable LeRobot v3.0 dataset: {exc}") from None
        if self.info.get("codebase_version") != CODEBASE_VERSION:
            raise DatasetError(
                f"{self.root}: codebase_version {self.info.get('codebase_version')!r}, expected {CODEBASE_VERSION}"
            )
        self.tasks = [t for t, _ in sorted(zip(tasks.index, tasks["task_index"]), key=lambda p: p[1])]
        self._episodes: list[dict[str, Any]] | None = None

    @property
    def episodes(self) -> list[dict[str, Any]]:
        """The episodes parquet rows without the stats columns, in episode order (read on first use)."""
        if self._episodes is None:
            rows: list[dict[str, Any]] = []
            try:
                for path in sorted((self.root / "meta/episodes").glob("chunk-*/file-*.parquet")):
                    pf = pq.ParquetFile(path)
                    names = [n for n in pf.schema_arrow.names if not n.startswith("stats/")]
                    rows.extend(pf.read(columns=names).to_pylist())
            except (OSError, ValueError) as exc:
                raise DatasetError(f"{self.root}: unreadable episodes parquet: {exc}") from None
            self._episodes = sorted(rows, key=lambda r: r["episode_index"])
        return self._episodes

    @property
    def fps(self) -> int:
        return int(self.info["fps"])

    @property
    def num_episodes(self) -> int:
        return int(self.info["total_episodes"])

    @property
    def num_frames(self) -> int:
        return int(self.info["total_frames"])

    @property
    def features(self) -> dict[str, Any]:
        return self.info["features"]

    def video_file(self, episode_index: int, key: str) -> tuple[Path, float, float]:
        """(mp4 path, from_timestamp_s, to_timestamp_s) of an episode's video feature ``key`` (times in the file)."""
        if not 0 <= episode_index < len(self.episodes):
            raise DatasetError(f"{self.root}: no episode {episode_index} ({len(self.episodes)} episodes)")
        row = self.episodes[episode_index]
        prefix = f"videos/{key}"
        if f"{prefix}/chunk_index" not in row or not self.info.get("video_path"):
            raise DatasetError(f"{self.root}: no video feature '{key}'")
        path = self.root / self.info["video_path"].format(
            video_key=key, chunk_index=row[f"{prefix}/chunk_index"], file_index=row[f"{prefix}/file_index"]
        )
        return path, float(row[f"{prefix}/from_timestamp"]), float(row[f"{prefix}/to_timestamp"])

    def data_files(self) -> list[Path]:
        return sorted((self.root / "data").glob("chunk-*/file-*.parquet"))

    def episode(self, episode_index: int, columns: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """One episode's columns as numpy ((T, k) vectors, (T,) scalars)."""
        if not 0 <= episode_index < len(self.episodes):
            raise DatasetError(f"{self.root}: no episode {episode_index} ({len(self.episodes)} episodes)")
        row = self.episodes[episode_index]
        path = self.root / self.info["data_path"].format(
            chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]
        )
        table = pq.read_table(
            path, columns=list(columns) if columns else None, filters=[("episode_index", "=", episode_index)]
        )
        return {name: column_to_numpy(table.column(name)) for name in table.column_names}

    def uwbc_for_profile(self, profile: str, episode_index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One episode's (T, D) UWBC values and validity and the (D,) mask, as controller ``profile`` consumes them
        (:func:`wbdata.dataset.uwbc_view.uwbc_for_profile`)."""
        keys = [view.UWBC_FEATURE, view.UWBC_VALID_FEATURE]
        names: tuple[str, ...] = ()
        if view.RESIDUALS_FEATURE in self.features:
            keys += [view.RESIDUALS_FEATURE, view.RESIDUALS_VALID_FEATURE]
            names = tuple(self.features[view.RESIDUALS_FEATURE]["names"])
        return view.uwbc_for_profile(self.episode(episode_index, keys), self.meta_json(UWBC_PATH), profile, names)

    def read_all(self, columns: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Every frame of the dataset, in index order (for tests and small datasets)."""
        tables = [pq.read_table(p, columns=list(columns) if columns else None) for p in self.data_files()]
        table = pa.concat_tables(tables)
        return {name: column_to_numpy(table.column(name)) for name in table.column_names}

    def episode_stats(self, episode_index: int) -> dict[str, dict[str, list]]:
        """The stats/<feat>/<stat> columns of one episode's row."""
        for path in sorted((self.root / "meta/episodes").glob("chunk-*/file-*.parquet")):
            table = pq.read_table(path, filters=[("episode_index", "=", episode_index)])
            if table.num_rows:
                row = table.to_pylist()[0]
                out: dict[str, dict[str, list]] = {}
                for key, value in row.items():
                    if key.startswith("stats/"):
                        _, feat, stat = key.split("/")
                        out.setdefault(feat, {})[stat] = value
                return out
        raise DatasetError(f"{self.root}: no episode {episode_index}")

    def meta_json(self, relpath: str) -> Any:
        """A JSON file under the root (``meta/uwbc.json``, ``meta/lineage.json``, ``meta/modality.json``)."""
        try:
            return json.loads((self.root / relpath).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DatasetError(f"{self.root / relpath}: unreadable: {exc}") from None
