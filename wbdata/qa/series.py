"""Time series as Rerun Scalars, sent column-wise (one ``send_columns`` per entity, not one ``log`` per frame)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr

from wbdata.qa.errors import QaError
from wbdata.qa.timeline import TimeIndex


def send_scalars(
    rec: rr.RecordingStream,
    entity: str,
    index: TimeIndex,
    values: np.ndarray,
    names: Sequence[str],
    rows: np.ndarray | None = None,
) -> int:
    """Send (T, C) ``values`` as C named series of one entity; returns the number of rows sent.

    Args:
        index: the T sample times.
        values: (T, C) or (T,) numbers.
        names: C series names (static ``SeriesLines``: the legend of the plot).
        rows: (T,) bool, the samples to send (others leave a gap); None sends all. Nothing is sent when no row
            remains.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[0] != len(index):
        raise QaError(f"{entity}: expected ({len(index)}, C) values, got {values.shape}")
    if values.shape[1] != len(names):
        raise QaError(f"{entity}: {values.shape[1]} columns but {len(names)} series names")
    if rows is not None:
        rows = np.asarray(rows, bool)
        index, values = index.subset(rows), values[rows]
    if len(index) == 0:
        return 0
    rec.log(entity, rr.SeriesLines(names=list(names)), static=True)
    columns = rr.Scalars.columns(scalars=values.ravel()).partition(np.full(len(index), values.shape[1]))
    rec.send_columns(entity, indexes=index.columns(), columns=columns)
    return len(index)
