"""Atomic file writes and pickle-free npz storage.

Every artifact is written to a temporary name in the destination directory and renamed into place with
``os.replace`` (atomic on POSIX), so a crash leaves either the previous file or the complete new one.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

META_KEY = "__meta_json__"


@contextlib.contextmanager
def atomic_path(final_path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``final_path``; on success fsync and rename it into place.

    On an exception the temporary file is removed and ``final_path`` is untouched.
    """
    final_path = Path(final_path)
    final_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final_path.name}.", suffix=".tmp", dir=final_path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final_path)
        _fsync_dir(final_path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def _fsync_dir(directory: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_bytes(final_path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``final_path`` atomically."""
    with atomic_path(final_path) as tmp:
        tmp.write_bytes(data)


def save_npz_atomic(final_path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write arrays plus a JSON metadata record as an uncompressed npz, atomically.

    Arrays must not be object arrays (so the file loads with ``allow_pickle=False``).
    """
    for key, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"array '{key}' has dtype object; refusing to write a pickled npz")
    buffer = io.BytesIO()
    payload = dict(arrays)
    payload[META_KEY] = np.array(json.dumps(meta, sort_keys=True))
    np.savez(buffer, **payload)
    atomic_write_bytes(final_path, buffer.getvalue())


def _npz_source(source: str | Path | bytes) -> Any:
    """What ``np.load`` reads: a path, or the file's bytes (parsed from memory: see :func:`read_hashed`)."""
    return io.BytesIO(source) if isinstance(source, (bytes, bytearray, memoryview)) else source


def load_npz_safe(source: str | Path | bytes) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load an npz written by :func:`save_npz_atomic` (a path, or the file's bytes) without ever unpickling.

    A member that declares more data than can be allocated raises ValueError naming the member (not MemoryError).
    """
    with np.load(_npz_source(source), allow_pickle=False) as data:
        arrays = {}
        for key in data.files:
            if key == META_KEY:
                continue
            try:
                arrays[key] = data[key]
            except MemoryError:
                raise ValueError(f"member '{key}' declares more data than can be decoded in memory") from None
        meta = json.loads(str(data[META_KEY])) if META_KEY in data.files else {}
    return arrays, meta


def load_npz_meta(source: str | Path | bytes) -> dict[str, Any]:
    """Only the JSON metadata record of an npz written by :func:`save_npz_atomic` ({} without one); no other
    member is decoded."""
    with np.load(_npz_source(source), allow_pickle=False) as data:
        return json.loads(str(data[META_KEY])) if META_KEY in data.files else {}


def read_hashed(path: str | Path) -> tuple[bytes, str]:
    """The bytes of ``path``, read once, and their hex SHA-256: parse these bytes (not the file again) so that the
    digest recorded in lineage describes exactly what was used."""
    data = Path(path).read_bytes()
    return data, hashlib.sha256(data).hexdigest()


def sha256_file(path: str | Path, chunk_bytes: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's content, streamed."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(chunk_bytes):
            digest.update(chunk)
    return digest.hexdigest()
