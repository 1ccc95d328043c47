"""One episode to publish: a RobotMotion, its UWBC label arrays, a task string and its lineage.

The label arrays follow the contract of ``wbdata label-uwbc`` (its ``OUT.npz``; see ``wbdata/uwbc/io.py``). Only the
keys the dataset needs are read, so a label file from any labeller that keeps the contract publishes:

=========================  ===============  ===============================================================
``uwbc``                   (T, 56) float    UWBC labels (slot names and units: ``schemas/uwbc/uwbc1.yaml``)
``uwbc_valid``             (T, 56) bool     per-slot validity
``mask_<profile>``         (56,) bool       slots the profile consumes AND the motion provides
``manipulation``           (T, M) float     14 arm joint targets (rad, SDK 15..28), then the hand's joints
``manipulation_names``     (M,) str
``gate``                   (T,) float       coordination gate g(t) in [0, 1]; NaN where not computed
``fps``                    ()  float        Hz, equal to the motion's
optional:
``manipulation_valid``     (T, M) bool
``residuals_<profile>``    (T, R) float     residual slots [56 - R, 56) as that profile derives them
``residuals_valid_<profile>`` (T, R) bool   (both present for every profile with a mask in label files since 0.1)
``gate_valid``             (T,) bool        default: where ``gate`` is finite
``gate_g_arm``, ``gate_c_arm``, ``gate_c_ref_arm``  (T, 2) float (arm 0 = left); c in m/s
``slot_names`` / ``uwbc_names``  (56,) str  checked against the slot table
=========================  ===============  ===============================================================
plus the JSON metadata record (spec and profile hashes, residual sources, gate parameters), kept as ``meta``.

Episodes are built lazily (:func:`episodes_from_dir` yields one at a time), so publishing holds one episode in memory.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zipfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterator, Mapping

import numpy as np

from wbdata.dataset.errors import EpisodeInputError
from wbdata.errors import WbdataError
from wbdata.io import load_npz_safe, read_hashed
from wbdata.motion import RobotMotion, VideoRef

#: The gate parts a label file may carry (``gate_<part>``, (T, 2), arm 0 = left).
GATE_PARTS = ("g_arm", "c_arm", "c_ref_arm")
LABELS_SUFFIX = ".labels.npz"
SIDECAR_SUFFIX = ".episode.json"


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def _checked(source: str, key: str, value: Any, kinds: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as an array whose dtype kind is in ``kinds`` ('f' float, 'b' bool, 'U' str) and whose shape matches
    (None = any length); raises EpisodeInputError naming the source and key."""
    arr = np.asarray(value)
    if arr.dtype.kind not in kinds:
        raise EpisodeInputError(f"{source}: key '{key}': expected dtype kind {kinds!r}, found {arr.dtype}")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise EpisodeInputError(f"{source}: key '{key}': expected shape {want}, found {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class EpisodeLabels:
    """The UWBC label arrays of one episode (module docstring); validated on construction.

    Attributes:
        uwbc: (T, D) float32 UWBC labels (D = 56 for uwbc-1), units per slot.
        uwbc_valid: (T, D) bool.
        masks: profile -> (D,) bool.
        manipulation: (T, M) float32.
        manipulation_names: (M,) column names.
        gate: (T,) float32, NaN where not computed.
        fps: Hz.
        manipulation_valid: (T, M) bool, or None when the file has none.
        gate_valid: (T,) bool (default: where ``gate`` is finite).
        gate_parts: part name (``g_arm``, ``c_arm``, ``c_ref_arm``) -> (T, 2) float32; empty without a gate.
        residuals: profile -> (T, R) float32, the residual slots (the last R of D) as that profile derives them;
            empty for a label file without them.
        residuals_valid: profile -> (T, R) bool.
        slot_names: (D,) names the labeller wrote, or () when the file has none.
        meta: the label file's JSON metadata (spec/profile hashes, residual sources, gate parameters, ...).
        source: where the arrays came from (a path, or a description), for error messages.
    """

    uwbc: np.ndarray
    uwbc_valid: np.ndarray
    masks: Mapping[str, np.ndarray]
    manipulation: np.ndarray
    manipulation_names: tuple[str, ...]
    gate: np.ndarray
    fps: float
    manipulation_valid: np.ndarray | None = None
    gate_valid: np.ndarray | None = None
    gate_parts: Mapping[str, np.ndarray] = field(default_factory=dict)
    residuals: Mapping[str, np.ndarray] = field(default_factory=dict)
    residuals_valid: Mapping[str, np.ndarray] = field(default_factory=dict)
    slot_names: tuple[str, ...] = ()
    meta: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<labels>"

    def __post_init__(self) -> None:
        src, set_ = self.source, object.__setattr__
        uwbc = _checked(src, "uwbc", self.uwbc, "f", (None, None)).astype(np.float32, copy=False)
        num_frames, dim = uwbc.shape
        set_(self, "uwbc", _frozen(uwbc))
        set_(self, "uwbc_valid", _frozen(_checked(src, "uwbc_valid", self.uwbc_valid, "b", (num_frames, dim))))
        masks = {str(k): _frozen(_checked(src, f"mask_{k}", v, "b", (dim,))) for k, v in self.masks.items()}
        set_(self, "masks", MappingProxyType(masks))
        manip = _checked(src, "manipulation", self.manipulation, "f", (num_frames, None)).astype(np.float32, copy=False)
        set_(self, "manipulation", _frozen(manip))
        names = tuple(str(n) for n in self.manipulation_names)
        if len(names) != manip.shape[1]:
            raise EpisodeInputError(f"{src}: key 'manipulation_names': {len(names)} names for {manip.shape[1]} columns")
        set_(self, "manipulation_names", names)
        if self.manipulation_valid is not None:
            set_(
                self,
                "manipulation_valid",
                _frozen(_checked(src, "manipulation_valid", self.manipulation_valid, "b", manip.shape)),
            )
        gate = _checked(src, "gate", self.gate, "f", (num_frames,)).astype(np.float32, copy=False)
        set_(self, "gate", _frozen(gate))
        gate_valid = np.isfinite(gate) if self.gate_valid is None else self.gate_valid
        set_(self, "gate_valid", _frozen(_checked(src, "gate_valid", gate_valid, "b", (num_frames,))))
        parts = {}
        for name, value in self.gate_parts.items():
            if name not in GATE_PARTS:
                raise EpisodeInputError(f"{src}: key 'gate_{name}': unknown gate part (known: {', '.join(GATE_PARTS)})")
            parts[name] = _frozen(_checked(src, f"gate_{name}", value, "f", (num_frames, 2)).astype(np.float32))
        set_(self, "gate_parts", MappingProxyType(parts))
        if set(self.residuals) != set(self.residuals_valid):
            raise EpisodeInputError(f"{src}: residuals and residuals_valid name different profiles")
        residuals, residuals_valid = {}, {}
        for name in sorted(self.residuals):
            res = _checked(src, f"residuals_{name}", self.residuals[name], "f", (num_frames, None))
            if res.shape[1] > dim:
                raise EpisodeInputError(f"{src}: key 'residuals_{name}': {res.shape[1]} residual slots of {dim}")
            residuals[name] = _frozen(res.astype(np.float32, copy=False))
            residuals_valid[name] = _frozen(
                _checked(src, f"residuals_valid_{name}", self.residuals_valid[name], "b", res.shape)
            )
        set_(self, "residuals", MappingProxyType(residuals))
        set_(self, "residuals_valid", MappingProxyType(residuals_valid))
        fps = float(self.fps)
        if not math.isfinite(fps) or fps <= 0:
            raise EpisodeInputError(f"{src}: key 'fps': expected a positive rate, found {self.fps}")
        set_(self, "fps", fps)
        slot_names = tuple(str(n) for n in self.slot_names)
        if slot_names and len(slot_names) != dim:
            raise EpisodeInputError(f"{src}: key 'slot_names': {len(slot_names)} names for {dim} slots")
        set_(self, "slot_names", slot_names)
        set_(self, "meta", MappingProxyType(dict(self.meta)))

    @property
    def num_frames(self) -> int:
        return int(self.uwbc.shape[0])

    @property
    def residual_width(self) -> int:
        """R, the number of residual slots (the last R of D); 0 without per-profile residuals."""
        return next((int(r.shape[1]) for r in self.residuals.values()), 0)

    def for_dataset(self, profiles: tuple[str, ...], target_profile: str) -> "EpisodeLabels":
        """These labels as a dataset publishes them: ``uwbc`` / ``uwbc_valid`` with ``target_profile``'s own
        residual derivation in the residual slots, masks and residuals of exactly ``profiles`` (in name order).

        Raises:
            EpisodeInputError: a profile without a mask or residuals in these labels (naming it).
        """
        names = tuple(sorted(profiles))
        if target_profile not in names:
            raise EpisodeInputError(
                f"{self.source}: target profile '{target_profile}' is not one of the dataset's "
                f"profiles ({', '.join(names)})"
            )
        for name in names:
            if name not in self.masks or name not in self.residuals:
                have = ", ".join(sorted(set(self.masks) & set(self.residuals))) or "none"
                raise EpisodeInputError(
                    f"{self.source}: no mask for profile '{name}' or no residuals (the labels "
                    f"have: {have}); label it with that profile"
                )
        start = self.uwbc.shape[1] - self.residual_width
        uwbc, valid = self.uwbc.copy(), self.uwbc_valid.copy()
        uwbc[:, start:], valid[:, start:] = self.residuals[target_profile], self.residuals_valid[target_profile]
        return dataclasses.replace(
            self,
            uwbc=uwbc,
            uwbc_valid=valid,
            masks={n: self.masks[n] for n in names},
            residuals={n: self.residuals[n] for n in names},
            residuals_valid={n: self.residuals_valid[n] for n in names},
            meta={**dict(self.meta), "target_profile": target_profile},
        )

    @cached_property
    def profile_residuals(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(T, P*R) float32 values and bool validity: every profile's residual slots side by side, profiles in name
        order (the ``label.uwbc_residuals`` column); None without per-profile residuals. Computed once: both the
        values and the validity feature read it."""
        if not self.residuals:
            return None
        names = sorted(self.residuals)
        return (
            np.concatenate([self.residuals[n] for n in names], axis=1),
            np.concatenate([self.residuals_valid[n] for n in names], axis=1),
        )


def read_label_file(path: str | Path, data: bytes | None = None) -> EpisodeLabels:
    """Read a label npz (module docstring) without ever unpickling; from ``data``, the file's bytes already read,
    when given (``path`` then only names the file).

    Raises:
        EpisodeInputError: unreadable file, a missing key, or a key of the wrong shape/dtype (naming file and key).
    """
    path = Path(path)
    try:
        arrays, meta = load_npz_safe(path if data is None else data)
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise EpisodeInputError(f"{path}: cannot read as a label npz: {exc}") from None
    for key in ("uwbc", "uwbc_valid", "manipulation", "manipulation_names", "gate", "fps"):
        if key not in arrays:
            raise EpisodeInputError(f"{path}: key '{key}': missing (not a `wbdata label-uwbc` file?)")
    names = arrays.get("slot_names", arrays.get("uwbc_names"))
    return EpisodeLabels(
        uwbc=arrays["uwbc"],
        uwbc_valid=arrays["uwbc_valid"],
        masks={k[len("mask_") :]: v for k, v in arrays.items() if k.startswith("mask_")},
        manipulation=arrays["manipulation"],
        manipulation_names=tuple(_checked(str(path), "manipulation_names", arrays["manipulation_names"], "U", (None,))),
        gate=arrays["gate"],
        fps=float(_checked(str(path), "fps", arrays["fps"], "fiu", ())),
        manipulation_valid=arrays.get("manipulation_valid"),
        gate_valid=arrays.get("gate_valid"),
        gate_parts={p: arrays[f"gate_{p}"] for p in GATE_PARTS if f"gate_{p}" in arrays},
        residuals={
            k[len("residuals_") :]: v
            for k, v in arrays.items()
            if k.startswith("residuals_") and not k.startswith("residuals_valid_")
        },
        residuals_valid={
            k[len("residuals_valid_") :]: v for k, v in arrays.items() if k.startswith("residuals_valid_")
        },
        slot_names=() if names is None else tuple(_checked(str(path), "slot_names", names, "U", (None,))),
        meta=meta,
        source=str(path),
    )


@dataclass(frozen=True, eq=False)
class EpisodeInput:
    """Everything the writer needs for one episode.

    Attributes:
        episode_id: stable identifier of the episode across versions (e.g. ``<capture_id>/<segment>``); the diff of
            two versions matches episodes by it.
        motion: the reference robot motion (G1, SDK joint order, Z-up world, uniform ``fps``).
        labels: its UWBC label arrays (same frame count and rate).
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
    """

    episode_id: str
    motion: RobotMotion
    labels: EpisodeLabels
    task: str = ""
    lineage: Mapping[str, Any] = field(default_factory=dict)
    source_format: str = "unknown"
    quality: Mapping[str, Any] | None = None
    videos: Mapping[str, VideoRef] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"episode '{self.episode_id}'"
        if not isinstance(self.episode_id, str) or not self.episode_id:
            raise EpisodeInputError(f"episode_id: expected a non-empty string, found {self.episode_id!r}")
        if not isinstance(self.motion, RobotMotion):
            raise EpisodeInputError(f"{where}: motion: expected a RobotMotion, found {type(self.motion).__name__}")
        if not isinstance(self.labels, EpisodeLabels):
            raise EpisodeInputError(f"{where}: labels: expected EpisodeLabels, found {type(self.labels).__name__}")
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
    labels = read_label_file(label_path, label_bytes)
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
