"""Input size guards: what a capture file may declare before anything of that size is allocated.

The numbers are data (``limits:`` of ``schemas/capture/ingest.yaml``, loaded by ``wbdata.capture.config``); the
readers call these checks on declared sizes (lines, joints, hierarchy depth, npz array shapes, sample rates) so that
a small file cannot make a reader allocate gigabytes, and a number outside what a capture can be is a one-line
CaptureError naming the field.
"""

from __future__ import annotations

import math
import os
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from wbdata.capture.config import input_limits
from wbdata.errors import CaptureError


def check_count(path: str | Path, count: int, limit_name: str, what: str, field: str | None = None) -> None:
    """CaptureError when ``count`` (lines, joints, depth, frames) exceeds ``limits.<limit_name>``."""
    limit = getattr(input_limits(), limit_name)
    if count > limit:
        raise CaptureError(
            path,
            f"{what}: {count} exceeds the limit of {limit} (limits.{limit_name} of schemas/capture/ingest.yaml)",
            field=field,
        )


def check_fps(path: str | Path, fps: float, field: str, frame: int | None = None) -> float:
    """``fps`` (Hz) when it is a finite rate within [min_fps, max_fps]; CaptureError naming ``field`` otherwise."""
    lim = input_limits()
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and lim.min_fps <= fps <= lim.max_fps):
        raise CaptureError(
            path,
            f"sample rate {fps!r} Hz is outside [{lim.min_fps:g}, {lim.max_fps:g}] Hz "
            "(limits.min_fps/max_fps of schemas/capture/ingest.yaml)",
            frame=frame,
            field=field,
        )
    return float(fps)


def check_positions(
    path: str | Path,
    pos_m: np.ndarray,
    field_of: Callable[[int], str],
    frame_of: Callable[[int], int] | None = None,
    where: Callable[[int], str] | None = None,
) -> None:
    """CaptureError when a coordinate of ``pos_m`` (F, N, >=3) or (F, >=3) m is beyond ``limits.max_abs_position_m``
    (finite values only: non-finite ones are the readers' own check). Names the first offending frame
    (``frame_of(k)``, default k) and field (``field_of(n)``: n is the entry of an (F, N, 3) array, the coordinate
    column of an (F, 3) one); ``where(k)`` prefixes the reason (e.g. the line)."""
    limit = input_limits().max_abs_position_m
    xyz = np.asarray(pos_m)[..., :3]
    with np.errstate(invalid="ignore"):
        over = np.isfinite(xyz) & (np.abs(xyz) > limit)
    if not over.any():
        return
    index = tuple(int(i) for i in np.argwhere(over)[0])
    k, n = index[0], index[1]  # frame; entry (F, N, 3) or coordinate column (F, 3)
    prefix = f"{where(k)}: " if where is not None else ""
    raise CaptureError(
        path,
        f"{prefix}position {xyz[index]:.4g} m is beyond {limit:g} m (limits.max_abs_position_m "
        "of schemas/capture/ingest.yaml): an overflowing or garbage value",
        frame=frame_of(k) if frame_of is not None else k,
        field=field_of(n),
    )


def npz_declared_bytes(path: str | Path) -> dict[str, int]:
    """Decoded size in bytes (shape x itemsize, from each ``.npy`` header; nothing is decompressed beyond the
    header) of every array member of the npz at ``path``, by member name without ``.npy``.

    Object members count their zip-declared size (they are pickles; body_model/safe_npz decide whether to read them).
    CaptureError naming the member when a header cannot be read.
    """
    path = Path(path)
    out: dict[str, int] = {}
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise CaptureError(path, f"not a readable npz (zip) file: {exc}") from None
    with zf:
        for info in zf.infolist():
            if not info.filename.endswith(".npy"):
                continue
            key = info.filename[: -len(".npy")]
            try:
                with zf.open(info) as fp:
                    version = np.lib.format.read_magic(fp)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(fp)
                    elif version in ((2, 0), (3, 0)):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(fp)
                    else:
                        raise ValueError(f"unsupported .npy format version {version}")
            except Exception as exc:  # noqa: BLE001 - a garbled header fails in many ways (zlib, EOF, syntax)
                raise CaptureError(
                    path, f"cannot read the array header ({type(exc).__name__}: {exc})", field=key
                ) from None
            if dtype.hasobject:
                out[key] = int(info.file_size)
            else:
                out[key] = math.prod(int(s) for s in shape) * int(dtype.itemsize)
    return out


def check_npz_sizes(path: str | Path) -> dict[str, int]:
    """Refuse an npz whose arrays declare more than ``max_declared_array_bytes`` in all, or (above
    ``npz_ratio_floor_bytes``) more than ``max_npz_expansion_ratio`` times the file's size. Returns the sizes."""
    lim = input_limits()
    sizes = npz_declared_bytes(path)
    total = sum(sizes.values())
    biggest = max(sizes, key=sizes.__getitem__) if sizes else None
    if total > lim.max_declared_array_bytes:
        raise CaptureError(
            path,
            f"the arrays declare {total} bytes in all ({biggest}: {sizes[biggest]}), more than "
            f"limits.max_declared_array_bytes {lim.max_declared_array_bytes}",
            field=biggest,
        )
    stored = max(1, os.path.getsize(path))
    if total > lim.npz_ratio_floor_bytes and total / stored > lim.max_npz_expansion_ratio:
        raise CaptureError(
            path,
            f"the arrays declare {total} bytes from a {stored}-byte file ({total / stored:.0f}x, "
            f"more than limits.max_npz_expansion_ratio {lim.max_npz_expansion_ratio:g})",
            field=biggest,
        )
    return sizes
