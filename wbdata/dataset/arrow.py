"""Arrow and parquet helpers of the LeRobot v3.0 files: the data files' Arrow schema, numpy <-> Arrow columns, and
the parquet writer that rolls over to the next ``chunk-CCC/file-FFF`` file by size as lerobot does."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from wbdata.dataset.metadata import FileCallback

if TYPE_CHECKING:
    from wbdata.dataset.columns import DatasetSchema

PARQUET_COMPRESSION = "snappy"


def arrow_type(dtype: str) -> pa.DataType:
    return {"float32": pa.float32(), "bool": pa.bool_(), "int64": pa.int64()}[dtype]


def arrow_schema(schema: DatasetSchema) -> pa.Schema:
    """The data files' Arrow schema: fixed-size lists for vectors, scalars for shape [1] (what ``datasets`` writes
    for LeRobot's ``Sequence(length=k)`` / ``Value``), with the ``huggingface`` features metadata lerobot writes."""
    fields, hf = [], {}
    for key, ft in schema.info_features().items():
        if ft["dtype"] == "video":  # in videos/<key>/*.mp4, not in the data files (as lerobot writes them)
            continue
        typ = arrow_type(ft["dtype"])
        if ft["shape"] == [1]:
            fields.append(pa.field(key, typ))
            hf[key] = {"dtype": ft["dtype"], "_type": "Value"}
        else:
            fields.append(pa.field(key, pa.list_(typ, ft["shape"][0])))
            hf[key] = {"feature": {"dtype": ft["dtype"], "_type": "Value"}, "length": ft["shape"][0], "_type": "List"}
    return pa.schema(fields, metadata={"huggingface": json.dumps({"info": {"features": hf}})})


def arrow_column(values: np.ndarray, typ: pa.DataType) -> pa.Array:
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
    bounds the parquet footer the writer keeps in memory (pyarrow holds every row group's column-chunk metadata
    until the file closes, and builds the whole footer again to write it: measured ~3 KB per data row group and
    ~30 KB per episodes row group of 289 columns, serialised), so memory does not grow with the number of episodes
    (lerobot caps by size only). ``statistics``: the columns whose min/max go into the footer (None: every column).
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
        statistics: Sequence[str] | None = None,
    ):
        self.root, self.template, self.schema = root, template, schema
        self.statistics: bool | list[str] = True if statistics is None else list(statistics)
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
                self._sink,
                self.schema,
                compression=PARQUET_COMPRESSION,
                use_dictionary=self.dictionary_columns,
                write_statistics=self.statistics,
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
