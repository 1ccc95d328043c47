"""The metadata of a LeRobot v3.0 dataset as wbdata writes it: the file layout, info.json, the tasks and episodes
parquet tables, and the UWBC slot table record of meta/uwbc.json.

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
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd
import pyarrow as pa

if TYPE_CHECKING:
    from wbdata.dataset.columns import DatasetSchema
    from wbdata.dataset.feature_spec import FeatureSpec
    from wbdata.uwbc.spec import UwbcSpec

CODEBASE_VERSION = "v3.0"
CHUNK_FILE_PATTERN = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE_PATTERN + ".parquet"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE_PATTERN + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE_PATTERN + ".mp4"
INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
UWBC_PATH = "meta/uwbc.json"
LINEAGE_PATH = "meta/lineage.json"
MODALITY_PATH = "meta/modality.json"
LINEAGE_FORMAT = "wbdata.dataset_lineage/1"
#: /2 adds target_profile and label.uwbc_residuals (/1 datasets still read: wbdata/dataset/uwbc_view.py).
UWBC_META_FORMAT = "wbdata.dataset_uwbc/2"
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
#: LeRobot's per-frame columns, written by the writer for every dataset (lerobot DEFAULT_FEATURES).
DEFAULT_FEATURES: dict[str, dict[str, Any]] = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
#: The statistics of every column besides its quantiles (stats.json and the episodes parquet's stats/<key>/<stat>).
STAT_KEYS = ("min", "max", "mean", "std", "count")

FileCallback = Callable[[Path], None]


def json_bytes(obj: Any) -> bytes:
    """``obj`` as the UTF-8 JSON of a metadata file (indented, no NaN)."""
    return (json.dumps(obj, indent=4, ensure_ascii=False, allow_nan=False) + "\n").encode("utf-8")


def write_file(path: Path, data: bytes, on_file: FileCallback | None) -> None:
    """Write one finished file (parents created) and report it to ``on_file``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    if on_file is not None:
        on_file(path)


def info_json(schema: DatasetSchema, spec: FeatureSpec, *, episodes: int, frames: int, tasks: int) -> dict[str, Any]:
    """meta/info.json of a dataset of ``episodes`` episodes, ``frames`` frames and ``tasks`` distinct tasks."""
    return {
        "codebase_version": CODEBASE_VERSION,
        "fps": schema.fps,
        "features": schema.info_features(),
        "total_episodes": episodes,
        "total_frames": frames,
        "total_tasks": tasks,
        "chunks_size": spec.chunks_size,
        "data_files_size_in_mb": spec.data_files_size_in_mb,
        "video_files_size_in_mb": spec.video_files_size_in_mb,
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if schema.videos else None,
        "robot_type": schema.robot_type,
        "splits": {"train": f"0:{episodes}"},
    }


def write_tasks(root: Path, task_index: Mapping[str, int], on_file: FileCallback | None) -> None:
    """meta/tasks.parquet: the task strings (the index) -> task_index, as lerobot writes it."""
    tasks = pd.DataFrame({"task_index": list(task_index.values())}, index=pd.Index(list(task_index), name="task"))
    (root / TASKS_PATH).parent.mkdir(parents=True, exist_ok=True)
    tasks.to_parquet(root / TASKS_PATH)
    if on_file is not None:
        on_file(root / TASKS_PATH)


def episodes_schema(columns: Sequence[str], quantile_keys: Sequence[str], video_keys: Sequence[str]) -> pa.Schema:
    """The Arrow schema of the episodes parquet: index ranges and file indices, ``stats/<column>/<stat>`` of every
    data column, the file indices and time range of every video feature and its per-channel stats."""
    fields = [
        pa.field("episode_index", pa.int64()),
        pa.field("tasks", pa.list_(pa.string())),
        pa.field("length", pa.int64()),
        pa.field("data/chunk_index", pa.int64()),
        pa.field("data/file_index", pa.int64()),
        pa.field("dataset_from_index", pa.int64()),
        pa.field("dataset_to_index", pa.int64()),
    ]
    for key in columns:
        for stat in (*STAT_KEYS, *quantile_keys):
            value_type = pa.int64() if stat == "count" else pa.float64()
            fields.append(pa.field(f"stats/{key}/{stat}", pa.list_(value_type)))
    for key in video_keys:
        prefix = f"videos/{key}"
        fields += [
            pa.field(f"{prefix}/chunk_index", pa.int64()),
            pa.field(f"{prefix}/file_index", pa.int64()),
            pa.field(f"{prefix}/from_timestamp", pa.float64()),
            pa.field(f"{prefix}/to_timestamp", pa.float64()),
        ]
        for stat in (*STAT_KEYS, *quantile_keys):
            # lerobot keeps image/video stats per channel as (3, 1, 1); count as (1,)
            value_type = pa.list_(pa.int64()) if stat == "count" else pa.list_(pa.list_(pa.list_(pa.float64())))
            fields.append(pa.field(f"stats/{key}/{stat}", value_type))
    fields += [pa.field("meta/episodes/chunk_index", pa.int64()), pa.field("meta/episodes/file_index", pa.int64())]
    return pa.schema(fields)


def uwbc_spec_meta(uspec: UwbcSpec) -> dict[str, Any]:
    """The slot table's part of meta/uwbc.json: its name, revision and hash, slot units, fields and residuals."""
    return {
        "spec": uspec.name,
        "spec_revision": uspec.revision,
        "spec_hash": uspec.content_hash,
        "slot_units": list(uspec.slot_units),
        "fields": [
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
        "residuals": [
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
    }
