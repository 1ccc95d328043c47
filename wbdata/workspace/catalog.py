"""The SQLite catalog of a workspace: raw files by content hash, captures and their segments, artifacts, rejections.

One writer at a time (the orchestrating process); workers never touch the catalog. Every update that belongs
together runs in one transaction, so a killed process leaves the catalog at the last committed state.
"""

from __future__ import annotations

import dataclasses
import json
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbdata.errors import AmbiguousCaptureIdError, WorkspaceError

SCHEMA_VERSION = 1
#: Columns added to a table after its first release (table -> name -> DDL), added to an older catalog when it opens.
#: ``segments.sha256`` / ``source_json`` and ``segment_artifacts.sha256`` are NULL in rows written before them
#: (readers then fall back to the file itself).
COLUMNS_ADDED = {
    "captures": {
        "tags_json": "TEXT NOT NULL DEFAULT '[]'",
        "instruction_source": "TEXT NOT NULL DEFAULT ''",
    },
    "segments": {"sha256": "TEXT", "source_json": "TEXT"},
    "segment_artifacts": {"sha256": "TEXT"},
}
#: The keys of a motion's ``source`` the catalog keeps per segment: what chooses its retarget config
#: (wbdata/retarget/config/loading.py ``config_for_source``), so planning needs no segment file.
SEGMENT_SOURCE_KEYS = ("format", "skeleton")

_DDL = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS raw_files (
    sha256 TEXT PRIMARY KEY,
    size_bytes INTEGER NOT NULL,
    first_path TEXT NOT NULL,
    first_seen REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS raw_paths (
    path TEXT NOT NULL,
    sha256 TEXT NOT NULL REFERENCES raw_files(sha256),
    seen REAL NOT NULL,
    PRIMARY KEY (path, sha256)
);
CREATE TABLE IF NOT EXISTS artifacts (
    key TEXT PRIMARY KEY,
    stage TEXT NOT NULL,
    stage_version INTEGER NOT NULL,
    relpath TEXT NOT NULL,
    inputs_json TEXT NOT NULL,
    config_json TEXT NOT NULL,
    summary_json TEXT NOT NULL,
    created REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS captures (
    capture_id TEXT PRIMARY KEY,
    raw_sha256 TEXT NOT NULL UNIQUE REFERENCES raw_files(sha256),
    path TEXT NOT NULL,
    format TEXT NOT NULL,
    kind TEXT NOT NULL,
    artifact_key TEXT NOT NULL REFERENCES artifacts(key),
    frames INTEGER NOT NULL,
    fps REAL NOT NULL,
    duration_s REAL NOT NULL,
    num_segments INTEGER NOT NULL,
    instruction TEXT NOT NULL DEFAULT '',
    updated REAL NOT NULL,
    tags_json TEXT NOT NULL DEFAULT '[]',
    instruction_source TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS segments (
    capture_id TEXT NOT NULL REFERENCES captures(capture_id),
    segment_index INTEGER NOT NULL,
    relpath TEXT NOT NULL,
    frames INTEGER NOT NULL,
    fps REAL NOT NULL,
    duration_s REAL NOT NULL,
    valid_fraction REAL NOT NULL,
    sha256 TEXT,
    source_json TEXT,
    PRIMARY KEY (capture_id, segment_index)
);
CREATE TABLE IF NOT EXISTS segment_artifacts (
    capture_id TEXT NOT NULL REFERENCES captures(capture_id),
    segment_index INTEGER NOT NULL,
    stage TEXT NOT NULL,
    artifact_key TEXT NOT NULL REFERENCES artifacts(key),
    relpath TEXT NOT NULL,
    updated REAL NOT NULL,
    sha256 TEXT,
    PRIMARY KEY (capture_id, segment_index, stage)
);
CREATE TABLE IF NOT EXISTS rejections (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    sha256 TEXT,
    path TEXT NOT NULL,
    format TEXT,
    reason TEXT NOT NULL,
    frame INTEGER,
    field TEXT,
    at REAL NOT NULL
);
"""


@dataclass(frozen=True)
class CaptureRow:
    """One accepted capture (a raw file) as the catalog records it.

    ``instruction`` (language instruction, "" = none), ``tags`` (task tags) and ``instruction_source`` (sidecar /
    manifest line / --instruction) are its annotation (wbdata/capture/instructions.py); they are not part of the
    ingest artifact. ``duration_s`` in s, ``fps`` in Hz, ``updated`` a Unix time (s).
    """

    capture_id: str
    raw_sha256: str
    path: str
    format: str
    kind: str
    artifact_key: str
    frames: int
    fps: float
    duration_s: float
    num_segments: int
    instruction: str
    updated: float
    tags: tuple[str, ...] = ()
    instruction_source: str = ""

    @classmethod
    def from_sql(cls, row: sqlite3.Row) -> CaptureRow:
        data = dict(row)
        data["tags"] = tuple(json.loads(data.pop("tags_json") or "[]"))
        return cls(**data)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (``tags`` as a list)."""
        return {**dataclasses.asdict(self), "tags": list(self.tags)}


@dataclass(frozen=True)
class SegmentRow:
    """One segment of a capture: its ingested motion file (workspace-relative ``relpath``) and its figures.

    ``sha256`` (of the file as ingest wrote it) and ``source`` (its motion's ``source`` restricted to
    :data:`SEGMENT_SOURCE_KEYS`) are None in rows recorded before the catalog kept them."""

    capture_id: str
    segment_index: int
    relpath: str
    frames: int
    fps: float
    duration_s: float
    valid_fraction: float
    sha256: str | None = None
    source: dict[str, Any] | None = None

    @classmethod
    def from_sql(cls, row: sqlite3.Row) -> SegmentRow:
        data = dict(row)
        source = data.pop("source_json", None)
        return cls(**data, source=json.loads(source) if source is not None else None)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def segment_source(source: dict[str, Any]) -> dict[str, Any]:
    """What the catalog keeps of a motion's ``source`` (the keys of :data:`SEGMENT_SOURCE_KEYS` it has)."""
    return {key: source[key] for key in SEGMENT_SOURCE_KEYS if key in source}


@dataclass(frozen=True)
class ArtifactRow:
    """One artifact of a stage: its directory (``relpath``), its input ids, and the stage config and summary
    (parsed JSON; treat them as read-only). ``created`` a Unix time (s)."""

    key: str
    stage: str
    stage_version: int
    relpath: str
    inputs: tuple[str, ...]
    config: dict[str, Any]
    summary: dict[str, Any]
    created: float

    @classmethod
    def from_sql(cls, row: sqlite3.Row) -> ArtifactRow:
        data = dict(row)
        return cls(
            key=data["key"],
            stage=data["stage"],
            stage_version=data["stage_version"],
            relpath=data["relpath"],
            inputs=tuple(json.loads(data["inputs_json"])),
            config=json.loads(data["config_json"]),
            summary=json.loads(data["summary_json"]),
            created=data["created"],
        )


@dataclass(frozen=True)
class SegmentArtifactRow:
    """The current output of ``stage`` for one segment: the artifact ``artifact_key`` and its main file (``sha256``
    of that file when the stage reported it, else None)."""

    capture_id: str
    segment_index: int
    stage: str
    artifact_key: str
    relpath: str
    updated: float
    sha256: str | None = None


@dataclass(frozen=True)
class RejectionRow:
    """A rejected input file: why, and where in it (``frame``, ``field``) when known. ``at`` a Unix time (s)."""

    id: int
    sha256: str | None
    path: str
    format: str | None
    reason: str
    frame: int | None
    field: str | None
    at: float

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class Catalog:
    """Access to ``<workspace>/catalog.sqlite``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self._open()
        except sqlite3.DatabaseError as exc:  # not a database, corrupt, or an incompatible schema
            raise WorkspaceError(
                f"{self.path}: not a readable wbdata catalog ({exc}); restore it from a backup or start a new workspace"
            ) from None

    def _open(self) -> None:
        self._conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        self._conn.row_factory = sqlite3.Row
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        self._conn.execute("PRAGMA foreign_keys=ON")
        self._conn.executescript(_DDL)
        for table, columns in COLUMNS_ADDED.items():
            have = {r["name"] for r in self._conn.execute(f"PRAGMA table_info({table})").fetchall()}
            for name, ddl in columns.items():
                if name not in have:
                    self._conn.execute(f"ALTER TABLE {table} ADD COLUMN {name} {ddl}")
        self._conn.execute(
            "INSERT OR IGNORE INTO meta(key, value) VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),)
        )

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> Catalog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Cursor]:
        """BEGIN IMMEDIATE ... COMMIT, rolled back on any exception."""
        cur = self._conn.cursor()
        cur.execute("BEGIN IMMEDIATE")
        try:
            yield cur
        except BaseException:
            cur.execute("ROLLBACK")
            raise
        else:
            cur.execute("COMMIT")

    # ---- raw files ----------------------------------------------------------------------------------------
    def capture_for_raw(self, sha256: str) -> CaptureRow | None:
        row = self._conn.execute("SELECT * FROM captures WHERE raw_sha256 = ?", (sha256,)).fetchone()
        return CaptureRow.from_sql(row) if row else None

    def has_artifact(self, key: str) -> bool:
        return self._conn.execute("SELECT 1 FROM artifacts WHERE key = ?", (key,)).fetchone() is not None

    def artifact(self, key: str) -> ArtifactRow | None:
        row = self._conn.execute("SELECT * FROM artifacts WHERE key = ?", (key,)).fetchone()
        return ArtifactRow.from_sql(row) if row else None

    def artifacts(self, stage: str) -> list[ArtifactRow]:
        """Every artifact of ``stage``, oldest first."""
        rows = self._conn.execute("SELECT * FROM artifacts WHERE stage = ? ORDER BY created, key", (stage,)).fetchall()
        return [ArtifactRow.from_sql(r) for r in rows]

    def record_path(self, cur: sqlite3.Cursor, sha256: str, size_bytes: int, path: str) -> None:
        now = time.time()
        cur.execute(
            "INSERT OR IGNORE INTO raw_files(sha256, size_bytes, first_path, first_seen) VALUES (?, ?, ?, ?)",
            (sha256, size_bytes, path, now),
        )
        cur.execute("INSERT OR IGNORE INTO raw_paths(path, sha256, seen) VALUES (?, ?, ?)", (path, sha256, now))

    def record_artifact(
        self,
        cur: sqlite3.Cursor,
        key: str,
        stage: str,
        stage_version: int,
        relpath: str,
        inputs: list[str],
        config: dict[str, Any],
        summary: dict[str, Any],
    ) -> None:
        cur.execute(
            "INSERT OR IGNORE INTO artifacts(key, stage, stage_version, relpath, inputs_json, config_json, summary_json,"
            " created) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (
                key,
                stage,
                stage_version,
                relpath,
                json.dumps(inputs),
                json.dumps(config, sort_keys=True),
                json.dumps(summary, sort_keys=True),
                time.time(),
            ),
        )

    def upsert_capture(self, cur: sqlite3.Cursor, row: CaptureRow, segments: list[dict[str, Any]]) -> None:
        cur.execute("DELETE FROM segments WHERE capture_id = ?", (row.capture_id,))
        cur.execute(
            "INSERT INTO captures(capture_id, raw_sha256, path, format, kind, artifact_key, frames, fps, duration_s,"
            " num_segments, instruction, updated, tags_json, instruction_source) VALUES (:capture_id, :raw_sha256,"
            " :path, :format, :kind, :artifact_key, :frames, :fps, :duration_s, :num_segments, :instruction,"
            " :updated, :tags_json, :instruction_source)"
            " ON CONFLICT(capture_id) DO UPDATE SET path=excluded.path, format=excluded.format, kind=excluded.kind,"
            " artifact_key=excluded.artifact_key, frames=excluded.frames, fps=excluded.fps,"
            " duration_s=excluded.duration_s, num_segments=excluded.num_segments, instruction=excluded.instruction,"
            " updated=excluded.updated, tags_json=excluded.tags_json, instruction_source=excluded.instruction_source",
            {**dataclasses.asdict(row), "tags_json": json.dumps(list(row.tags))},
        )
        for seg in segments:
            source = seg.get("source")
            cur.execute(
                "INSERT INTO segments(capture_id, segment_index, relpath, frames, fps, duration_s, valid_fraction,"
                " sha256, source_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    row.capture_id,
                    seg["segment_index"],
                    seg["relpath"],
                    seg["frames"],
                    seg["fps"],
                    seg["duration_s"],
                    seg["valid_fraction"],
                    seg.get("sha256"),
                    json.dumps(segment_source(source), sort_keys=True) if source is not None else None,
                ),
            )

    def set_segment_file_facts(
        self, cur: sqlite3.Cursor, capture_id: str, segment_index: int, sha256: str, source: dict[str, Any]
    ) -> None:
        """Record a segment's file sha256 and source (for a row written before the catalog kept them)."""
        cur.execute(
            "UPDATE segments SET sha256 = ?, source_json = ? WHERE capture_id = ? AND segment_index = ?",
            (sha256, json.dumps(segment_source(source), sort_keys=True), capture_id, segment_index),
        )

    def set_annotation(
        self, cur: sqlite3.Cursor, capture_id: str, instruction: str, tags: list[str] | tuple[str, ...], source: str
    ) -> None:
        """Record a capture's instruction, task tags and where they came from (its artifacts are unchanged)."""
        cur.execute(
            "UPDATE captures SET instruction = ?, tags_json = ?, instruction_source = ?, updated = ?"
            " WHERE capture_id = ?",
            (instruction, json.dumps(list(tags)), source, time.time(), capture_id),
        )

    def set_segment_artifact(
        self,
        cur: sqlite3.Cursor,
        capture_id: str,
        segment_index: int,
        stage: str,
        key: str,
        relpath: str,
        sha256: str | None = None,
    ) -> None:
        """Make ``key`` the current output of ``stage`` for one segment (e.g. its retarget, its labels).

        ``relpath`` is the workspace-relative path of the artifact's main file, ``sha256`` that file's (None: not
        known)."""
        cur.execute(
            "INSERT INTO segment_artifacts(capture_id, segment_index, stage, artifact_key, relpath, updated, sha256)"
            " VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT(capture_id, segment_index, stage) DO UPDATE SET"
            " artifact_key=excluded.artifact_key, relpath=excluded.relpath, updated=excluded.updated,"
            " sha256=excluded.sha256",
            (capture_id, segment_index, stage, key, relpath, time.time(), sha256),
        )

    def segment_artifact(self, capture_id: str, segment_index: int, stage: str) -> SegmentArtifactRow | None:
        """The current ``stage`` output of one segment (artifact_key, relpath), or None."""
        row = self._conn.execute(
            "SELECT * FROM segment_artifacts WHERE capture_id = ? AND segment_index = ? AND stage = ?",
            (capture_id, segment_index, stage),
        ).fetchone()
        return SegmentArtifactRow(**dict(row)) if row else None

    def record_rejection(
        self,
        path: str,
        reason: str,
        *,
        sha256: str | None,
        format_name: str | None,
        frame: int | None,
        field: str | None,
    ) -> None:
        with self.transaction() as cur:
            cur.execute(
                "INSERT INTO rejections(sha256, path, format, reason, frame, field, at) VALUES (?, ?, ?, ?, ?, ?, ?)",
                (sha256, path, format_name, reason, frame, field, time.time()),
            )

    # ---- queries ------------------------------------------------------------------------------------------
    def captures(self) -> list[CaptureRow]:
        rows = self._conn.execute("SELECT * FROM captures ORDER BY updated, capture_id").fetchall()
        return [CaptureRow.from_sql(r) for r in rows]

    def find_capture(self, id_prefix: str) -> CaptureRow | None:
        """The capture whose id starts with ``id_prefix`` (None if none); AmbiguousCaptureIdError when several do."""
        rows = self._conn.execute(
            "SELECT * FROM captures WHERE capture_id LIKE ? ESCAPE '\\'",
            (id_prefix.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%",),
        ).fetchall()
        if len(rows) > 1:
            raise AmbiguousCaptureIdError(
                f"capture id prefix '{id_prefix}' is ambiguous: {len(rows)} captures start "
                f"with it (give more characters)"
            )
        return CaptureRow.from_sql(rows[0]) if rows else None

    def segments(self, capture_id: str) -> list[SegmentRow]:
        """The segments of a capture, in index order."""
        rows = self._conn.execute(
            "SELECT * FROM segments WHERE capture_id = ? ORDER BY segment_index", (capture_id,)
        ).fetchall()
        return [SegmentRow.from_sql(r) for r in rows]

    def count_segments(self, kind: str) -> int:
        """How many segments the captures of ``kind`` (human | robot) have."""
        row = self._conn.execute(
            "SELECT COUNT(*) AS n FROM segments JOIN captures USING (capture_id) WHERE captures.kind = ?", (kind,)
        ).fetchone()
        return int(row["n"])

    def segment(self, capture_id: str, segment_index: int) -> SegmentRow | None:
        """One segment of a capture, or None."""
        row = self._conn.execute(
            "SELECT * FROM segments WHERE capture_id = ? AND segment_index = ?", (capture_id, segment_index)
        ).fetchone()
        return SegmentRow.from_sql(row) if row else None

    def rejections(self) -> list[RejectionRow]:
        return [RejectionRow(**dict(r)) for r in self._conn.execute("SELECT * FROM rejections ORDER BY id").fetchall()]

    def paths_of(self, sha256: str) -> list[str]:
        rows = self._conn.execute("SELECT path FROM raw_paths WHERE sha256 = ? ORDER BY seen", (sha256,)).fetchall()
        return [r["path"] for r in rows]
