"""The ingest stage: one raw capture file -> one artifact holding its HumanMotion / RobotMotion segments.

Orchestration (``ingest_paths``) hashes each file, skips files already ingested with the same key (duplicates),
detects the format, runs the stage on an executor, and records every outcome in the catalog. A rejected file
leaves no artifact and no capture behind, only its rejection record.

A capture's instruction and task tags (sidecar > manifest > ``--instruction``; wbdata/capture/instructions.py) are
catalog metadata, not stage input: they are not in the artifact key, so re-ingesting a file with a new instruction
updates its catalog row (status ``updated``) and keeps its ingest, retarget and label artifacts.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipelines.executor import Executor, LocalExecutor
from pipelines.stage import INPUT_SHA_KEY, Stage, StageResult, StageTask, is_environment_failure, load_hashed
from wbdata import api
from wbdata.capture.config import IngestConfig
from wbdata.capture.instructions import Annotation, resolve_annotation
from wbdata.capture.registry import detect_format, reader_for
from wbdata.errors import CaptureError
from wbdata.io import sha256_file
from wbdata.workspace import Workspace
from wbdata.workspace.catalog import CaptureRow, segment_source

#: 2: the instruction left the stage config and the segment files (catalog metadata since).
INGEST_STAGE_VERSION = 2


def ingest_fn(inputs: dict[str, Path], config: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Stage function: read ``inputs["raw"]`` and write ``segment-NNN.npz`` files into ``out_dir``."""
    ingest_config = IngestConfig.from_mapping(config["ingest"])
    # the sha256 of the bytes parsed (run_task refuses them unless they are the bytes the key was derived from)
    result, raw_sha = load_hashed(
        inputs["raw"], lambda p: api.read_capture(p, ingest_config, format_name=config["format"])
    )
    segments = []
    for index, motion in enumerate(result.segments):
        name = f"segment-{index:03d}.npz"
        motion.save(out_dir / name)
        segments.append(
            {
                "segment_index": index,
                "file": name,
                "frames": motion.num_frames,
                "fps": motion.fps,
                "duration_s": motion.num_frames / motion.fps,
                "valid_fraction": float(motion.frame_valid.mean()),
                # what the later stages plan with, so that planning reads catalog rows, not segment files
                "sha256": sha256_file(out_dir / name),
                "source": segment_source(motion.source),
            }
        )
    return {
        "format": result.format or config["format"],
        "kind": result.kind,
        "segments": segments,
        "repairs": result.repairs,
        INPUT_SHA_KEY: {"raw": raw_sha},
    }


INGEST_STAGE = Stage("ingest", INGEST_STAGE_VERSION, ingest_fn)


@dataclass
class IngestReport:
    """The per-file outcome printed by ``wbdata ingest --json`` (the command-line contract)."""

    path: str
    status: str  # accepted | duplicate | updated (same content, new instruction/tags) | rejected | error (the machine's
    # fault, e.g. a full disk: nothing recorded, the file is not ingested and not rejected)
    capture_id: str | None = None
    frames: int | None = None
    fps: float | None = None
    duration_s: float | None = None
    reason: str | None = None
    format: str | None = None
    segments: int | None = None
    repairs: list[str] = dataclasses.field(default_factory=list)
    frame: int | None = None
    field: str | None = None
    instruction: str | None = None
    tags: list[str] = dataclasses.field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def expand_paths(paths: Iterable[str | Path], suffixes: set[str]) -> list[Path]:
    """Files given directly, plus files with a known suffix found (recursively) under given directories."""
    out: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            out.extend(sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in suffixes))
        else:
            out.append(path)
    return out


def _capture_id(raw_sha256: str) -> str:
    return raw_sha256[:16]


def _task_config(ingest_config: IngestConfig, format_name: str, reader_version: int) -> dict[str, Any]:
    return {"ingest": ingest_config.as_dict(), "format": format_name, "reader_version": reader_version}


def ingest_paths(
    ws: Workspace,
    paths: Iterable[str | Path],
    config: IngestConfig,
    *,
    format_name: str | None = None,
    jobs: int | None = None,
    instruction: str = "",
    manifest: Mapping[Path, Annotation] | None = None,
    progress: Any = None,
    executor: Executor | None = None,
) -> Iterator[IngestReport]:
    """Ingest files into ``ws``; yield one report per file as each finishes. Never raises for bad input.

    Args:
        instruction: language instruction of captures without a sidecar or manifest entry.
        manifest: :func:`wbdata.capture.instructions.read_manifest` (resolved path -> annotation).
        progress: called after each file with its outcome (done | failed | cached) and frames, e.g. a
            :class:`pipelines.progress.StageProgress`.
        executor: runs the tasks (default: a LocalExecutor of ``jobs`` processes); the catalog is written here.
    """
    from wbdata.capture.registry import readers

    suffixes = {s for r in readers() for s in r.suffixes}
    files = expand_paths(paths, suffixes)
    tick = progress or (lambda outcome, frames=0: None)
    with ws.writer_lock(), ws.catalog() as catalog:
        tasks: list[StageTask] = []
        batch_keys: dict[str, str] = {}
        for path in files:
            report, task = _prepare(ws, catalog, path, config, format_name, instruction, manifest, batch_keys)
            if report is not None:
                tick(_OUTCOMES.get(report.status, "cached"), 0)
                yield report
            else:
                tasks.append(task)
        for result in (executor or LocalExecutor(jobs)).map(tasks):
            report = _record(ws, catalog, result)
            tick(_OUTCOMES.get(report.status, "cached"), report.frames or 0)
            yield report


#: Progress outcome of each report status.
_OUTCOMES = {"accepted": "done", "rejected": "failed", "error": "failed", "duplicate": "cached", "updated": "cached"}


def _reject(
    catalog: Any,
    path: Path,
    reason: str,
    *,
    sha256: str | None = None,
    format_name: str | None = None,
    frame: int | None = None,
    field: str | None = None,
) -> IngestReport:
    catalog.record_rejection(str(path), reason, sha256=sha256, format_name=format_name, frame=frame, field=field)
    return IngestReport(path=str(path), status="rejected", reason=reason, format=format_name, frame=frame, field=field)


def _prepare(
    ws: Workspace,
    catalog: Any,
    path: Path,
    config: IngestConfig,
    format_name: str | None,
    instruction: str,
    manifest: Mapping[Path, Annotation] | None,
    batch_keys: dict[str, str],
) -> tuple[IngestReport | None, StageTask | None]:
    """Hash + detect + duplicate check. Returns (report, None) when the file is settled here, else (None, task).

    ``batch_keys`` maps artifact keys already queued in this batch to their path (a file given twice is a duplicate).
    """
    path = path.absolute()
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(path).decode("utf-8", "backslashreplace")
        return _reject(catalog, Path(shown), "the file name is not valid UTF-8 (rename the file)"), None
    if not path.is_file():
        return _reject(catalog, path, "file not found" if not path.exists() else "not a regular file"), None
    try:
        sha = sha256_file(path)
    except OSError as exc:
        return _reject(catalog, path, f"cannot read file: {exc.strerror or exc}"), None
    try:
        reader = reader_for(format_name) if format_name else detect_format(path)
    except CaptureError as exc:
        return _reject(catalog, path, exc.located_reason(), sha256=sha, frame=exc.frame, field=exc.field), None
    try:
        annotation = resolve_annotation(path, manifest, instruction)
    except CaptureError as exc:  # a bad sidecar rejects its capture (naming the sidecar and the field)
        return _reject(
            catalog, path, f"{exc.path}: {exc.located_reason()}", sha256=sha, format_name=reader.name, field=exc.field
        ), None
    task_config = _task_config(config, reader.name, reader.version)
    key = INGEST_STAGE.artifact_key([sha], task_config)
    if key in batch_keys:
        return IngestReport(
            path=str(path),
            status="duplicate",
            capture_id=_capture_id(sha),
            format=reader.name,
            reason=f"same content as {batch_keys[key]} in this batch",
        ), None
    existing = catalog.capture_for_raw(sha)
    if existing is not None and existing.artifact_key == key:
        changed = annotation is not None and (annotation.instruction, annotation.tags) != (
            existing.instruction,
            existing.tags,
        )
        with catalog.transaction() as cur:
            catalog.record_path(cur, sha, path.stat().st_size, str(path))
            if changed:
                catalog.set_annotation(
                    cur, existing.capture_id, annotation.instruction, annotation.tags, annotation.source
                )
        reason = f"already ingested (same content as {existing.path})"
        if changed:
            reason += f"; instruction was {existing.instruction!r}, now from {annotation.source}"
        current = annotation if changed else Annotation(existing.instruction, existing.tags)
        return IngestReport(
            path=str(path),
            status="updated" if changed else "duplicate",
            capture_id=existing.capture_id,
            frames=existing.frames,
            fps=existing.fps,
            duration_s=existing.duration_s,
            format=existing.format,
            segments=existing.num_segments,
            reason=reason,
            instruction=current.instruction,
            tags=list(current.tags),
        ), None
    task = StageTask(
        stage=INGEST_STAGE,
        key=key,
        inputs={"raw": path},
        config=task_config,
        final_dir=ws.artifact_dir(INGEST_STAGE.name, key),
        staging_root=ws.staging_dir,
        tag={"sha256": sha, "size": path.stat().st_size, "annotation": annotation},
        input_sha256={"raw": sha},
        root=ws.root,
    )
    batch_keys[key] = str(path)
    return None, task


def _record(ws: Workspace, catalog: Any, result: StageResult) -> IngestReport:
    task = result.task
    path = task.inputs["raw"]
    sha = task.tag["sha256"]
    if is_environment_failure(result):  # not the file's fault: nothing recorded, the file is simply not ingested
        return IngestReport(path=str(path), status="error", reason=result.error["reason"], format=task.config["format"])
    if not result.ok:
        err = result.error or {}
        return _reject(
            catalog,
            path,
            err.get("reason") or err.get("message", "unknown error"),
            sha256=sha,
            format_name=task.config["format"],
            frame=err.get("frame"),
            field=err.get("field"),
        )
    summary = result.summary
    segs = summary["segments"]
    rel_dir = ws.relpath(task.final_dir)
    frames = sum(s["frames"] for s in segs)
    duration = sum(s["duration_s"] for s in segs)
    annotation = task.tag.get("annotation")
    if annotation is None:  # no sidecar, manifest entry or --instruction: keep what the catalog has
        existing = catalog.capture_for_raw(sha)
        annotation = (
            Annotation(existing.instruction, existing.tags, existing.instruction_source)
            if existing is not None
            else Annotation("")
        )
    row = CaptureRow(
        capture_id=_capture_id(sha),
        raw_sha256=sha,
        path=str(path),
        format=summary["format"],
        kind=summary["kind"],
        artifact_key=task.key,
        frames=frames,
        fps=segs[0]["fps"],
        duration_s=duration,
        num_segments=len(segs),
        instruction=annotation.instruction,
        updated=time.time(),
        tags=tuple(annotation.tags),
        instruction_source=annotation.source,
    )
    with catalog.transaction() as cur:
        catalog.record_path(cur, sha, task.tag["size"], str(path))
        catalog.record_artifact(
            cur, task.key, INGEST_STAGE.name, INGEST_STAGE.version, rel_dir, [sha], task.config, summary
        )
        catalog.upsert_capture(cur, row, [dict(s, relpath=f"{rel_dir}/{s['file']}") for s in segs])
    return IngestReport(
        path=str(path),
        status="accepted",
        capture_id=row.capture_id,
        frames=frames,
        fps=row.fps,
        duration_s=round(duration, 6),
        format=row.format,
        segments=len(segs),
        repairs=summary.get("repairs", []),
        instruction=row.instruction,
        tags=list(annotation.tags),
    )
