"""Arrow and parquet helpers: the data files' schema, numpy <-> Arrow columns, the rolling parquet writer."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tests.dataset.helpers import episode
from wbdata.dataset.arrow import RollingParquetWriter, arrow_column, arrow_schema, column_to_numpy
from wbdata.dataset.columns import resolve_schema
from wbdata.dataset.feature_spec import load_feature_spec


def test_arrow_schema_is_what_datasets_writes_for_lerobot_features():
    schema = resolve_schema(load_feature_spec(), episode(0))
    arrow = arrow_schema(schema)
    state = schema.feature("observation.state")
    assert arrow.field("observation.state").type == pa.list_(pa.float32(), state.width)
    assert arrow.field("label.gate").type == pa.float32()  # a scalar feature: shape [1] -> Value
    assert arrow.field("label.gate_valid").type == pa.bool_() and arrow.field("index").type == pa.int64()
    hf = json.loads(arrow.metadata[b"huggingface"])["info"]["features"]
    assert hf["label.gate"] == {"dtype": "float32", "_type": "Value"}
    assert hf["observation.state"]["length"] == state.width and hf["observation.state"]["_type"] == "List"
    assert arrow.names[-5:] == ["timestamp", "frame_index", "episode_index", "index", "task_index"]


def test_columns_round_trip_through_arrow():
    vectors = np.arange(12, dtype=np.float32).reshape(4, 3)
    column = arrow_column(vectors, pa.list_(pa.float32(), 3))
    assert column.type.list_size == 3 and column[1].as_py() == [3.0, 4.0, 5.0]
    np.testing.assert_array_equal(column_to_numpy(column), vectors)
    scalars = np.array([1, 2, 3], dtype=np.int64)
    np.testing.assert_array_equal(column_to_numpy(pa.chunked_array([arrow_column(scalars, pa.int64())])), scalars)


def _table(rows: int, start: int = 0) -> pa.Table:
    return pa.table({"x": pa.array(np.arange(start, start + rows), type=pa.int64())})


def test_rolling_writer_rolls_over_by_appends_and_chunks(tmp_path):
    reported = []
    writer = RollingParquetWriter(
        tmp_path, "chunk-{chunk_index:03d}/file-{file_index:03d}.parquet", _table(1).schema,
        max_mb=100, chunks_size=2, max_appends=2, on_file=reported.append,
    )  # fmt: skip
    locations = [writer.append(_table(5, 5 * i)) for i in range(5)]
    assert locations == [(0, 0), (0, 0), (0, 1), (0, 1), (1, 0)]  # 2 row groups per file, 2 files per chunk
    assert writer.location_for(1) == (1, 0)
    writer.close()
    assert writer.files_written == [
        "chunk-000/file-000.parquet",
        "chunk-000/file-001.parquet",
        "chunk-001/file-000.parquet",
    ]
    assert [p.relative_to(tmp_path).as_posix() for p in reported] == writer.files_written
    first = pq.ParquetFile(tmp_path / "chunk-000/file-000.parquet")
    assert first.metadata.num_row_groups == 2 and first.read().column("x").to_pylist() == list(range(10))


def test_rolling_writer_rolls_over_by_size(tmp_path):
    writer = RollingParquetWriter(
        tmp_path, "f-{chunk_index}-{file_index}.parquet", _table(1).schema, max_mb=1, chunks_size=10, max_appends=99
    )
    big = 200_000  # ~1.6 MB of int64 per append, beyond 1 MB with the next one
    assert writer.append(_table(big)) == (0, 0)
    assert writer.append(_table(big)) == (0, 1)
    writer.abort()  # closes without reporting the open file
    assert writer.files_written == ["f-0-0.parquet"]
