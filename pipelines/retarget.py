"""The retarget stage: one ingested HumanMotion segment -> one artifact with its RobotMotion and quality report.

Artifact (``WS/artifacts/retarget/<key[:2]>/<key>/``): ``robot.npz`` (``RobotMotion.save``: root_pos (T, 3) m,
root_quat_wxyz (T, 4), q (T, 29) rad in SDK order, joint_names, fps, frame_valid, hand joints when present) and
``quality.json`` (``QualityReport.as_dict()``) and ``targets.npz`` (the ``RetargetTargets`` the IK tracked: what QA
measures the per-keypoint errors against, so that they never depend on re-resolving the config). The key hashes the input segment's identity (its ingest artifact
key and segment index: the ingest key is itself a content hash of the raw file and the ingest config), the retarget
config's content hash, the robot model hash, the hand model and the stage version, so a re-run is a no-op, an
interrupted run resumes, and a changed config or robot model makes a new artifact beside the old one.

Orchestration (``retarget_workspace``) plans one task per segment of every human capture in the catalog from its
catalog row alone (the segment file's sha256 and source, recorded at ingest: no segment is read in the driver),
lazily as the executor's bounded window takes them, runs them on an executor (processes), records each artifact in
the catalog and yields one report per segment; a task already done is a cache hit. A failing segment is reported
(and recorded nowhere) and the others go on. Its steps (:func:`plan_capture`, :func:`record_result`) are also what
``label-uwbc --retarget`` runs, in one stream with the labels (pipelines/label.py).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipelines.executor import Executor, LocalExecutor
from pipelines.stage import (
    FILE_SHA_KEY,
    INPUT_SHA_KEY,
    Stage,
    StageResult,
    StageTask,
    load_hashed,
    record_segment_artifact,
)
from wbdata.workspace import Workspace

RETARGET_STAGE_VERSION = 4
ROBOT_FILE = "robot.npz"
QUALITY_FILE = "quality.json"
TARGETS_FILE = "targets.npz"
TARGETS_FORMAT = "wbdata.retarget_targets/1"


def save_targets(path: Path, targets: Any) -> None:
    """Write ``targets`` (a RetargetTargets: (T, K, 3) m, (T, K, 4) wxyz, (K,) weights) as a pickle-free npz."""
    from wbdata.io import save_npz_atomic

    arrays = {
        "pos_world_m": targets.pos_world_m,
        "quat_world_wxyz": targets.quat_world_wxyz,
        "pos_weight": targets.pos_weight,
        "ori_weight": targets.ori_weight,
    }
    meta = {
        "format": TARGETS_FORMAT,
        "frame_names": list(targets.frame_names),
        "human_frame_names": list(targets.human_frame_names),
        "fps": float(targets.fps),
    }
    save_npz_atomic(path, arrays, meta)


def load_targets(path: Path) -> Any:
    """The RetargetTargets written by :func:`save_targets` (never unpickles)."""
    from wbdata.errors import WorkspaceError
    from wbdata.io import load_npz_safe
    from wbdata.retarget.targets import RetargetTargets

    arrays, meta = load_npz_safe(path)
    if meta.get("format") != TARGETS_FORMAT:
        raise WorkspaceError(f"{path}: not a retarget targets file (format {meta.get('format')!r})")
    return RetargetTargets(
        frame_names=tuple(meta["frame_names"]),
        pos_world_m=arrays["pos_world_m"],
        quat_world_wxyz=arrays["quat_world_wxyz"],
        pos_weight=arrays["pos_weight"],
        ori_weight=arrays["ori_weight"],
        fps=meta["fps"],
        human_frame_names=tuple(meta["human_frame_names"]),
    )


def retarget_fn(inputs: dict[str, Path], config: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Stage function: retarget ``inputs["human"]`` (a HumanMotion npz) and write the artifact into ``out_dir``.

    ``config``: ``retarget_config`` (a packaged config name, or a file path) and ``retarget_config_sha256`` (the
    content the key was planned with; a file that changed since is refused), ``robot_model_hash``, ``hand_model``
    (name or None).
    """
    from wbdata import api
    from wbdata.errors import SchemaError
    from wbdata.io import atomic_write_bytes, sha256_file
    from wbdata.motion import HumanMotion
    from wbdata.retarget.config import load_config
    from wbdata.robot.description import g1, model_hash

    retarget_config = load_config(config["retarget_config"])
    if retarget_config.sha256 != config["retarget_config_sha256"]:
        raise SchemaError(
            retarget_config.path,
            "<content>",
            "the config changed after the retarget was planned; run the command again",
        )
    if model_hash(g1()) != config["robot_model_hash"]:
        raise SchemaError(g1().path, "<content>", "the robot model changed after the retarget was planned")
    human, human_sha = load_hashed(inputs["human"], HumanMotion.load)  # the sha256 of the bytes retargeted
    result = api.retarget(human, retarget_config, hand_model=config.get("hand_model"))
    robot, report = result.motion, result.report
    robot.save(out_dir / ROBOT_FILE)
    robot_sha = sha256_file(out_dir / ROBOT_FILE)
    quality = report.as_dict()
    atomic_write_bytes(out_dir / QUALITY_FILE, json.dumps(quality, indent=1, sort_keys=True).encode())
    save_targets(out_dir / TARGETS_FILE, result.targets)
    return {
        "file": ROBOT_FILE,
        "quality_file": QUALITY_FILE,
        "targets_file": TARGETS_FILE,
        "frames": robot.num_frames,
        "fps": robot.fps,
        "verdict": report.verdict,
        "reasons": report.reasons,
        "config": retarget_config.name,
        "solve_seconds": report.solve_seconds,
        "frames_per_second": report.frames_per_second,
        INPUT_SHA_KEY: {"human": human_sha},
        FILE_SHA_KEY: robot_sha,
    }


RETARGET_STAGE = Stage("retarget", RETARGET_STAGE_VERSION, retarget_fn)


@dataclass
class RetargetReport:
    """The per-segment outcome printed by ``wbdata retarget --ws WS --json`` (the command-line contract)."""

    capture_id: str
    segment_index: int
    status: str  # done | cached | failed
    path: str = ""
    config: str | None = None
    artifact_dir: str | None = None
    robot_file: str | None = None
    frames: int | None = None
    fps: float | None = None
    verdict: str | None = None
    reasons: list[str] = dataclasses.field(default_factory=list)
    solve_seconds: float | None = None
    frames_per_second: float | None = None
    reason: str | None = None

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def task_config(retarget_config: Any, hand_model: str | None) -> dict[str, Any]:
    """The stage config (part of the artifact key): the config by name (packaged) or path, with its content hash."""
    from wbdata.retarget.config import config_dir
    from wbdata.robot.description import g1, model_hash

    packaged = Path(retarget_config.path).parent == config_dir()
    return {
        "retarget_config": retarget_config.name if packaged else retarget_config.path,
        "retarget_config_sha256": retarget_config.sha256,
        "robot_model_hash": model_hash(g1()),
        "hand_model": hand_model,
    }


def segment_input_id(ingest_key: str, segment_index: int) -> str:
    """Identity of an ingested segment: its ingest artifact key (a content hash) and its index."""
    return f"{ingest_key}/segment-{segment_index:03d}"


def segment_facts(ws: Workspace, catalog: Any, capture: Any, segment: Any) -> tuple[str, dict[str, Any]]:
    """The sha256 and ``source`` of a segment's human motion file, from its catalog row.

    A row recorded before the catalog kept them (an older workspace) is read from the file once, and the catalog
    updated, so planning reads no segment file the next time.
    """
    if segment.sha256 is not None and segment.source is not None:
        return segment.sha256, segment.source
    from wbdata.motion import HumanMotion

    human, sha = load_hashed(ws.resolve(segment.relpath), HumanMotion.load)
    with catalog.transaction() as cur:
        catalog.set_segment_file_facts(cur, capture.capture_id, segment.segment_index, sha, human.source)
    return sha, human.source


def _plan(
    ws: Workspace, catalog: Any, capture: Any, segment: Any, config: Any, hand_model: str | None
) -> tuple[RetargetReport | None, StageTask | None]:
    """(report, None) for a segment settled here (unusable), else (None, task); reads catalog rows only."""
    from wbdata.errors import WbdataError
    from wbdata.retarget.config import resolve_config

    index = segment.segment_index
    report = RetargetReport(capture.capture_id, index, "failed", path=capture.path)
    try:
        path = ws.resolve(segment.relpath)
        human_sha, source = segment_facts(ws, catalog, capture, segment)
        chosen = config if config is not None else resolve_config(None, source)
    except (WbdataError, OSError) as exc:
        report.reason = str(exc)
        return report, None
    cfg = task_config(chosen, hand_model)
    key = RETARGET_STAGE.artifact_key([segment_input_id(capture.artifact_key, index)], cfg)
    final_dir = ws.artifact_dir(RETARGET_STAGE.name, key)
    task = StageTask(
        stage=RETARGET_STAGE,
        key=key,
        inputs={"human": path},
        config=cfg,
        final_dir=final_dir,
        staging_root=ws.staging_dir,
        tag={"capture": capture, "segment_index": index, "config_name": chosen.name},
        input_sha256={"human": human_sha},
        root=ws.root,
    )
    return None, task


def plan_capture(
    ws: Workspace, catalog: Any, capture: Any, config: Any, hand_model: str | None, settled: list[RetargetReport]
) -> Iterator[StageTask]:
    """The retarget task of each segment of one human capture (a catalog row), lazily; a segment that cannot be
    planned goes to ``settled`` instead. ``config``: a RetargetConfig (:func:`fixed_config`), or None to choose per
    segment by its source."""
    for segment in catalog.segments(capture.capture_id):
        report, task = _plan(ws, catalog, capture, segment, config, hand_model)
        if report is not None:
            settled.append(report)
        elif task is not None:
            yield task


def plan_tasks(
    ws: Workspace, catalog: Any, config: Any, hand_model: str | None, settled: list[RetargetReport]
) -> Iterator[StageTask]:
    """The retarget task of each segment of each human capture, lazily (one catalog row at a time, as the
    executor's bounded window takes them); a segment that cannot be planned goes to ``settled`` instead."""
    for capture in catalog.captures():
        if capture.kind == "human":
            yield from plan_capture(ws, catalog, capture, config, hand_model, settled)


def fixed_config(config: Any) -> Any:
    """The RetargetConfig for every segment from a config, name or path; None (choose per segment) for None."""
    from wbdata.retarget.config import resolve_config

    return resolve_config(config, {}) if config is not None else None


def _report(ws: Workspace, result: StageResult) -> RetargetReport:
    tag = result.task.tag
    capture = tag["capture"]
    report = RetargetReport(
        capture.capture_id, tag["segment_index"], "failed", path=capture.path, config=tag["config_name"]
    )
    if not result.ok:
        err = result.error or {}
        report.reason = err.get("reason") or err.get("message", "unknown error")
        return report
    summary = result.summary
    report.status = "cached" if result.cached else "done"
    report.artifact_dir = ws.relpath(result.task.final_dir)
    report.robot_file = f"{report.artifact_dir}/{summary['file']}"
    for name in ("frames", "fps", "verdict", "reasons", "solve_seconds", "frames_per_second"):
        setattr(report, name, summary.get(name))
    return report


def record_result(ws: Workspace, catalog: Any, result: StageResult) -> RetargetReport:
    """The report of one retarget result; a success is recorded in the catalog first (the driver's job, one
    transaction), as the segment's current retarget."""
    report = _report(ws, result)
    if result.ok:
        tag = result.task.tag
        record_segment_artifact(
            ws,
            catalog,
            result,
            inputs=[segment_input_id(tag["capture"].artifact_key, tag["segment_index"])],
            capture_id=tag["capture"].capture_id,
            segment_index=tag["segment_index"],
            file=result.summary["file"],
        )
    return report


def retarget_workspace(
    ws: Workspace,
    config: Any = None,
    *,
    hand_model: str | None = None,
    jobs: int | None = None,
    progress: Callable[[str, int], None] | None = None,
    on_total: Callable[[int], None] | None = None,
    executor: Executor | None = None,
) -> Iterator[RetargetReport]:
    """Retarget every segment of every human capture of ``ws``; yield one report per segment as each finishes.

    Args:
        config: a RetargetConfig, name or path for every segment; None chooses per segment by its source.
        hand_model: hand model name for the fingers (None: no fingers).
        jobs: worker processes (None: one per core).
        progress: called after each segment with its outcome (done | failed | cached) and frames, e.g. a
            :class:`pipelines.progress.StageProgress`.
        on_total: called once with the number of segments before any runs (e.g. to size a progress bar).
        executor: runs the tasks (default: a LocalExecutor of ``jobs`` processes); the catalog is written here.

    Never raises for a bad segment (it is reported as failed); WorkspaceError/SchemaError for a bad workspace or
    config.
    """
    fixed = fixed_config(config)
    tick: Callable[[str, int], None] = progress or (lambda outcome, frames: None)
    with ws.writer_lock(), ws.catalog() as catalog:
        if on_total is not None:
            on_total(catalog.count_segments("human"))
        settled: list[RetargetReport] = []

        def drain() -> Iterator[RetargetReport]:
            while settled:
                tick("failed", 0)
                yield settled.pop(0)

        tasks = plan_tasks(ws, catalog, fixed, hand_model, settled)
        for result in (executor or LocalExecutor(jobs)).map(tasks):
            yield from drain()
            report = record_result(ws, catalog, result)
            tick(report.status, report.frames or 0)
            yield report
        yield from drain()
