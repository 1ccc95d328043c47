"""The LeRobot v3.0 metadata files: info.json, tasks.parquet, the episodes parquet schema, uwbc.json's slot table."""

from __future__ import annotations

import json

import pandas as pd
import pyarrow as pa

from tests.dataset.helpers import episode
from wbdata.dataset.columns import resolve_schema
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.metadata import (
    DATA_PATH,
    TASKS_PATH,
    episodes_schema,
    info_json,
    json_bytes,
    uwbc_spec_meta,
    write_tasks,
)
from wbdata.uwbc.spec import default_spec


def test_info_json_of_a_resolved_schema():
    spec = load_feature_spec()
    schema = resolve_schema(spec, episode(0))
    info = info_json(schema, spec, episodes=3, frames=180, tasks=2)
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (3, 180, 2)
    assert info["codebase_version"] == "v3.0" and info["fps"] == 50 and info["splits"] == {"train": "0:3"}
    assert info["data_path"] == DATA_PATH and info["video_path"] is None  # no camera in the episode
    assert info["chunks_size"] == spec.chunks_size and info["robot_type"] == schema.robot_type
    assert list(info["features"]) == list(schema.info_features())


def test_episodes_schema_has_stats_per_column_and_per_video_channel():
    schema = episodes_schema(["x"], ("q01", "q99"), ["observation.images.head"])
    assert schema.field("stats/x/count").type == pa.list_(pa.int64())
    assert schema.field("stats/x/q99").type == pa.list_(pa.float64())
    assert schema.field("stats/observation.images.head/mean").type == pa.list_(pa.list_(pa.list_(pa.float64())))
    assert schema.field("videos/observation.images.head/from_timestamp").type == pa.float64()
    assert schema.names[:3] == ["episode_index", "tasks", "length"]
    assert schema.names[-2:] == ["meta/episodes/chunk_index", "meta/episodes/file_index"]


def test_tasks_parquet_and_json_files(tmp_path):
    reported = []
    write_tasks(tmp_path, {"walk": 0, "wave": 1}, reported.append)
    tasks = pd.read_parquet(tmp_path / TASKS_PATH)
    assert tasks.index.name == "task" and tasks["task_index"].to_dict() == {"walk": 0, "wave": 1}
    assert reported == [tmp_path / TASKS_PATH]
    assert json.loads(json_bytes({"a": "é"})) == {"a": "é"} and json_bytes({"a": 1}).endswith(b"\n")


def test_uwbc_spec_meta_describes_the_slot_table():
    spec = default_spec()
    meta = uwbc_spec_meta(spec)
    assert meta["spec_hash"] == spec.content_hash and len(meta["slot_units"]) == spec.dim
    assert [f["name"] for f in meta["fields"]] == [f.name for f in spec.fields]
    assert meta["residuals"][0]["slot"] == spec.residuals[0].slot
