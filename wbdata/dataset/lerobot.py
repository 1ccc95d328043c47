"""A streaming LeRobot v3.0 writer (pyarrow only) and a reader of what it writes.

Layout written under the dataset root (the format lerobot 0.6.1 reads, ``CODEBASE_VERSION = "v3.0"``)::

    meta/info.json                              codebase_version, fps, features, totals, layout, robot_type, splits
    meta/stats.json                             feature -> min, max, mean, std, count, q01..q99 (dataset/stats.py)
    meta/tasks.parquet                          task (index) -> task_index
    meta/episodes/chunk-000/file-000.parquet    one row per episode: index ranges, file indices, stats/<feat>/<stat>
    data/chunk-000/file-000.parquet             per-frame columns, one row group per episode, many episodes per file
    videos/<key>/chunk-000/file-000.mp4         camera video features (h264), many episodes per file (dataset/video.py)
    meta/uwbc.json                              slot table, per-profile masks, residual sources, gate parameters
    meta/lineage.json                           per-episode provenance + dataset-level code/model/spec versions
    meta/modality.json                          GR00T-style index ranges of the state and action groups

Why our own writer rather than ``LeRobotDataset.create/add_frame/save_episode``: lerobot needs Python >= 3.12 and
torch < 2.12 (not this environment), builds a ``datasets.Dataset`` per episode (its slow save_episode), and writes
into the final directory, so a crash leaves a half dataset. This writer appends whole episodes as Arrow row groups
(vectorised, no per-frame Python), rolls data and episode files over by size like lerobot (before appending,
``size + size_per_row * rows >= limit`` starts the next file) and also after ``max_episodes_per_file`` episodes, and
keeps bounded state: statistics are folded as they come, episode rows are flushed in batches of 10, lineage is
streamed to disk; only the set of episode ids (to refuse duplicates, ~100 bytes per episode) grows. It writes into
whatever directory it is given; :mod:`wbdata.dataset.versions` gives it a staging directory and renames the finished
dataset into place.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from wbdata import __version__
from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import DatasetError, EpisodeInputError
from wbdata.dataset.features import DatasetSchema, FeatureSpec, modality_json, resolve_schema
from wbdata.dataset.stats import DatasetStats, dataset_column_plans, stats_to_json
from wbdata.dataset.uwbc_view import RESIDUALS_FEATURE
from wbdata.dataset.video import VIDEO_PATH, RollingVideoWriter, image_stats_shape
from wbdata.errors import WbdataError
from wbdata.io import sha256_file

CODEBASE_VERSION = "v3.0"
CHUNK_FILE_PATTERN = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE_PATTERN + ".parquet"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE_PATTERN + ".parquet"
INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
UWBC_PATH = "meta/uwbc.json"
LINEAGE_PATH = "meta/lineage.json"
MODALITY_PATH = "meta/modality.json"
LINEAGE_FORMAT = "wbdata.dataset_lineage/1"
#: /2 adds target_profile and label.uwbc_residuals (/1 datasets still read: wbdata/dataset/uwbc_view.py).
UWBC_META_FORMAT = "wbdata.dataset_uwbc/2"
#: Episode rows buffered before they are written as one row group of the episodes parquet (lerobot buffers 10).
EPISODE_ROWS_PER_FLUSH = 10
#: Keys of a label file's metadata copied into each episode's lineage (the rest, e.g. range reports, stay in the
#: label artifact).
LABEL_META_KEYS = (
    "format",
    "spec",
    "spec_revision",
    "spec_hash",
    "profiles",
    "residual_source",
    "model_hash",
    "smoothing",
    "episode_frame",
    "hand_model",
    "gate",
)
#: Label-metadata keys that must agree across the episodes of one dataset (a label means one thing per dataset).
LABEL_META_CONSISTENT = ("spec_hash", "residual_source", "model_hash", "smoothing")
PARQUET_COMPRESSION = "snappy"

FileCallback = Callable[[Path], None]


def _json_bytes(obj: Any) -> bytes:
    return (json.dumps(obj, indent=4, ensure_ascii=False, allow_nan=False) + "\n").encode("utf-8")


def _write_file(path: Path, data: bytes, on_file: FileCallback | None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    if on_file is not None:
        on_file(path)


# --------------------------------------------------------------------------------------------- arrow conversion
def _arrow_type(dtype: str) -> pa.DataType:
    return {"float32": pa.float32(), "bool": pa.bool_(), "int64": pa.int64()}[dtype]


def arrow_schema(schema: DatasetSchema) -> pa.Schema:
    """The data files' Arrow schema: fixed-size lists for vectors, scalars for shape [1] (what ``datasets`` writes
    for LeRobot's ``Sequence(length=k)`` / ``Value``), with the ``huggingface`` features metadata lerobot writes."""
    fields, hf = [], {}
    for key, ft in schema.info_features().items():
        if ft["dtype"] == "video":  # in videos/<key>/*.mp4, not in the data files (as lerobot writes them)
            continue
        typ = _arrow_type(ft["dtype"])
        if ft["shape"] == [1]:
            fields.append(pa.field(key, typ))
            hf[key] = {"dtype": ft["dtype"], "_type": "Value"}
        else:
            fields.append(pa.field(key, pa.list_(typ, ft["shape"][0])))
            hf[key] = {"feature": {"dtype": ft["dtype"], "_type": "Value"}, "length": ft["shape"][0], "_type": "List"}
    return pa.schema(fields, metadata={"huggingface": json.dumps({"info": {"features": hf}})})


def _arrow_column(values: np.ndarray, typ: pa.DataType) -> pa.Array:
    if pa.types.is_fixed_size_list(typ):
        return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), type=typ.value_type), typ.list_size)
    return pa.array(values.reshape(-1), type=typ)


def column_to_numpy(column: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """An Arrow column as numpy: (N, k) for fixed-size lists, (N,) for scalars."""
    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if pa.types.is_fixed_size_list(arr.type):
        return arr.flatten().to_numpy(zero_copy_only=False).reshape(len(arr), arr.type.list_size)
    return arr.to_numpy(zero_copy_only=False)


# --------------------------------------------------------------------------------------------- rolling files
class RollingParquetWriter:
    """Appends tables to ``template`` files (``chunk-CCC/file-FFF``), rolling over by size as lerobot does.

    Before an append, if the open file's size plus its average size per row times the new rows reaches
    ``max_mb``, or the file holds ``max_appends`` row groups already, the file is closed and the next index starts
    (``file_index`` up to ``chunks_size - 1``, then the next chunk). Each append is one row group. The row-group cap
    bounds the parquet footer the writer keeps in memory (about 2 KB per data row group, 26 KB per episodes row
    group), so memory does not grow with the number of episodes (lerobot caps by size only).
    """

    def __init__(
        self,
        root: Path,
        template: str,
        schema: pa.Schema,
        *,
        max_mb: int,
        chunks_size: int,
        max_appends: int,
        on_file: FileCallback | None = None,
    ):
        self.root, self.template, self.schema = root, template, schema
        self.max_bytes = max_mb * 1024 * 1024
        self.max_appends = max_appends
        self.chunks_size = chunks_size
        self.on_file = on_file
        # Dictionary-encode only integer columns: on float vectors it costs 3x the write time for larger files.
        self.dictionary_columns = [f.name for f in schema if pa.types.is_integer(f.type)]
        self.chunk_index, self.file_index = 0, 0
        self._sink: pa.OSFile | None = None
        self._writer: pq.ParquetWriter | None = None
        self._rows_in_file = 0
        self._appends_in_file = 0
        self.files_written: list[str] = []

    @property
    def current_path(self) -> Path:
        return self.root / self.template.format(chunk_index=self.chunk_index, file_index=self.file_index)

    def _rolls_over(self, num_rows: int) -> bool:
        """Whether appending ``num_rows`` starts the next file (lerobot's rule, on the open file's size)."""
        if self._writer is None:
            return False
        if self._appends_in_file >= self.max_appends:
            return True
        size = self._sink.tell()
        per_row = size / self._rows_in_file if self._rows_in_file else 0.0
        return size + per_row * num_rows >= self.max_bytes

    def location_for(self, num_rows: int) -> tuple[int, int]:
        """(chunk_index, file_index) where an append of ``num_rows`` rows will land."""
        if not self._rolls_over(num_rows):
            return self.chunk_index, self.file_index
        if self.file_index == self.chunks_size - 1:
            return self.chunk_index + 1, 0
        return self.chunk_index, self.file_index + 1

    def append(self, table: pa.Table) -> tuple[int, int]:
        """Write ``table`` as one row group; returns its (chunk_index, file_index)."""
        if self._rolls_over(table.num_rows):
            location = self.location_for(table.num_rows)
            self._close_file()
            self.chunk_index, self.file_index = location
        if self._writer is None:
            path = self.current_path
            path.parent.mkdir(parents=True, exist_ok=True)
            self._sink = pa.OSFile(str(path), "wb")
            self._writer = pq.ParquetWriter(
                self._sink, self.schema, compression=PARQUET_COMPRESSION, use_dictionary=self.dictionary_columns
            )
            self._rows_in_file = self._appends_in_file = 0
        self._writer.write_table(table, row_group_size=max(table.num_rows, 1))
        self._rows_in_file += table.num_rows
        self._appends_in_file += 1
        return self.chunk_index, self.file_index

    def _close_file(self) -> None:
        if self._writer is None:
            return
        path = self.current_path
        self._writer.close()
        self._sink.close()
        self._writer = self._sink = None
        self.files_written.append(path.relative_to(self.root).as_posix())
        if self.on_file is not None:
            self.on_file(path)

    def close(self) -> None:
        self._close_file()

    def abort(self) -> None:
        """Close handles without reporting the file (after an error; the caller discards the directory)."""
        if self._writer is not None:
            try:
                self._writer.close()
            finally:
                self._sink.close()
                self._writer = self._sink = None


# --------------------------------------------------------------------------------------------- summary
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
        from dataclasses import asdict

        return {**asdict(self), "duration_s": self.duration_s}


def _add_quality(quality: dict[str, Any], episode: EpisodeInput) -> None:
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


# --------------------------------------------------------------------------------------------- writer
class LeRobotWriter:
    """Streams episodes into a LeRobot v3.0 dataset at ``root`` (an empty or missing directory).

    Usage::

        with LeRobotWriter(root, spec, profiles=["sonic"]) as writer:
            for episode in episodes:        # one episode in memory at a time
                writer.add(episode)
        summary = writer.summary            # after the with-block finalised the metadata

    ``close()`` (the with-block's normal exit) writes the metadata files; an exception inside the block closes the
    open files without finalising (the directory is then incomplete: discard it).

    Args:
        root: output directory.
        spec: the feature spec (:func:`wbdata.dataset.features.load_feature_spec`).
        profiles: controller profiles whose masks go into meta/uwbc.json (None = those of the first episode), in
            name order whatever order they are given in; every episode must carry a mask for each.
        target_profile: the profile whose residual derivation fills ``action.uwbc``'s residual slots (None = the
            first of ``profiles`` by name); recorded in meta/uwbc.json. Every profile's own residuals are published
            in ``label.uwbc_residuals`` (:func:`wbdata.dataset.uwbc_view.uwbc_for_profile` reads them back).
        dataset_lineage: JSON-able dataset-level provenance merged into meta/lineage.json ``dataset``.
        on_file: called with each file's path when it is complete (crash tests, progress).
    """

    def __init__(
        self,
        root: str | Path,
        spec: FeatureSpec,
        *,
        profiles: Sequence[str] | None = None,
        target_profile: str | None = None,
        dataset_lineage: Mapping[str, Any] | None = None,
        on_file: FileCallback | None = None,
    ):
        self.root = Path(root)
        if self.root.exists() and any(self.root.iterdir()):
            raise DatasetError(f"{self.root}: the output directory is not empty")
        self.root.mkdir(parents=True, exist_ok=True)
        self.spec = spec
        self.requested_profiles = None if profiles is None else tuple(sorted(set(profiles)))
        if target_profile is not None and profiles is not None and target_profile not in profiles:
            raise DatasetError(
                f"target profile '{target_profile}' is not one of the profiles ({', '.join(self.requested_profiles)})"
            )
        self.target_profile = target_profile
        self.dataset_lineage = dict(dataset_lineage or {})
        self.on_file = on_file
        self.schema: DatasetSchema | None = None
        self.summary = DatasetSummary()
        self._arrow: pa.Schema | None = None
        self._data: RollingParquetWriter | None = None
        self._episodes: RollingParquetWriter | None = None
        self._videos: dict[str, RollingVideoWriter] = {}
        self._episode_rows: list[dict[str, Any]] = []
        self._episode_schema: pa.Schema | None = None
        self._stats: DatasetStats | None = None
        self._task_index: dict[str, int] = {}
        self._lineage_fh: Any = None
        self._label_facts: dict[str, Any] = {}
        self._mask_and: dict[str, np.ndarray] = {}
        self._mask_count: dict[str, np.ndarray] = {}
        self._episode_ids: set[str] = set()
        self._closed = False

    # ---- context manager ----------------------------------------------------------------------------------------
    def __enter__(self) -> "LeRobotWriter":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # ---- per episode --------------------------------------------------------------------------------------------
    def add(self, episode: EpisodeInput) -> dict[str, Any]:
        """Append one episode; returns its episodes-parquet row without the stats (index ranges, file indices).

        Raises:
            DatasetError: the episode does not fit the dataset fixed by the first episode (names it).
        """
        if self._closed:
            raise DatasetError("the writer is closed")
        if episode.episode_id in self._episode_ids:
            raise DatasetError(f"episode '{episode.episode_id}' is given twice (episode ids are unique in a dataset)")
        episode = self._as_published(episode)
        if self.schema is None:
            self._start(episode)
        schema = self.schema
        columns = schema.columns(episode)
        profiles = self._check_labels(episode)
        num_frames = episode.num_frames
        episode_index = self.summary.episodes
        start = self.summary.frames
        task = episode.task or self.spec.default_task
        if task not in self._task_index:
            self._task_index[task] = len(self._task_index)
        frame_index = np.arange(num_frames, dtype=np.int64)
        columns["timestamp"] = (frame_index / schema.fps).astype(np.float32)
        columns["frame_index"] = frame_index
        columns["episode_index"] = np.full(num_frames, episode_index, dtype=np.int64)
        columns["index"] = np.arange(start, start + num_frames, dtype=np.int64)
        columns["task_index"] = np.full(num_frames, self._task_index[task], dtype=np.int64)

        video_rows: dict[str, Any] = {}
        digest = hashlib.sha256()
        for video in schema.videos:
            ref = episode.videos[video.camera]
            if Path(ref.path).is_file() and sha256_file(ref.path) != ref.sha256:
                raise DatasetError(
                    f"episode '{episode.episode_id}': video {ref.path} has changed since ingest (its "
                    f"sha256 is not the recorded {ref.sha256[:12]}...): re-ingest the capture"
                )
            placed = self._videos[video.key].append(
                ref.path, ref.offset_s, num_frames, f"episode '{episode.episode_id}'"
            )
            prefix = f"videos/{video.key}"
            video_rows.update(
                {
                    f"{prefix}/chunk_index": placed.chunk_index,
                    f"{prefix}/file_index": placed.file_index,
                    f"{prefix}/from_timestamp": placed.from_timestamp,
                    f"{prefix}/to_timestamp": placed.to_timestamp,
                }
            )
            self._stats.add_external(video.key, placed.stats)
            for stat, value in image_stats_shape(placed.stats).items():
                video_rows[f"stats/{video.key}/{stat}"] = value.tolist()
            digest.update(f"{video.key}:{ref.sha256}:{float(ref.offset_s)!r}".encode())

        arrays = [_arrow_column(columns[f.name], f.type) for f in self._arrow]
        table = pa.Table.from_arrays(arrays, schema=self._arrow)
        chunk_index, file_index = self._data.append(table)

        row: dict[str, Any] = {
            "episode_index": episode_index,
            "tasks": [task],
            "length": num_frames,
            "data/chunk_index": chunk_index,
            "data/file_index": file_index,
            "dataset_from_index": start,
            "dataset_to_index": start + num_frames,
            **video_rows,
        }
        # Statistics of every column (over valid frames where a feature names its validity; dataset/stats.py).
        for key, ep_stats in self._stats.add_episode(columns, num_frames).items():
            for stat, value in ep_stats.items():
                row[f"stats/{key}/{stat}"] = value
            if key not in ("episode_index", "index", "task_index"):  # position in the dataset, not content
                digest.update(key.encode())
                digest.update(np.ascontiguousarray(columns[key]).tobytes())
        self._episode_rows.append(row)
        if len(self._episode_rows) >= EPISODE_ROWS_PER_FLUSH:
            self._flush_episode_rows()

        self._write_lineage(episode, episode_index, task, digest.hexdigest(), profiles)
        self._update_summary(episode, task, num_frames)
        self._episode_ids.add(episode.episode_id)
        return {k: v for k, v in row.items() if not k.startswith("stats/")}

    def _as_published(self, episode: EpisodeInput) -> EpisodeInput:
        """``episode`` with its labels as the dataset publishes them (the dataset's profiles; the target profile's
        residuals in ``action.uwbc``), fixing the profiles and target from the first episode when not given."""
        labels = episode.labels
        if self.requested_profiles is None:
            self.requested_profiles = tuple(sorted(labels.masks))
        if self.target_profile is None and self.requested_profiles:
            self.target_profile = self.requested_profiles[0]
        if not labels.residuals:  # a label file without per-profile residuals: published as it is
            return episode
        try:
            published = labels.for_dataset(self.requested_profiles, self.target_profile)
        except EpisodeInputError as exc:
            raise DatasetError(f"episode '{episode.episode_id}': {exc}") from None
        return dataclasses.replace(episode, labels=published)

    def _start(self, first: EpisodeInput) -> None:
        self.schema = resolve_schema(self.spec, first)
        self._arrow = arrow_schema(self.schema)
        spec = self.spec
        self._data = RollingParquetWriter(
            self.root,
            DATA_PATH,
            self._arrow,
            max_mb=spec.data_files_size_in_mb,
            chunks_size=spec.chunks_size,
            max_appends=spec.max_episodes_per_file,
            on_file=self.on_file,
        )
        self._stats = DatasetStats(
            self._arrow.names, dataset_column_plans(self.schema), spec.quantiles, spec.quantile_keys
        )
        for video in self.schema.videos:
            self._videos[video.key] = RollingVideoWriter(
                self.root,
                video,
                self.schema.fps,
                max_mb=spec.video_files_size_in_mb,
                chunks_size=spec.chunks_size,
                quantiles=spec.quantiles,
                quantile_keys=spec.quantile_keys,
                on_file=self.on_file,
            )
        self._episode_schema = self._make_episode_schema()
        self._episodes = RollingParquetWriter(
            self.root,
            EPISODES_PATH,
            self._episode_schema,
            max_mb=spec.data_files_size_in_mb,
            chunks_size=spec.chunks_size,
            max_appends=max(1, spec.max_episodes_per_file // EPISODE_ROWS_PER_FLUSH),
            on_file=self.on_file,
        )
        path = self.root / LINEAGE_PATH
        path.parent.mkdir(parents=True, exist_ok=True)
        self._lineage_fh = open(path, "w", encoding="utf-8")
        self._lineage_fh.write('{\n"format": "%s",\n"episodes": [\n' % LINEAGE_FORMAT)
        self.summary.fps = self.schema.fps
        self.summary.robot_type = self.schema.robot_type
        self.summary.hand_model = self.schema.hand_model

    def _make_episode_schema(self) -> pa.Schema:
        fields = [
            pa.field("episode_index", pa.int64()),
            pa.field("tasks", pa.list_(pa.string())),
            pa.field("length", pa.int64()),
            pa.field("data/chunk_index", pa.int64()),
            pa.field("data/file_index", pa.int64()),
            pa.field("dataset_from_index", pa.int64()),
            pa.field("dataset_to_index", pa.int64()),
        ]
        for key in self._arrow.names:
            for stat in ("min", "max", "mean", "std", "count", *self.spec.quantile_keys):
                value_type = pa.int64() if stat == "count" else pa.float64()
                fields.append(pa.field(f"stats/{key}/{stat}", pa.list_(value_type)))
        for video in self.schema.videos:
            prefix = f"videos/{video.key}"
            fields += [
                pa.field(f"{prefix}/chunk_index", pa.int64()),
                pa.field(f"{prefix}/file_index", pa.int64()),
                pa.field(f"{prefix}/from_timestamp", pa.float64()),
                pa.field(f"{prefix}/to_timestamp", pa.float64()),
            ]
            for stat in ("min", "max", "mean", "std", "count", *self.spec.quantile_keys):
                # lerobot keeps image/video stats per channel as (3, 1, 1); count as (1,)
                value_type = pa.list_(pa.int64()) if stat == "count" else pa.list_(pa.list_(pa.list_(pa.float64())))
                fields.append(pa.field(f"stats/{video.key}/{stat}", value_type))
        fields += [pa.field("meta/episodes/chunk_index", pa.int64()), pa.field("meta/episodes/file_index", pa.int64())]
        return pa.schema(fields)

    def _flush_episode_rows(self) -> None:
        if not self._episode_rows:
            return
        rows = self._episode_rows
        # Each row names the episodes file it is in: known once the batch's file is (after a possible rollover).
        chunk, file = self._episodes.location_for(len(rows))
        columns = {name: [r.get(name) for r in rows] for name in self._episode_schema.names}
        columns["meta/episodes/chunk_index"] = [chunk] * len(rows)
        columns["meta/episodes/file_index"] = [file] * len(rows)
        self._episodes.append(pa.Table.from_pydict(columns, schema=self._episode_schema))
        self._episode_rows = []

    def _check_labels(self, episode: EpisodeInput) -> tuple[str, ...]:
        """Check the label metadata agrees across episodes; fold the profile masks. Returns the profiles."""
        where = f"episode '{episode.episode_id}'"
        meta = episode.labels.meta
        _check_spec(where, meta)
        for key in LABEL_META_CONSISTENT:
            if key not in meta:
                continue
            if key not in self._label_facts:
                self._label_facts[key] = meta[key]
            elif self._label_facts[key] != meta[key]:
                raise DatasetError(
                    f"{where}: label metadata '{key}' is {meta[key]!r}, the dataset's "
                    f"{self._label_facts[key]!r}: label every episode with the same spec and profiles"
                )
        for key in ("profiles", "gate"):
            if key in meta and meta[key] is not None:
                first = self._label_facts.setdefault(f"{key}_by_name", {})
                entries = meta[key] if key == "profiles" else {"gate": meta[key]}
                for name, value in entries.items():
                    if name in first and first[name] != value:
                        raise DatasetError(
                            f"{where}: label metadata '{key}.{name}' differs from the first episode's "
                            "(labelled with another profile or gate version)"
                        )
                    first.setdefault(name, value)
        profiles = self.requested_profiles
        if profiles is None:
            profiles = tuple(self._mask_and) if self._mask_and else tuple(sorted(episode.labels.masks))
            self.requested_profiles = profiles
        for name in profiles:
            if name not in episode.labels.masks:
                raise DatasetError(
                    f"{where}: its label file has no mask for profile '{name}' (it has: "
                    f"{', '.join(sorted(episode.labels.masks)) or 'none'}); label it with that profile"
                )
            mask = episode.labels.masks[name]
            if name not in self._mask_and:
                self._mask_and[name] = mask.copy()
                self._mask_count[name] = mask.astype(np.int64)
            else:
                self._mask_and[name] &= mask
                self._mask_count[name] += mask
        return profiles

    def _write_lineage(
        self, episode: EpisodeInput, index: int, task: str, content_sha256: str, profiles: Sequence[str]
    ) -> None:
        entry = {
            "episode_index": index,
            "episode_id": episode.episode_id,
            "task": task,
            "length": episode.num_frames,
            "source_format": episode.source_format,
            "content_sha256": content_sha256,
            "quality": episode.quality,
            "lineage": dict(episode.lineage),
            "labels": {k: episode.labels.meta[k] for k in LABEL_META_KEYS if k in episode.labels.meta},
            "masks": {p: [int(i) for i in np.flatnonzero(episode.labels.masks[p])] for p in profiles},
        }
        if self.schema.videos:
            entry["videos"] = {
                v.key: {
                    "camera": v.camera,
                    "source_path": episode.videos[v.camera].path,
                    "source_sha256": episode.videos[v.camera].sha256,
                    "offset_s": float(episode.videos[v.camera].offset_s),
                }
                for v in self.schema.videos
            }
        sep = ",\n" if index else ""
        self._lineage_fh.write(sep + json.dumps(entry, sort_keys=True, allow_nan=False))

    def _update_summary(self, episode: EpisodeInput, task: str, num_frames: int) -> None:
        s = self.summary
        s.episodes += 1
        s.frames += num_frames
        s.tasks[task] = s.tasks.get(task, 0) + 1
        tags = s.task_tags.setdefault(task, {})
        for tag in episode.lineage.get("task_tags") or ():
            tags[str(tag)] = tags.get(str(tag), 0) + 1
        s.episodes_without_task += not episode.task
        src = s.sources.setdefault(episode.source_format, {"episodes": 0, "frames": 0, "licences": {}})
        src["episodes"] += 1
        src["frames"] += num_frames
        licence = str(episode.lineage.get("licence", ""))
        src["licences"][licence] = src["licences"].get(licence, 0) + 1
        _add_quality(s.quality, episode)

    # ---- finalisation -------------------------------------------------------------------------------------------
    def close(self) -> DatasetSummary:
        """Write the metadata files (info, stats, tasks, episodes, uwbc, lineage, modality). Idempotent."""
        if self._closed:
            return self.summary
        if self.schema is None:
            raise DatasetError("no episode was written: a dataset needs at least one episode")
        self._flush_episode_rows()
        self._data.close()
        self._episodes.close()
        for writer in self._videos.values():
            writer.close()
        schema, spec, s = self.schema, self.spec, self.summary

        stats = self._stats.result()
        for key in self._videos:
            stats[key] = image_stats_shape(stats[key])
        s.stats = stats_to_json(stats)
        _write_file(self.root / STATS_PATH, _json_bytes(s.stats), self.on_file)

        tasks = pd.DataFrame(
            {"task_index": list(self._task_index.values())}, index=pd.Index(list(self._task_index), name="task")
        )
        (self.root / TASKS_PATH).parent.mkdir(parents=True, exist_ok=True)
        tasks.to_parquet(self.root / TASKS_PATH)
        if self.on_file is not None:
            self.on_file(self.root / TASKS_PATH)

        features = schema.info_features()
        info = {
            "codebase_version": CODEBASE_VERSION,
            "fps": schema.fps,
            "features": features,
            "total_episodes": s.episodes,
            "total_frames": s.frames,
            "total_tasks": len(self._task_index),
            "chunks_size": spec.chunks_size,
            "data_files_size_in_mb": spec.data_files_size_in_mb,
            "video_files_size_in_mb": spec.video_files_size_in_mb,
            "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if schema.videos else None,
            "robot_type": schema.robot_type,
            "splits": {"train": f"0:{s.episodes}"},
        }
        _write_file(self.root / INFO_PATH, _json_bytes(info), self.on_file)
        _write_file(self.root / UWBC_PATH, _json_bytes(self._uwbc_meta()), self.on_file)
        _write_file(self.root / MODALITY_PATH, _json_bytes(modality_json(schema)), self.on_file)
        self._close_lineage()

        s.data_files = list(self._data.files_written)
        s.video_files = [f for w in self._videos.values() for f in w.files_written]
        s.features = {k: {"dtype": v["dtype"], "shape": v["shape"]} for k, v in features.items()}
        for m in s.quality["metrics"].values():
            m["mean"] = m.pop("sum") / m["episodes"]
        self._closed = True
        return s

    def _uwbc_meta(self) -> dict[str, Any]:
        schema = self.schema
        names = schema.uwbc_slot_names
        from wbdata.dataset.features import SPEC_KIND, SPEC_VERSION

        out: dict[str, Any] = {
            "format": UWBC_META_FORMAT,
            "dataset_schema": f"{SPEC_KIND}/{SPEC_VERSION}",
            "feature_spec": self.spec.name,
            "feature": "action.uwbc",
            "valid_feature": "label.uwbc_valid",
            "dim": schema.uwbc_dim,
            "slot_names": list(names),
        }
        try:
            from wbdata.uwbc.spec import default_spec

            uspec = default_spec()
            out.update(
                spec=uspec.name,
                spec_revision=uspec.revision,
                spec_hash=uspec.content_hash,
                slot_units=list(uspec.slot_units),
                fields=[
                    {
                        "name": f.name,
                        "slots": [f.start, f.stop],
                        "components": list(f.components),
                        "unit": f.unit,
                        "frame": f.frame,
                        "meaning": f.meaning,
                    }
                    for f in uspec.fields
                ],
                residuals=[
                    {
                        "slot": r.slot,
                        "name": r.name,
                        "type": r.type,
                        "codes": dict(r.codes),
                        "unit": r.unit,
                        "meaning": r.meaning,
                    }
                    for r in uspec.residuals
                ],
            )
        except (ImportError, WbdataError):  # no slot table: the names above (from the label files) still hold
            out.update(spec=None, spec_hash=None)
        out["labels"] = {k: v for k, v in self._label_facts.items() if k in LABEL_META_CONSISTENT}
        out["profile_versions"] = self._label_facts.get("profiles_by_name", {})
        out["gate"] = self._label_facts.get("gate_by_name", {}).get("gate")
        out["target_profile"] = self.target_profile
        out["residual_source"] = self._residual_source()
        out["residuals_feature"] = RESIDUALS_FEATURE if self._publishes_residuals() else None
        out["residuals_rule"] = (
            "action.uwbc slots [residual start, dim) hold target_profile's residual derivation; every profile's own "
            "derivation of those slots is label.uwbc_residuals[<profile>.<slot name>] (its validity "
            "label.uwbc_residuals_valid); wbdata.dataset.uwbc_view.uwbc_for_profile assembles a profile's vector"
        )
        profiles = {}
        for name in self.requested_profiles or ():
            mask = self._mask_and[name]
            profiles[name] = {
                "mask": mask.tolist(),
                "active_slots": [names[i] for i in np.flatnonzero(mask)],
                "episodes_providing": {names[i]: int(c) for i, c in enumerate(self._mask_count[name]) if c},
            }
        out["profiles"] = profiles
        # per slot: normalise or not (and why), valid frames, frames per code (dataset/stats.py, stats.json rule)
        out["normalization"] = self._stats.normalization({f.key: list(f.names) for f in schema.features})
        out["mask_rule"] = (
            "a slot is active for a profile when the profile consumes it AND every episode provides it "
            "(episodes_providing counts the episodes whose own mask has it)"
        )
        self.summary.profiles = {
            k: {"active_slots": v["active_slots"], "episodes_providing": v["episodes_providing"]}
            for k, v in profiles.items()
        }
        self.summary.uwbc_spec = {"spec": out.get("spec"), "spec_hash": out.get("spec_hash")}
        return out

    def _publishes_residuals(self) -> bool:
        """The dataset has every profile's residuals (the first episode's labels carried them; the rest must too)."""
        return any(f.key == RESIDUALS_FEATURE for f in self.schema.features)

    def _residual_source(self) -> dict[str, str] | None:
        """Residual field -> the profile whose derivation ``action.uwbc`` holds (the target profile for every
        residual it consumes); the label files' record when they carried no per-profile residuals."""
        labelled = self._label_facts.get("residual_source")
        if self.target_profile is None or not self._publishes_residuals():
            return labelled
        return {name: self.target_profile for name in (labelled or {})}

    def _close_lineage(self) -> None:
        from wbdata.robot.description import g1, model_hash

        dataset = {
            "wbdata_version": __version__,
            "feature_spec": {"name": self.spec.name, "content_hash": self.spec.content_hash},
            "robot_model_hash": model_hash(g1()),
            "episodes": self.summary.episodes,
            "frames": self.summary.frames,
            **self.dataset_lineage,
        }
        self.summary.lineage = dataset
        self._lineage_fh.write('\n],\n"dataset": ' + json.dumps(dataset, sort_keys=True, allow_nan=False) + "\n}\n")
        self._lineage_fh.close()
        self._lineage_fh = None
        if self.on_file is not None:
            self.on_file(self.root / LINEAGE_PATH)

    def abort(self) -> None:
        """Close open files after an error (the directory is incomplete)."""
        for w in (self._data, self._episodes, *self._videos.values()):
            if w is not None:
                w.abort()
        if self._lineage_fh is not None:
            self._lineage_fh.close()
            self._lineage_fh = None
        self._closed = True


def _check_spec(where: str, label_meta: Mapping[str, Any]) -> None:
    """Labels made under another revision of the UWBC spec than the packaged one cannot be published by this code:
    meta/uwbc.json describes the packaged spec, so a slot would carry one meaning and claim another."""
    if "spec_hash" not in label_meta:
        return
    try:
        from wbdata.uwbc.spec import default_spec

        spec = default_spec()
    except (ImportError, WbdataError):
        return
    if label_meta["spec_hash"] != spec.content_hash:
        raise DatasetError(
            f"{where}: labelled under {label_meta.get('spec', '?')} revision "
            f"{label_meta.get('spec_revision', 1)} (spec hash {str(label_meta['spec_hash'])[:12]}), "
            f"this wbdata writes {spec.name} revision {spec.revision} "
            f"({spec.content_hash[:12]}): label it again (`wbdata label-uwbc`)"
        )


def write_dataset(
    root: str | Path, episodes: Iterable[EpisodeInput], spec: FeatureSpec, **kwargs: Any
) -> DatasetSummary:
    """Write ``episodes`` (consumed lazily) as a LeRobot dataset at ``root``; see :class:`LeRobotWriter`."""
    with LeRobotWriter(root, spec, **kwargs) as writer:
        for episode in episodes:
            writer.add(episode)
    return writer.summary


# --------------------------------------------------------------------------------------------- reader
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
        from wbdata.dataset import uwbc_view as view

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
