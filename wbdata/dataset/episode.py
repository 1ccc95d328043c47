"""One episode to publish: a RobotMotion, its UWBC labels (:class:`wbdata.labels.Labels`), a task string and its
lineage.

An episode is built from objects in memory (:func:`episode_inputs`: ``(motion, labels)`` or ``(motion, labels,
task)``, e.g. a :class:`wbdata.labels.LabelResult`) or read from files: a RobotMotion npz and its label file
(:func:`load_episode`; the label file contract is ``schemas/labels/uwbc_labels.yaml``, read by ``Labels.load``),
a directory of such files (:func:`episodes_from_dir`), or a workspace (wbdata/dataset/workspace.py).

Episodes are built lazily (:func:`episodes_from_dir` yields one at a time), so publishing holds one episode in memory.
"""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from wbdata.dataset.errors import EpisodeInputError
from wbdata.errors import WbdataError
from wbdata.io import read_hashed
from wbdata.labels import Labels
from wbdata.motion import RobotMotion, VideoRef

LABELS_SUFFIX = ".labels.npz"
SIDECAR_SUFFIX = ".episode.json"


@dataclass(frozen=True, eq=False)
class EpisodeInput:
    """Everything the writer needs for one episode.

    Attributes:
        episode_id: stable identifier of the episode across versions (e.g. ``<capture_id>/<segment>``); the diff of
            two versions matches episodes by it.
        motion: the reference robot motion (G1, SDK joint order, Z-up world, uniform ``fps``).
        labels: its UWBC labels (same frame count and rate).
        task: language instruction ("" = none: the feature spec's ``default_task`` is written).
        lineage: JSON-able provenance: raw capture sha256, artifact keys, stage configs, code version, robot model
            hash, input file hashes (anything JSON-able; copied into meta/lineage.json).
        source_format: the capture format the episode came from (``pico``, ``bvh``, ``amass``, ``robot_csv``, ...),
            for the data card's sources and licences.
        quality: the retarget quality summary (``{"verdict": "ok" | "suspect" | "reject", "metrics": {...}}``), or
            None when the motion was not retargeted by wbdata.
        videos: camera name (a feature spec's ``videos[].camera``, e.g. ``head``) -> the video recorded with the
            capture (:class:`wbdata.motion.VideoRef`: path, sha256, ``offset_s`` = video time at the motion's t = 0);
            written as the spec's video feature for that camera (wbdata/dataset/video.py).
        action_slots: the UWBC slots (ascending) that LeRobot's ``action`` carries after the manipulation stream:
            None = all of them; the writer sets one controller's consumed slots for ``--action-profile``.
    """

    episode_id: str
    motion: RobotMotion
    labels: Labels
    task: str = ""
    lineage: Mapping[str, Any] = field(default_factory=dict)
    source_format: str = "unknown"
    quality: Mapping[str, Any] | None = None
    videos: Mapping[str, VideoRef] = field(default_factory=dict)
    action_slots: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        where = f"episode '{self.episode_id}'"
        if not isinstance(self.episode_id, str) or not self.episode_id:
            raise EpisodeInputError(f"episode_id: expected a non-empty string, found {self.episode_id!r}")
        if not isinstance(self.motion, RobotMotion):
            raise EpisodeInputError(f"{where}: motion: expected a RobotMotion, found {type(self.motion).__name__}")
        if not isinstance(self.labels, Labels):
            raise EpisodeInputError(f"{where}: labels: expected Labels, found {type(self.labels).__name__}")
        if self.labels.num_frames != self.motion.num_frames:
            raise EpisodeInputError(
                f"{where}: the labels have {self.labels.num_frames} frames, the motion "
                f"{self.motion.num_frames} ({self.labels.source})"
            )
        if abs(self.labels.fps - self.motion.fps) > 1e-9 * self.motion.fps:
            raise EpisodeInputError(f"{where}: labels at {self.labels.fps:g} fps, motion at {self.motion.fps:g} fps")
        for camera, ref in dict(self.videos).items():
            if not isinstance(camera, str) or not isinstance(ref, VideoRef):
                raise EpisodeInputError(
                    f"{where}: videos[{camera!r}]: expected a VideoRef (path, sha256, offset_s), "
                    f"found {type(ref).__name__}"
                )
            if not math.isfinite(float(ref.offset_s)):
                raise EpisodeInputError(
                    f"{where}: videos[{camera!r}].offset_s: expected a finite time, found {ref.offset_s!r}"
                )
        if self.action_slots is not None:
            slots = tuple(self.action_slots)
            dim = self.labels.uwbc.shape[1]
            if list(slots) != sorted(set(slots)) or any(not 0 <= i < dim for i in slots):
                raise EpisodeInputError(
                    f"{where}: action_slots: expected distinct ascending UWBC slots in [0, {dim}), found {slots}"
                )
        if not isinstance(self.task, str):
            raise EpisodeInputError(f"{where}: task: expected a string, found {type(self.task).__name__}")
        try:
            json.dumps(dict(self.lineage), allow_nan=False)
            json.dumps(self.quality, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise EpisodeInputError(f"{where}: lineage/quality must be JSON-able: {exc}") from None

    @property
    def num_frames(self) -> int:
        return self.motion.num_frames

    @cached_property
    def observation(self) -> Any:
        """The robot's observable state along the motion (:class:`wbdata.uwbc.observation.ObservableState`),
        computed once per episode for the ``observation.*`` features."""
        from wbdata.uwbc.observation import observable_state

        return observable_state(self.motion)


def load_episode(
    robot_path: str | Path,
    label_path: str | Path,
    *,
    episode_id: str | None = None,
    task: str = "",
    lineage: Mapping[str, Any] | None = None,
    source_format: str = "unknown",
    quality: Mapping[str, Any] | None = None,
    videos: Mapping[str, VideoRef] | None = None,
) -> EpisodeInput:
    """An episode from a RobotMotion npz and its label npz; the files' sha256 join the lineage (``files``).
    Each file is read once and parsed from those bytes, so its sha256 is of exactly the bytes used (a file rewritten
    meanwhile cannot be published under another content's hash).
    ``videos``: camera -> video recorded with the capture (see :class:`EpisodeInput`).

    Raises:
        EpisodeInputError: a file is missing/unreadable or breaks its contract (naming the file).
    """
    robot_path, label_path = Path(robot_path), Path(label_path)
    for p in (robot_path, label_path):
        if not p.is_file():
            raise EpisodeInputError(f"{p}: no such file")
    try:
        robot_bytes, robot_sha = read_hashed(robot_path)
        label_bytes, label_sha = read_hashed(label_path)
    except OSError as exc:
        raise EpisodeInputError(f"{exc.filename or robot_path}: cannot read: {exc.strerror or exc}") from None
    try:
        motion = RobotMotion.load(robot_path, robot_bytes)
    except WbdataError as exc:
        raise EpisodeInputError(f"{robot_path}: {exc}") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise EpisodeInputError(f"{robot_path}: cannot read as a RobotMotion npz: {exc}") from None
    try:
        labels = Labels.load(label_path, label_bytes)
    except WbdataError as exc:
        raise EpisodeInputError(str(exc)) from None
    files = {
        "robot_motion": {"name": robot_path.name, "sha256": robot_sha},
        "labels": {"name": label_path.name, "sha256": label_sha},
    }
    return EpisodeInput(
        episode_id=episode_id or robot_path.stem,
        motion=motion,
        labels=labels,
        task=task,
        lineage={**dict(lineage or {}), "files": files},
        source_format=source_format,
        quality=quality,
        videos=dict(videos or {}),
    )


def _sidecar(path: Path) -> dict[str, Any]:
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise EpisodeInputError(f"{path}: unreadable episode sidecar: {exc}") from None
    if not isinstance(data, dict):
        raise EpisodeInputError(f"{path}: expected a JSON object")
    unknown = set(data) - {"episode_id", "task", "lineage", "source_format", "quality"}
    if unknown:
        raise EpisodeInputError(
            f"{path}: key '{sorted(unknown)[0]}': unknown (known: episode_id, task, lineage, source_format, quality)"
        )
    return data


def episode_files(directory: str | Path) -> list[tuple[Path, Path, Path]]:
    """(robot npz, label npz, sidecar json) triples of a directory of explicit episode files, sorted by name.

    Layout: ``<stem>.labels.npz`` (a label file) beside ``<stem>.npz`` or ``<stem>.robot.npz`` (its RobotMotion) and
    optionally ``<stem>.episode.json`` (``{"task", "episode_id", "lineage", "source_format", "quality"}``).

    Raises:
        EpisodeInputError: not a directory, no label file, or a label file without its motion.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise EpisodeInputError(f"{directory}: not a directory")
    triples = []
    for label_path in sorted(directory.glob(f"*{LABELS_SUFFIX}")):
        stem = label_path.name[: -len(LABELS_SUFFIX)]
        candidates = [directory / f"{stem}.npz", directory / f"{stem}.robot.npz"]
        robot = next((c for c in candidates if c.is_file()), None)
        if robot is None:
            raise EpisodeInputError(
                f"{label_path}: no robot motion beside it ({candidates[0].name} or {candidates[1].name})"
            )
        triples.append((robot, label_path, directory / f"{stem}{SIDECAR_SUFFIX}"))
    if not triples:
        raise EpisodeInputError(f"{directory}: no episode files (<stem>{LABELS_SUFFIX} + <stem>.npz)")
    return triples


def episodes_from_dir(directory: str | Path, *, task: str = "") -> Iterator[EpisodeInput]:
    """Episodes of a directory of explicit files (:func:`episode_files`), loaded one at a time.

    Args:
        task: task string of episodes whose sidecar names none.
    """
    for robot, labels, sidecar in episode_files(directory):
        extra = _sidecar(sidecar)
        stem = labels.name[: -len(LABELS_SUFFIX)]
        yield load_episode(
            robot,
            labels,
            episode_id=extra.get("episode_id", stem),
            task=extra.get("task", task),
            lineage=extra.get("lineage"),
            source_format=extra.get("source_format", "unknown"),
            quality=extra.get("quality"),
        )


def episode_inputs(items: Iterable[Any]) -> Iterator[EpisodeInput]:
    """The episodes of ``items``, one at a time: an EpisodeInput as it is; a ``(motion, labels)`` or ``(motion,
    labels, task)`` tuple of objects in memory (e.g. a :class:`wbdata.labels.LabelResult`) as the episode
    ``episode-NNNNNN`` (N = its position in ``items``).

    Raises:
        EpisodeInputError: an item of another kind (naming its position), or labels that do not match the motion.
    """
    for index, item in enumerate(items):
        if isinstance(item, EpisodeInput):
            yield item
        elif isinstance(item, tuple) and len(item) in (2, 3):
            motion, labels, *task = item
            yield EpisodeInput(f"episode-{index:06d}", motion, labels, task=task[0] if task else "")
        else:
            raise EpisodeInputError(
                f"episode {index}: expected an EpisodeInput or a (RobotMotion, Labels[, task]) tuple, "
                f"found {type(item).__name__}"
            )


def at_rate(episodes: Iterable[EpisodeInput], fps: float) -> Iterator[EpisodeInput]:
    """The episodes, refusing one whose labels are not at ``fps`` Hz (naming it)."""
    for episode in episodes:
        if abs(episode.labels.fps - fps) > 1e-9 * fps:
            raise EpisodeInputError(
                f"episode '{episode.episode_id}': labelled at {episode.labels.fps:g} fps, not "
                f"--fps {fps:g} (label it with `wbdata label-uwbc --fps {fps:g}`)"
            )
        yield episode
