"""The label stage: one RobotMotion segment -> one artifact holding its UWBC label file (``labels.npz``).

The stage function is :func:`wbdata.api.label` on one segment (file mode of ``wbdata label-uwbc`` is the same call).
Orchestration (``label_workspace``) finds the robot-motion segments of a workspace (captures of kind "robot", and
the current retarget of each segment of a human capture), hashes each segment file, runs the stage on
an executor (content-addressed: the artifact key is a hash of the segment content, the profiles' and slot table's
content hashes, the robot model hash, the gate parameters and the stage version, so a re-run is a no-op and an
interrupted run resumes), records every artifact in the catalog, and yields one report per capture. The gate map,
when asked for, is built once before the tasks start (cached under ``WS/cache``) and only loaded by the workers.
With ``retarget`` (``label-uwbc --retarget``) the same executor stream first runs the retarget stage's own tasks and
recording (pipelines/retarget.py), and plans a capture's label tasks as soon as its retargets are recorded.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipelines.executor import NOTHING_READY, Executor, LocalExecutor, NothingReady
from pipelines.stage import INPUT_SHA_KEY, Stage, StageResult, StageTask, load_hashed, record_segment_artifact
from wbdata.io import sha256_file
from wbdata.workspace import Workspace
from wbdata.workspace.catalog import CaptureRow, SegmentRow

LABEL_STAGE_VERSION = 2
LABEL_FILE = "labels.npz"
#: The motion the labels were made from, when the stage resampled the segment to the label rate.
LABELLED_MOTION_FILE = "robot.npz"
GATE_CACHE_SUBDIR = "cache"


def label_config(
    profile_names: Sequence[str],
    *,
    gate: bool,
    gate_params: Any = None,
    hand_model: str | None = None,
    fps: float | str | None = None,
) -> dict[str, Any]:
    """The stage config (part of the artifact key): profiles (in name order) with their content hashes, spec/model
    hashes, gate, and the label rate (``fps``: Hz or "source"; default: the profiles' common control rate,
    wbdata/uwbc/rate.py).

    Raises:
        SchemaError: an unknown or malformed profile, slot table or gate parameter file.
    """
    from wbdata.robot.description import g1, model_hash
    from wbdata.uwbc.profiles import load_profiles
    from wbdata.uwbc.rate import label_rate
    from wbdata.uwbc.spec import default_spec

    profiles = sorted(load_profiles(list(profile_names)), key=lambda p: p.name)
    config: dict[str, Any] = {
        "profiles": [p.name for p in profiles],
        "profile_hashes": {p.name: p.content_hash for p in profiles},
        "spec_hash": default_spec().content_hash,
        "model_hash": model_hash(g1()),
        "hand_model": hand_model,
        "fps": label_rate(profiles, fps),
        "gate": None,
    }
    if gate:
        from wbdata.uwbc.gate_map import GateParams, cache_key

        params = gate_params if gate_params is not None else GateParams.defaults()
        config["gate"] = {"params": params.as_dict(), "map_key": cache_key(params)}
    return config


def _compact_ranges(report: dict[str, Any]) -> dict[str, float]:
    """slot name -> fraction of valid frames outside the range (the per-capture JSON line)."""
    return {name: round(entry["fraction_outside"], 6) for name, entry in report["fields"].items()}


def label_fn(inputs: dict[str, Path], config: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Stage function: :func:`wbdata.api.label` of ``inputs["motion"]`` (a RobotMotion npz) at the config's rate into
    ``out_dir/labels.npz`` (and the resampled motion into ``out_dir/robot.npz`` when the rate differs)."""
    from wbdata import api
    from wbdata.errors import WbdataError
    from wbdata.motion import RobotMotion
    from wbdata.uwbc.gate_map import GateParams, load_or_build_gate_map
    from wbdata.uwbc.profiles import load_profiles

    profiles = load_profiles(config["profiles"])
    for p in profiles:
        if p.content_hash != config["profile_hashes"][p.name]:
            raise WbdataError(f"profile '{p.name}' changed while labelling ({p.path}); run again")
    gate_map = None
    if config.get("gate"):
        params = GateParams.from_mapping(config["gate"]["params"], "label stage config")
        gate_map = (load_or_build_gate_map(params, inputs.get("gate_cache")), params)
    source, motion_sha = load_hashed(inputs["motion"], RobotMotion.load)  # the sha256 of the bytes labelled
    motion, labels = api.label(
        source,
        profiles,
        gate=gate_map is not None,
        gate_map=gate_map,
        fps=config.get("fps", "source"),
        hand_model=config.get("hand_model"),
    )
    motion_file = None
    if motion is not source:
        motion_file = LABELLED_MOTION_FILE
        motion.save(out_dir / motion_file)
    labels.save(out_dir / LABEL_FILE)
    return {
        "file": LABEL_FILE,
        "motion_file": motion_file,
        "source_fps": source.fps,
        "frames": labels.num_frames,
        "fps": labels.fps,
        "gate": labels.has_gate,
        "masks": labels.active_slots(),
        "ranges": {name: _compact_ranges(r) for name, r in labels.meta["ranges"].items()},
        INPUT_SHA_KEY: {"motion": motion_sha},
    }


LABEL_STAGE = Stage("label", LABEL_STAGE_VERSION, label_fn)


@dataclass
class LabelReport:
    """The per-capture outcome printed by ``wbdata label-uwbc --ws WS --json``."""

    capture_id: str
    path: str
    status: str  # labelled | cached | failed | skipped
    kind: str = "robot"
    segments: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    reason: str | None = None

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def capture_segments(catalog: Any, capture: CaptureRow) -> list[SegmentRow] | None:
    """The robot motions of one capture to label: its segments (a robot-kind capture), or the current retarget of
    each of its segments (a human capture: ``relpath`` and ``sha256`` are the retargeted robot motion's); None for
    a human capture with a segment not retargeted yet."""
    segments = catalog.segments(capture.capture_id)
    if capture.kind == "robot":
        return list(segments)
    retargets = [catalog.segment_artifact(capture.capture_id, s.segment_index, "retarget") for s in segments]
    if any(r is None for r in retargets):
        return None
    return [dataclasses.replace(s, relpath=r.relpath, sha256=r.sha256) for s, r in zip(segments, retargets)]


def robot_segments(ws: Workspace, catalog: Any) -> Iterator[tuple[CaptureRow, SegmentRow | None]]:
    """(capture, segment) for every robot motion to label (:func:`capture_segments` of each capture in catalog
    order); (capture, None) for a human capture with a segment not retargeted yet."""
    for capture in catalog.captures():
        segments = capture_segments(catalog, capture)
        if segments is None:
            yield capture, None
        else:
            yield from ((capture, segment) for segment in segments)


class LabelRun:
    """The driver's side of a label run: plans a capture's tasks, records each result in the catalog, and makes a
    capture's report once its last segment is in (a capture that cannot be labelled yet waits in ``skipped``)."""

    def __init__(self, ws: Workspace, catalog: Any, config: dict[str, Any], cache_dir: Path):
        self.ws, self.catalog, self.config, self.cache_dir = ws, catalog, config, cache_dir
        self.entries: dict[str, list[dict[str, Any]]] = {}  # capture id -> the entries of its finished segments
        self.remaining: dict[str, int] = {}  # capture id -> its segments not finished yet
        self.captures: dict[str, CaptureRow] = {}
        self.skipped: deque[LabelReport] = deque()

    def plan(self, capture: CaptureRow) -> list[StageTask]:
        """The label tasks of one capture (none for a capture without segments, or one skipped)."""
        segments = capture_segments(self.catalog, capture)
        if segments is None:
            reason = f"a {capture.kind} capture: retarget it to a robot motion first"
            self.skipped.append(
                LabelReport(capture.capture_id, capture.path, "skipped", kind=capture.kind, reason=reason)
            )
            return []
        tasks = [_task(self.ws, capture, segment, self.config, self.cache_dir) for segment in segments]
        if tasks:
            cid = capture.capture_id
            self.captures[cid], self.entries[cid], self.remaining[cid] = capture, [], len(tasks)
        return tasks

    def record(self, result: StageResult) -> tuple[dict[str, Any], LabelReport | None]:
        """Record one label result: its segment entry, and the capture's report when it was the last segment."""
        cid = result.task.tag["capture_id"]
        entry = _record(self.ws, self.catalog, result)
        self.entries[cid].append(entry)
        self.remaining[cid] -= 1
        if self.remaining[cid]:
            return entry, None
        del self.remaining[cid]
        return entry, _capture_report(self.captures.pop(cid), self.entries.pop(cid))


class RetargetFirst:
    """A task source that retargets the human captures and labels each as soon as its segments are retargeted, in one
    executor stream (``label-uwbc --retarget``): the retarget tasks of ``retarget --ws`` (same planning, same
    recording), a capture's label tasks once its last retarget result is recorded (planned then by
    :meth:`LabelRun.plan`, as a label run after ``retarget --ws`` plans them), ready label tasks before further
    retargets; :data:`NOTHING_READY` while every remaining label waits on a retarget in flight."""

    def __init__(self, run: LabelRun, config: Any, hand_model: str | None):
        from pipelines.retarget import fixed_config

        self.run, self.config, self.hand_model = run, fixed_config(config), hand_model
        self.ready: deque[StageTask] = deque()
        self.waiting: dict[str, list[Any]] = {}  # capture id -> [capture, its retargets not recorded yet]
        self.settled: list[Any] = []  # RetargetReports of segments that could not be planned

    def tasks(self) -> Iterator[StageTask | NothingReady]:
        from pipelines.retarget import plan_capture

        run = self.run
        for capture in run.catalog.captures():
            retargets: list[StageTask] = []
            if capture.kind == "human":
                retargets = list(plan_capture(run.ws, run.catalog, capture, self.config, self.hand_model, self.settled))
            if retargets:
                self.waiting[capture.capture_id] = [capture, len(retargets)]
            else:
                self.ready.extend(run.plan(capture))
            for task in retargets:
                yield from self._ready()
                yield task
            yield from self._ready()
        while self.waiting or self.ready:
            yield self.ready.popleft() if self.ready else NOTHING_READY

    def _ready(self) -> Iterator[StageTask]:
        while self.ready:
            yield self.ready.popleft()

    def record(self, result: StageResult) -> Any:
        """Record a retarget result (:func:`pipelines.retarget.record_result`); the capture's label tasks become
        ready with its last one. Returns the RetargetReport."""
        from pipelines.retarget import record_result

        report = record_result(self.run.ws, self.run.catalog, result)
        cid = result.task.tag["capture"].capture_id
        self.waiting[cid][1] -= 1
        if not self.waiting[cid][1]:
            capture, _ = self.waiting.pop(cid)
            self.ready.extend(self.run.plan(capture))
        return report


def label_workspace(
    ws: Workspace,
    profile_names: Sequence[str],
    *,
    jobs: int | None = None,
    gate: bool = False,
    gate_params: Any = None,
    hand_model: str | None = None,
    fps: float | str | None = None,
    progress: Any = None,
    executor: Executor | None = None,
    retarget: bool = False,
    retarget_config: Any = None,
    on_retarget: Callable[[Any], None] | None = None,
) -> Generator[LabelReport, None, None]:
    """Label every robot-motion segment of ``ws``; yield one report per capture as its last segment finishes.
    ``fps``: the label rate (Hz, "source", or None for the profiles' common control rate).

    With ``retarget``, every segment of every human capture is retargeted first in the same stream
    (:class:`RetargetFirst`: as ``retarget --ws`` with ``retarget_config`` and ``hand_model``, then this label run,
    with each capture labelled as soon as its retargets are recorded); ``on_retarget`` sees each segment's
    :class:`pipelines.retarget.RetargetReport`.

    Never raises for bad input of one capture (its report says ``failed`` with the reason); raises for a bad
    config (unknown profile) before anything runs. ``progress`` is called after each segment with its outcome
    (done | failed | cached; ``retarget <outcome>`` for a retarget) and frames (e.g. a
    :class:`pipelines.progress.StageProgress`); ``executor`` runs the tasks (default: a LocalExecutor of ``jobs``
    processes) while the catalog is written here.
    """
    config = label_config(profile_names, gate=gate, gate_params=gate_params, hand_model=hand_model, fps=fps)
    cache_dir = ws.root / GATE_CACHE_SUBDIR
    if gate:
        from wbdata.uwbc.gate_map import GateParams, load_or_build_gate_map

        load_or_build_gate_map(GateParams.from_mapping(config["gate"]["params"], "label config"), cache_dir)
    tick = progress or (lambda outcome, frames=0: None)
    seen = on_retarget or (lambda report: None)
    with ws.writer_lock(), ws.catalog() as catalog:
        run = LabelRun(ws, catalog, config, cache_dir)
        first = RetargetFirst(run, retarget_config, hand_model) if retarget else None

        def plan() -> Iterator[StageTask]:
            """The tasks, one capture's together, planned as the executor asks for them (its bounded window)."""
            for capture in catalog.captures():
                yield from run.plan(capture)

        def settled() -> Iterator[LabelReport]:
            while first is not None and first.settled:
                report = first.settled.pop(0)
                tick(f"retarget {report.status}", 0)
                seen(report)
            while run.skipped:
                tick("skipped", 0)
                yield run.skipped.popleft()

        for result in (executor or LocalExecutor(jobs)).map(first.tasks() if first is not None else plan()):
            yield from settled()
            if first is not None and result.task.stage.name != LABEL_STAGE.name:
                report = first.record(result)
                tick(f"retarget {report.status}", 0)
                seen(report)
                continue
            entry, capture_report = run.record(result)
            tick(entry["status"] if entry["status"] != "labelled" else "done", entry.get("frames") or 0)
            if capture_report is not None:
                yield capture_report
        yield from settled()


def _task(
    ws: Workspace, capture: CaptureRow, segment: SegmentRow, config: dict[str, Any], cache_dir: Path
) -> StageTask:
    """The label task of one robot-motion segment, keyed by its content: the sha256 the catalog recorded (the stage
    checks the bytes it reads against it), else the file hashed now (rows recorded before the catalog kept it)."""
    path = ws.resolve(segment.relpath)
    sha = segment.sha256 or sha256_file(path)
    key = LABEL_STAGE.artifact_key([sha], config)
    return StageTask(
        stage=LABEL_STAGE,
        key=key,
        inputs={"motion": path, "gate_cache": cache_dir},
        config=config,
        final_dir=ws.artifact_dir(LABEL_STAGE.name, key),
        staging_root=ws.staging_dir,
        tag={"capture_id": capture.capture_id, "segment_index": segment.segment_index, "sha256": sha},
        input_sha256={"motion": sha},
        root=ws.root,
    )


def _record(ws: Workspace, catalog: Any, result: StageResult) -> dict[str, Any]:
    task = result.task
    entry: dict[str, Any] = {"segment_index": task.tag["segment_index"]}
    if not result.ok:
        err = result.error or {}
        entry.update(status="failed", reason=err.get("reason") or err.get("message", "unknown error"))
        return entry
    record_segment_artifact(
        ws,
        catalog,
        result,
        inputs=[task.tag["sha256"]],
        capture_id=task.tag["capture_id"],
        segment_index=task.tag["segment_index"],
        file=result.summary["file"],
    )
    entry.update(
        status="cached" if result.cached else "labelled",
        artifact_key=task.key,
        labels=str(task.final_dir / result.summary["file"]),
        frames=result.summary["frames"],
        fps=result.summary["fps"],
        gate=result.summary["gate"],
        ranges=result.summary["ranges"],
    )
    return entry


def _capture_report(capture: Any, segments: list[dict[str, Any]]) -> LabelReport:
    segments = sorted(segments, key=lambda s: s["segment_index"])
    failed = [s for s in segments if s["status"] == "failed"]
    if failed:
        status, reason = "failed", f"segment {failed[0]['segment_index']}: {failed[0]['reason']}"
    else:
        status = "cached" if all(s["status"] == "cached" for s in segments) else "labelled"
        reason = None
    return LabelReport(capture.capture_id, capture.path, status, kind=capture.kind, segments=segments, reason=reason)
