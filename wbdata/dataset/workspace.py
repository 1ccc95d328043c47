"""The labelled episodes of a wbdata workspace, from its catalog.

One episode per segment of a capture, when the segment has a robot motion and labels of exactly that motion:

- the robot motion: the segment itself for a robot-kind capture (an ingested robot file), else the segment's
  current ``retarget`` artifact (``robot.npz``, with the ``quality.json`` beside it), when it was made from the
  current ingest artifact's segment, byte for byte (a retarget of an earlier ingest is skipped with the reason);
- the video: for a human capture with a video beside it (``HumanMotion.video``, the PICO headset camera), that
  video as camera ``head`` (``EpisodeInput.videos``; its ``offset_s`` aligns it with the motion's t = 0, which the
  retarget keeps);
- the labels: the segment's current ``label`` artifact (``labels.npz``), whose recorded input must be the sha256 of
  that motion file (labels of an older retarget are not published). With ``profiles`` (and ``fps``), a label
  artifact made with at least those profiles (at that rate): the current one if it qualifies, else the newest such
  artifact of the same motion. When the label stage resampled the motion to the label rate, the episode's motion
  is the one it labelled (the artifact's ``robot.npz``), so motion and labels are always the same frames.

The catalog keeps the current artifact of each stage per segment (``segment_artifacts``); every artifact records
its stage version, inputs and config, which become the episode's lineage. :func:`plan_workspace_episodes` returns
light :class:`EpisodeSource` records (every path through ``Workspace.resolve``: nothing is read from outside the
workspace) and the segments skipped (with the reason); :meth:`EpisodeSource.load` reads
one episode, so publishing streams them.
"""

from __future__ import annotations

import fnmatch
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from wbdata.dataset.episode import EpisodeInput, load_episode
from wbdata.dataset.errors import EpisodeInputError
from wbdata.io import load_npz_meta, sha256_file
from wbdata.motion import VideoRef
from wbdata.workspace import Workspace
from wbdata.workspace.catalog import ArtifactRow, CaptureRow, SegmentArtifactRow

INGEST_STAGE = "ingest"
LABEL_STAGE = "label"
RETARGET_STAGE = "retarget"
RETARGET_QUALITY_FILE = "quality.json"
#: The camera name (``EpisodeInput.videos`` key, a feature spec's ``videos[].camera``) of ``HumanMotion.video``:
#: the video the capture device records beside its file (PICO: the headset camera).
CAPTURE_VIDEO_CAMERA = "head"
#: Quality-report statistics flattened into ``<metric>.<stat>`` for the data card.
QUALITY_STATS = ("mean", "p95", "max")


@dataclass(frozen=True)
class EpisodeSource:
    """Where one workspace episode's files are, and its provenance (loaded by :meth:`load`)."""

    episode_id: str
    robot_path: Path
    label_path: Path
    task: str
    source_format: str
    lineage: dict[str, Any]
    quality_path: Path | None = None
    videos: dict[str, VideoRef] | None = None

    def load(self) -> EpisodeInput:
        return load_episode(
            self.robot_path,
            self.label_path,
            episode_id=self.episode_id,
            task=self.task,
            lineage=self.lineage,
            source_format=self.source_format,
            quality=quality_summary(self.quality_path) if self.quality_path else None,
            videos=self.videos,
        )


def segment_video(path: Path) -> VideoRef | None:
    """``HumanMotion.video`` of an ingested human segment file, reading only its metadata record."""
    try:
        meta = load_npz_meta(path)
    except (OSError, ValueError, json.JSONDecodeError) as exc:
        raise EpisodeInputError(f"{path}: unreadable human motion segment: {exc}") from None
    video = meta.get("video")
    if not video:
        return None
    try:
        return VideoRef(**video)
    except TypeError as exc:
        raise EpisodeInputError(f"{path}: metadata 'video': {exc}") from None


def quality_summary(path: Path) -> dict[str, Any] | None:
    """``{"verdict", "reasons", "metrics"}`` of a retarget ``quality.json`` (metrics flattened to numbers:
    ``keypoint_pos_err_m.mean``, ``jitter_mean_abs_jerk_rad_s3``, ...); None when the file is absent."""
    if not path.is_file():
        return None
    try:
        report = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise EpisodeInputError(f"{path}: unreadable quality report: {exc}") from None
    from wbdata.retarget.quality import metric_names

    wanted = set(metric_names())  # the metrics the quality thresholds judge (not timings or counts)
    metrics: dict[str, float] = {}
    for key, value in report.items():
        if isinstance(value, dict) and set(value) == set(QUALITY_STATS):
            for stat in QUALITY_STATS:
                if f"{key}.{stat}" in wanted and isinstance(value[stat], (int, float)):
                    metrics[f"{key}.{stat}"] = float(value[stat])
        elif key in wanted and isinstance(value, (int, float)) and not isinstance(value, bool):
            metrics[key] = float(value)
    return {
        "verdict": str(report.get("verdict", "unknown")),
        "reasons": list(report.get("reasons", [])),
        "metrics": metrics,
    }


def _matches(patterns: Sequence[str], capture: Any, episode_id: str) -> bool:
    if not patterns:
        return True
    return any(
        capture.capture_id.startswith(p) or fnmatch.fnmatch(capture.path, p) or fnmatch.fnmatch(episode_id, p)
        for p in patterns
    )


def _qualifies(artifact: ArtifactRow, profiles: Sequence[str] | None, fps: float | None) -> bool:
    """The label artifact was made with at least ``profiles`` and at ``fps`` Hz (None = any)."""
    if profiles and not set(profiles) <= set(artifact.config.get("profiles", [])):
        return False
    return fps is None or abs(float(artifact.summary.get("fps", -1.0)) - fps) <= 1e-9 * fps


def _labels_of(
    catalog: Any,
    current: SegmentArtifactRow | None,
    motion_sha: str,
    profiles: Sequence[str] | None,
    fps: float | None,
    labels_by_input: Mapping[str, list[ArtifactRow]],
) -> tuple[ArtifactRow | None, str]:
    """The label artifact to publish for a motion, or (None, why not)."""
    if current is not None:
        art = catalog.artifact(current.artifact_key)
        if art is not None and motion_sha in art.inputs and _qualifies(art, profiles, fps):
            return art, ""
    others = [a for a in labels_by_input.get(motion_sha, []) if _qualifies(a, profiles, fps)]
    if others:
        return max(others, key=lambda a: (a.created, a.key)), ""
    if current is None and not labels_by_input.get(motion_sha):
        return None, "not labelled (run `wbdata label-uwbc --ws WS`)"
    if (profiles or fps) and labels_by_input.get(motion_sha):
        wanted = " ".join(
            ([f"with profiles {', '.join(profiles)}"] if profiles else []) + ([f"at {fps:g} fps"] if fps else [])
        )
        return None, (
            f"no labels {wanted} (run `wbdata label-uwbc --ws WS"
            f"{' --profiles ...' if profiles else ''}{f' --fps {fps:g}' if fps else ''}`)"
        )
    return None, "its labels are of another motion (retargeted since labelling: run `wbdata label-uwbc --ws WS`)"


def retarget_staleness(retarget: ArtifactRow, ingest_key: str, segment_index: int, segment_path: Path) -> str:
    """Why a retarget artifact is not of the segment's current ingest ("" when it is).

    Its recorded input must be the current ingest artifact's segment (a re-ingest with another config makes a new
    ingest artifact: the old retarget is of other frames), and, when it recorded the sha256 of the segment file it
    read (``summary["input_sha256"]["human"]``), that file must still have those bytes.
    """
    from pipelines.retarget import segment_input_id

    if segment_input_id(ingest_key, segment_index) not in retarget.inputs:
        return (
            "its retarget is of an earlier ingest of this capture (re-ingested since, e.g. with another config: "
            "run `wbdata retarget --ws WS` and `wbdata label-uwbc --ws WS`)"
        )
    used = (retarget.summary.get("input_sha256") or {}).get("human")
    if used is not None and (not segment_path.is_file() or sha256_file(segment_path) != used):
        return (
            f"its retarget was made from other bytes than the segment file {segment_path} holds now "
            "(changed since: run `wbdata retarget --ws WS`)"
        )
    return ""


def label_artifacts_by_input(catalog: Any) -> dict[str, list[ArtifactRow]]:
    """Every label artifact of the catalog by each of its inputs (a motion file's sha256), oldest first."""
    labels_by_input: dict[str, list[ArtifactRow]] = {}
    for art in catalog.artifacts(LABEL_STAGE):
        for inp in art.inputs:
            labels_by_input.setdefault(inp, []).append(art)
    return labels_by_input


def plan_workspace_episodes(
    ws: Workspace, *, profiles: Sequence[str] | None = None, fps: float | None = None, select: Sequence[str] = ()
) -> tuple[list[EpisodeSource], list[dict[str, Any]]]:
    """The labelled episodes of ``ws`` in catalog order, and the segments skipped (``{"episode_id", "reason"}``).

    Args:
        profiles: only labels made with (at least) these controller profiles.
        fps: only labels made at this rate, Hz (None = any; a dataset still has one rate).
        select: keep episodes whose capture id starts with, or whose capture path / episode id (``<capture>/<seg>``)
            matches (glob), one of these patterns (empty = all).
    """
    sources: list[EpisodeSource] = []
    skipped: list[dict[str, Any]] = []
    with ws.catalog() as catalog:
        labels_by_input = label_artifacts_by_input(catalog)
        for capture in catalog.captures():
            found, missed = capture_episodes(
                ws, catalog, capture, labels_by_input, profiles=profiles, fps=fps, select=select
            )
            sources.extend(found)
            skipped.extend(missed)
    return sources, skipped


def capture_episodes(
    ws: Workspace,
    catalog: Any,
    capture: CaptureRow,
    labels_by_input: Mapping[str, list[ArtifactRow]],
    *,
    profiles: Sequence[str] | None = None,
    fps: float | None = None,
    select: Sequence[str] = (),
) -> tuple[list[EpisodeSource], list[dict[str, Any]]]:
    """The labelled episodes of one capture (a catalog row) in segment order, and its segments skipped; as
    :func:`plan_workspace_episodes`, whose loop this is (``labels_by_input``: :func:`label_artifacts_by_input`)."""
    sources: list[EpisodeSource] = []
    skipped: list[dict[str, Any]] = []
    ingest = catalog.artifact(capture.artifact_key)
    for seg in catalog.segments(capture.capture_id):
        index = seg.segment_index
        episode_id = f"{capture.capture_id}/{index}"
        if not _matches(select, capture, episode_id):
            continue
        retarget = None
        videos: dict[str, VideoRef] = {}
        if capture.kind == "robot":
            robot_rel = seg.relpath
        else:
            current = catalog.segment_artifact(capture.capture_id, index, RETARGET_STAGE)
            retarget = catalog.artifact(current.artifact_key) if current else None
            if current is None or retarget is None:
                skipped.append({"episode_id": episode_id, "reason": "not retargeted (run `wbdata retarget --ws WS`)"})
                continue
            robot_rel = current.relpath
            human_path = ws.resolve(seg.relpath)
            stale = retarget_staleness(retarget, capture.artifact_key, index, human_path)
            if stale:
                skipped.append({"episode_id": episode_id, "reason": stale})
                continue
            video = segment_video(human_path) if human_path.is_file() else None
            if video is not None:
                videos[CAPTURE_VIDEO_CAMERA] = video
        robot_path = ws.resolve(robot_rel)
        if not robot_path.is_file():
            skipped.append({"episode_id": episode_id, "reason": f"robot motion {robot_path} is missing"})
            continue
        sha = sha256_file(robot_path)
        label, why = _labels_of(
            catalog,
            catalog.segment_artifact(capture.capture_id, index, LABEL_STAGE),
            sha,
            profiles,
            fps,
            labels_by_input,
        )
        if label is None:
            skipped.append({"episode_id": episode_id, "reason": why})
            continue
        label_config = label.config
        keys = {INGEST_STAGE: capture.artifact_key, LABEL_STAGE: label.key}
        versions = {INGEST_STAGE: ingest.stage_version if ingest else None, LABEL_STAGE: label.stage_version}
        configs: dict[str, Any] = {LABEL_STAGE: label_config}
        if retarget is not None:
            keys[RETARGET_STAGE] = retarget.key
            versions[RETARGET_STAGE] = retarget.stage_version
            configs[RETARGET_STAGE] = retarget.config
        lineage = {
            "capture_id": capture.capture_id,
            "segment_index": index,
            "source_path": capture.path,
            "raw_sha256": capture.raw_sha256,
            "capture_format": capture.format,
            "artifact_keys": keys,
            "stage_versions": versions,
            "configs": configs,
            "robot_model_hash": label_config.get("model_hash"),
            # the capture's annotation (catalog, wbdata/capture/instructions.py): the task is its instruction
            "task_tags": list(capture.tags),
            "instruction_source": capture.instruction_source,
        }
        summary = label.summary
        # every path read from the catalog (and the file names its summaries hold) goes through ws.resolve:
        # relative, no '..', and its real location (links followed) inside the workspace
        quality_path = (
            ws.resolve(str(PurePosixPath(robot_rel).parent / RETARGET_QUALITY_FILE)) if retarget is not None else None
        )
        if summary.get("motion_file"):
            lineage["labelled_motion"] = {
                "resampled_from_fps": summary.get("source_fps"),
                "fps": summary.get("fps"),
                "file": summary["motion_file"],
            }
            robot_path = ws.resolve(str(PurePosixPath(label.relpath) / summary["motion_file"]))
        sources.append(
            EpisodeSource(
                episode_id=episode_id,
                robot_path=robot_path,
                label_path=ws.resolve(str(PurePosixPath(label.relpath) / summary.get("file", "labels.npz"))),
                task=capture.instruction,
                source_format=capture.format,
                lineage=lineage,
                quality_path=quality_path,
                videos=videos,
            )
        )
    return sources, skipped
