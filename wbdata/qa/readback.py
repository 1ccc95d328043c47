"""Read a QA recording back with Rerun's own reader (``rerun.chunk.RrdReader``): what it holds, and when.

For checks (tests, the CLI summary) and for tools that want the numbers a recording shows without a viewer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from wbdata.qa.errors import QaError


@dataclass(frozen=True)
class RecordingIndex:
    """The contents of an .rrd file.

    Attributes:
        application_id: the recording's application id.
        entity_paths: every entity path with data (``/robot/links``, ...).
        time_range_ns: timeline -> (first, last) time over all temporal data (duration timelines in ns, sequence
            timelines as frame indices).
        entity_time_range: entity path -> timeline -> (first, last) for that entity's temporal data.
        has_blueprint: True when the file carries a blueprint (the default layout).
    """

    application_id: str
    entity_paths: frozenset[str]
    time_range_ns: dict[str, tuple[int, int]]
    entity_time_range: dict[str, dict[str, tuple[int, int]]] = field(default_factory=dict)
    has_blueprint: bool = False


def _as_int64(column: pa.Array) -> np.ndarray:
    if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
        column = column.cast(pa.int64())
    return np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.int64)


def _reader(path: str | Path) -> rr.chunk.RrdReader:
    path = Path(path)
    if not path.is_file():
        raise QaError(f"{path}: no such recording")
    try:
        return rr.chunk.RrdReader(path)
    except (RuntimeError, ValueError, OSError) as exc:  # the bindings raise RuntimeError for a file that is not an RRD
        raise QaError(f"{path}: cannot read as a Rerun recording: {exc}") from None


def read_recording_index(path: str | Path) -> RecordingIndex:
    """Entities, time ranges and blueprint presence of an .rrd file.

    Raises:
        QaError: the file is missing or not a Rerun recording.
    """
    reader = _reader(path)
    recordings = reader.recordings()
    if not recordings:
        raise QaError(f"{path}: no recording in the file")
    entity_paths: set[str] = set()
    per_entity: dict[str, dict[str, tuple[int, int]]] = {}
    for chunk in reader.stream():
        entity_paths.add(chunk.entity_path)
        if chunk.is_static or chunk.is_empty:
            continue
        batch = chunk.to_record_batch()
        ranges = per_entity.setdefault(chunk.entity_path, {})
        for timeline in chunk.timeline_names:
            times = _as_int64(batch.column(timeline))
            lo, hi = int(times.min()), int(times.max())
            old = ranges.get(timeline)
            ranges[timeline] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))
    overall: dict[str, tuple[int, int]] = {}
    for ranges in per_entity.values():
        for timeline, (lo, hi) in ranges.items():
            old = overall.get(timeline)
            overall[timeline] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))
    return RecordingIndex(
        application_id=recordings[0].application_id,
        entity_paths=frozenset(entity_paths),
        time_range_ns=overall,
        entity_time_range=per_entity,
        has_blueprint=bool(reader.blueprints()),
    )


def entity_rows(path: str | Path, entity_path: str, *, static: bool = False) -> list[dict[str, Any]]:
    """The rows of one entity (``robot/links`` or ``/robot/links``): its temporal rows (sorted by the first
    timeline), or its static rows.

    Each row maps the timelines (int64: ns for durations) and the components present in its chunk
    (``Points3D:positions``, ``Transform3D:quaternion``, ...) to one Python value (a component value is its batch,
    e.g. a list of points).
    """
    entity_path = "/" + entity_path.lstrip("/")
    rows: list[dict[str, Any]] = []
    timelines: list[str] = []
    for chunk in _reader(path).stream():
        if chunk.entity_path != entity_path or chunk.is_static != static or chunk.is_empty:
            continue
        timelines = timelines or list(chunk.timeline_names)
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if not n.startswith("rerun.controls.")]
        columns = {
            n: (_as_int64(batch.column(n)).tolist() if n in chunk.timeline_names else batch.column(n).to_pylist())
            for n in names
        }
        rows += [{n: columns[n][i] for n in names} for i in range(batch.num_rows)]
    if timelines and not static:
        rows.sort(key=lambda row: row.get(timelines[0], 0))
    return rows


@dataclass(frozen=True)
class BlueprintView:
    """One view of a recording's blueprint: its class (``3D``, ``TimeSeries``, ``TextDocument``, ...), its title and
    its content queries (entity path expressions)."""

    kind: str
    name: str
    contents: tuple[str, ...]


def blueprint_views(path: str | Path) -> list[BlueprintView]:
    """The views of the (first) blueprint in an .rrd file, in file order; [] when it has none."""
    reader = _reader(path)
    blueprints = reader.blueprints()
    if not blueprints:
        return []
    views: dict[str, dict[str, Any]] = {}
    for chunk in reader.stream(store=blueprints[0]):
        batch = chunk.to_record_batch()
        names = set(batch.schema.names)
        entity = chunk.entity_path
        if "ViewBlueprint:class_identifier" in names:
            view = views.setdefault(entity, {})
            view["kind"] = batch.column("ViewBlueprint:class_identifier").to_pylist()[-1][0]
            if "ViewBlueprint:display_name" in names:
                view["name"] = batch.column("ViewBlueprint:display_name").to_pylist()[-1][0]
        elif "ViewContents:query" in names and entity.endswith("/ViewContents"):
            views.setdefault(entity[: -len("/ViewContents")], {})["contents"] = tuple(
                batch.column("ViewContents:query").to_pylist()[-1]
            )
    return [BlueprintView(v.get("kind", ""), v.get("name", ""), v.get("contents", ())) for v in views.values()]
