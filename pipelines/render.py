"""The render stage: one robot motion segment -> one artifact with an mp4 per camera of what the G1's cameras see.

Artifact (``WS/artifacts/render/<key[:2]>/<key>/``): ``<camera>.mp4`` per requested camera (h264 yuv420p, encoded
like the recorded PICO video, one frame per motion frame, or at ``fps``), written by :func:`wbdata.api.render` (the
same call as ``wbdata render FILE``). The key hashes the motion file's sha256 (a retarget artifact's ``robot.npz``,
an ingested robot capture's segment, or the label stage's resampled ``robot.npz`` when the segment's labels
resampled it: the motion that publish publishes), the rig's and scene's content hashes, the cameras, size, fps,
the robot model and geometry (official meshes or embedded), and the stage version: a re-run is a no-op, an
interrupted run resumes, a changed rig, scene or size makes a new artifact beside the old one.

``wbdata publish --ws WS --render-cameras ...`` reuses these artifacts (:func:`workspace_view_lookup`) for every
episode whose motion and request (cameras, size, rig, scene; rendered at the motion's own rate) match, and renders
the rest on the fly (wbdata/dataset/rendered.py).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from pipelines.executor import LocalExecutor
from pipelines.stage import INPUT_SHA_KEY, Stage, StageResult, StageTask, load_hashed, record_segment_artifact
from wbdata.dataset.rendered import RenderRequest
from wbdata.motion import VideoRef
from wbdata.workspace import Workspace

RENDER_STAGE_VERSION = 1
LABEL_STAGE = "label"


def render_config(request: RenderRequest, fps: float | None = None) -> dict[str, Any]:
    """The stage config (part of the artifact key): cameras (sorted), size, fps (None: the motion's own rate), rig
    and scene by reference with their content hashes, robot model hash and geometry.

    Raises:
        SchemaError: an unknown or malformed rig or scene; a camera the rig lacks.
    """
    from wbdata.dataset.rendered import render_identity

    identity = render_identity(request)
    return {
        "cameras": sorted(request.cameras),
        "fps": None if fps is None else float(fps),
        **identity,
    }


def request_of(config: Mapping[str, Any]) -> RenderRequest:
    """The RenderRequest a stage config was made from."""
    return RenderRequest(
        tuple(config["cameras"]), config["width"], config["height"], rig=config["rig"], scene=config["scene"]
    )


def render_fn(inputs: dict[str, Path], config: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Stage function: render ``inputs["motion"]`` (a RobotMotion npz) from each camera of ``config`` into
    ``out_dir/<camera>.mp4`` (:func:`wbdata.dataset.rendered.render_files`, i.e. :func:`wbdata.api.render`)."""
    from wbdata.dataset.rendered import render_files, render_identity
    from wbdata.errors import WbdataError
    from wbdata.io import sha256_file
    from wbdata.motion import RobotMotion

    request = request_of(config)
    now = render_identity(request)
    changed = [k for k, v in now.items() if config.get(k) != v]
    if changed:
        raise WbdataError(f"render: {', '.join(changed)} changed after the render was planned; run the command again")
    motion, motion_sha = load_hashed(inputs["motion"], RobotMotion.load)  # the sha256 of the bytes rendered
    files, info = render_files(motion, out_dir, request, fps=config.get("fps"))
    return {
        "files": {camera: path.name for camera, path in files.items()},
        "sha256": {camera: sha256_file(path) for camera, path in files.items()},
        "frames": info["frames"],
        "fps": info["fps"],
        "width": now["width"],
        "height": now["height"],
        "backend": info.get("backend"),
        "seconds": info.get("seconds"),
        INPUT_SHA_KEY: {"motion": motion_sha},
    }


RENDER_STAGE = Stage("render", RENDER_STAGE_VERSION, render_fn)


@dataclass
class RenderReport:
    """The per-segment outcome printed by ``wbdata render --ws WS --json``."""

    capture_id: str
    segment_index: int  # -1: the whole capture (skipped: a human capture not retargeted yet)
    status: str  # done | cached | failed | skipped
    path: str = ""
    artifact_dir: str | None = None
    files: dict[str, str] = dataclasses.field(default_factory=dict)
    frames: int | None = None
    fps: float | None = None
    width: int | None = None
    height: int | None = None
    backend: str | None = None
    frames_per_second: float | None = None
    reason: str | None = None

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def published_motion(ws: Workspace, catalog: Any, capture: Any, segment: Any) -> tuple[Path, str]:
    """(path, sha256) of the robot motion a segment publishes: its label artifact's resampled ``robot.npz`` when its
    current labels resampled exactly this motion, else the segment's robot motion (``segment.relpath``)."""
    from wbdata.io import sha256_file

    path = ws.resolve(segment.relpath)
    sha = sha256_file(path)
    current = catalog.segment_artifact(capture.capture_id, segment.segment_index, LABEL_STAGE)
    label = catalog.artifact(current.artifact_key) if current is not None else None
    if label is not None and sha in label.inputs and label.summary.get("motion_file"):
        path = ws.resolve(str(PurePosixPath(label.relpath) / label.summary["motion_file"]))
        sha = sha256_file(path)
    return path, sha


def _task(ws: Workspace, path: Path, sha: str, config: dict[str, Any], tag: Any) -> StageTask:
    key = RENDER_STAGE.artifact_key([sha], config)
    return StageTask(
        stage=RENDER_STAGE,
        key=key,
        inputs={"motion": path},
        config=config,
        final_dir=ws.artifact_dir(RENDER_STAGE.name, key),
        staging_root=ws.staging_dir,
        tag=tag,
        input_sha256={"motion": sha},
        root=ws.root,
    )


def _report(ws: Workspace, result: StageResult) -> RenderReport:
    tag = result.task.tag
    report = RenderReport(tag["capture_id"], tag["segment_index"], "failed", path=tag["path"])
    if not result.ok:
        err = result.error or {}
        report.reason = err.get("reason") or err.get("message", "unknown error")
        return report
    s = result.summary
    report.status = "cached" if result.cached else "done"
    report.artifact_dir = ws.relpath(result.task.final_dir)
    report.files = {camera: f"{report.artifact_dir}/{name}" for camera, name in s["files"].items()}
    for name in ("frames", "fps", "width", "height", "backend"):
        setattr(report, name, s.get(name))
    if s.get("seconds"):
        report.frames_per_second = s["frames"] / s["seconds"]
    return report


def render_workspace(
    ws: Workspace,
    request: RenderRequest,
    *,
    fps: float | None = None,
    jobs: int | None = None,
    executor: Any = None,
    progress: Callable[[str, int], None] | None = None,
    on_total: Callable[[int], None] | None = None,
) -> Iterator[RenderReport]:
    """Render every robot-motion segment of ``ws`` (what publish publishes, :func:`published_motion`); yield one
    report per segment as each finishes.

    Args:
        request: cameras, size, rig and scene.
        fps: render at this rate, Hz (None: the motion's own rate, the one publish reuses).
        jobs: worker processes of the default local executor (None: one per core).
        executor: an executor with ``map(tasks)`` (pipelines/executor.py or the Ray executor); default local.
        progress: called with (outcome, frames) after each segment, outcome in done | cached | failed | skipped.
        on_total: called once with the number of segments before any runs.

    Never raises for a bad segment (it is reported as failed); SchemaError for a bad rig, scene or camera.
    """
    from pipelines.label import robot_segments
    from wbdata.errors import WbdataError

    config = render_config(request, fps)
    tick = progress or (lambda outcome, frames: None)
    with ws.writer_lock(), ws.catalog() as catalog:
        settled: list[RenderReport] = []
        tasks: list[StageTask] = []
        for capture, segment in robot_segments(ws, catalog):
            if segment is None:
                reason = f"a {capture.kind} capture: retarget it to a robot motion first"
                settled.append(RenderReport(capture.capture_id, -1, "skipped", path=capture.path, reason=reason))
                continue
            try:
                path, sha = published_motion(ws, catalog, capture, segment)
            except (WbdataError, OSError) as exc:
                settled.append(
                    RenderReport(capture.capture_id, segment.segment_index, "failed", capture.path, reason=str(exc))
                )
                continue
            tag = {"capture_id": capture.capture_id, "segment_index": segment.segment_index, "path": capture.path}
            tasks.append(_task(ws, path, sha, config, tag))
        if on_total is not None:
            on_total(len(settled) + len(tasks))
        for report in settled:
            tick(report.status, 0)
            yield report
        for result in (executor or LocalExecutor(jobs)).map(tasks):
            report = _report(ws, result)
            if result.ok:
                task = result.task
                record_segment_artifact(
                    ws,
                    catalog,
                    result,
                    inputs=[dict(task.input_sha256 or {})["motion"]],
                    capture_id=task.tag["capture_id"],
                    segment_index=task.tag["segment_index"],
                )
            tick(report.status, report.frames or 0)
            yield report


def workspace_view_lookup(ws: Workspace, request: RenderRequest) -> Callable[..., dict[str, Any]]:
    """A :data:`wbdata.dataset.rendered.ViewLookup` over ``ws``'s render artifacts: for an episode read from a motion
    file (its lineage's sha256), the cameras of the artifact made from exactly that file with ``request`` at the
    motion's own rate, as VideoRefs (sha256 checked when the writer reads them)."""
    from wbdata.dataset.rendered import motion_sha256

    config = render_config(request)

    def lookup(episode: Any, cameras: tuple[str, ...]) -> dict[str, Any]:
        sha = motion_sha256(episode)
        if sha is None:
            return {}
        key = RENDER_STAGE.artifact_key([sha], config)
        final = ws.artifact_dir(RENDER_STAGE.name, key)
        summary_path = final / "summary.json"
        if not summary_path.is_file():
            return {}
        import json

        summary = json.loads(summary_path.read_text())
        if summary.get("frames") != episode.num_frames:
            return {}
        view = {k: config[k] for k in config if k not in ("cameras", "fps")}
        out = {}
        for camera in cameras:
            name = summary["files"].get(camera)
            if name is None:
                continue
            ref = VideoRef(str(ws.resolve(ws.relpath(final / name))), summary["sha256"][camera], 0.0)
            out[camera] = (
                ref,
                {**view, "backend": summary.get("backend"), "motion_sha256": sha, "render_artifact": key},
            )
        return out

    return lookup
