"""PICO 4 Ultra / XRoboToolkit recorded tracking files (``trackingData_YYYYMMDD_HHMMSS.txt``) -> HumanMotion.

The file (written by the XRoboToolkit Unity client; contract in ``schemas/capture/pico.yaml``) is JSON lines:

- line 1, the header ``{"notice", "timeStampNs", "cameraExtrinsics", "cameraIntrinsics"}``: the time (ns, Unix
  epoch) and camera parameters at the first frame of the video recorded beside it;
- every later line, one frame: ``{"predictTime", "appState", "Head": {"pose", "status"}, "Controller": {"left",
  "right"}, "Hand": {"leftHand", "rightHand"}, "Body": {"joints": [{"p", "t", "va", "wva"} x 24]} | "Motion":
  {"joints": [{"p", "va", "wva", "sn"}], "len"}, "timeStampNs", "Input"}``.
  Every pose is a string ``"x,y,z,qx,qy,qz,qw"`` (metres, scalar-last quaternion). Hands carry ``isActive``,
  ``count``, ``scale`` and ``HandJointLocations: [{"p", "s", "r"} x 26]`` (OpenXR joint order).

Only poses and ``timeStampNs`` are used: velocities/accelerations (``va``, ``wva``) are packed inconsistently
between versions (derive them by finite differences), ``predictTime`` is the display clock.

Conversions (``schemas/capture/frames.yaml``, convention ``openxr``: right-handed, Y up, +Z back; M is its
``world_to_wbdata``, C its ``canonical_to_joint_rest``):

- positions (body, hands, devices): ``p_wbdata = M @ p_source`` (Z-up world; the source's forward -Z becomes +x).
- body joint orientations: ``R_wbdata = M @ R_source @ C``, the canonical joint frame of ``wbdata/motion.py``
  (x forward, y left, z up in T-pose), because PICO body joint frames in T-pose are +X right, +Y up, +Z back.
- hand joint and device orientations: ``R_wbdata = M @ R_source``, the source's own frame re-expressed in the
  Z-up world: column 0 of the matrix is the frame's +X (right), column 1 its +Y (up; the back of the hand for hand
  joints), column 2 its +Z (back). The headset looks along -column 2; a hand joint's bone points along -column 2.
- ``config.pico_handedness == "left"`` mirrors Z first (z -> -z, quaternion (x, y, z, w) -> (-x, -y, z, w)).
  Either way the result is checked against anatomy: Left_Hip must lie on the subject's left, with forward the
  direction of the feet (ankle -> foot) and up world +z; a mirrored capture is rejected naming ``pico_handedness``.

Timeline (``wbdata/capture/resample.py``): ``timeStampNs`` -> seconds; repeated timestamps are dropped (first
kept), a backwards step is an error naming the line, gaps longer than ``max_gap_s`` split the capture (or reject
it, by ``gap_policy``), segments shorter than ``min_segment_s`` are dropped; every segment is resampled to
``target_fps`` (or ``default_fps_unfixed_rate``): positions linearly, rotations by SLERP. Each segment is one
HumanMotion, in time order.

Tracking losses (recorded as repairs, never silent): a frame without a solved body (no ``Body``, an empty joint
list, or every joint position zero) or with a frozen body (bit-identical to the previous frame in a run lasting more
than ``frozen_after_s``; the run's first frame stays valid) is invalid: ``frame_valid`` False, its pose held from the
last valid frame (the first valid one before any). More than ``max_invalid_fraction`` invalid frames rejects the
capture. An inactive hand has ``hand_active`` False and holds its last active pose (nothing is invented); an
untracked device has ``valid`` False and holds its last tracked pose. A truncated last line (a recording killed
mid-write) is dropped; any other malformed line is an error naming the line.

Video: an ``.mp4`` beside the file (``<stem>.mp4``, or the Unity client's ``CameraRecord_<stamp>.mp4`` for
``trackingData_<stamp>.txt``) becomes ``HumanMotion.video``. The header stamps the video's first frame, so
``offset_s = (timeStampNs of the segment's first sample - header timeStampNs) * 1e-9`` (without a header: from the
first frame line, and noted).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import orjson

from wbdata.capture.anthropometry import estimate_subject_height_m
from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.frames import FrameConvention, frame_convention
from wbdata.capture.limits import check_count, check_positions
from wbdata.capture.resample import SourceLabels, TimelinePlan, hold_fill, plan_timeline, resample_uniform
from wbdata.errors import CaptureError, MotionValidationError, SchemaError
from wbdata.io import sha256_file
from wbdata.motion import HumanMotion, PoseTrack, VideoRef
from wbdata.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from wbdata.schema import load_schema
from wbdata.skeleton import Skeleton, hand26, load_skeleton, smpl24

_REL = "capture/pico.yaml"
_HEADER_KEYS = ("notice", "cameraExtrinsics", "cameraIntrinsics")
_FRAME_KEYS = ("Body", "Motion", "Head", "Hand", "Controller", "predictTime")
_HANDS = ("leftHand", "rightHand")
_CONTROLLERS = ("left", "right")
_IDENTITY_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
_IDENTITY_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])


# ---- the format contract ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PicoFormat:
    """``schemas/capture/pico.yaml``, validated (see the file for the meaning of each field)."""

    convention: FrameConvention
    body: Skeleton
    hand: Skeleton
    timestamp_unit_s: float
    head_status_tracked_mask: int
    quat_norm_tolerance: float
    units: dict[str, tuple[float, float]]
    handedness_min_agreement: float
    min_foot_vector_m: float
    video_candidates: tuple[str, ...]
    devices: dict[str, str]


def _get(data: dict, dotted: str, typ: type | tuple[type, ...]) -> Any:
    """``data["a"]["b"]`` for "a.b", type-checked; SchemaError naming the dotted key."""
    value: Any = data
    for part in dotted.split("."):
        if not isinstance(value, dict) or part not in value:
            raise SchemaError(_REL, dotted, "missing")
        value = value[part]
    if isinstance(value, bool) and typ is not bool or not isinstance(value, typ):
        raise SchemaError(_REL, dotted, f"expected {getattr(typ, '__name__', typ)}, found {value!r}")
    return value


def _positive(data: dict, dotted: str, typ: type | tuple[type, ...] = (int, float)) -> Any:
    value = _get(data, dotted, typ)
    if value <= 0:
        raise SchemaError(_REL, dotted, f"expected a positive number, found {value!r}")
    return value


def _range(data: dict, dotted: str) -> tuple[float, float]:
    value = _get(data, dotted, list)
    if not (len(value) == 2 and all(isinstance(v, (int, float)) for v in value) and 0 < value[0] < value[1]):
        raise SchemaError(_REL, dotted, f"expected [low, high] with 0 < low < high, found {value!r}")
    return float(value[0]), float(value[1])


@lru_cache(maxsize=1)
def pico_format() -> PicoFormat:
    """Load and validate ``schemas/capture/pico.yaml``."""
    data = load_schema(_REL, "wbdata.pico_format")
    body = load_skeleton(_get(data, "body_skeleton", str))
    hand = load_skeleton(_get(data, "hand_skeleton", str))
    if body.joint_names != smpl24().joint_names:
        raise SchemaError(_REL, "body_skeleton", "must list the SMPL-24 joints of HumanMotion, in order")
    if hand.joint_names != hand26().joint_names:
        raise SchemaError(_REL, "hand_skeleton", "must list the 26 OpenXR hand joints of HumanMotion, in order")
    if _positive(data, "values_per_pose", int) != 7:
        raise SchemaError(_REL, "values_per_pose", "pose strings are x,y,z,qx,qy,qz,qw: expected 7")
    agreement = _positive(data, "handedness.min_agreement")
    if agreement > 1:
        raise SchemaError(_REL, "handedness.min_agreement", f"expected a fraction in (0, 1], found {agreement!r}")
    candidates = _get(data, "video.candidates", list)
    if not candidates or not all(isinstance(c, str) and c for c in candidates):
        raise SchemaError(_REL, "video.candidates", "expected a non-empty list of file name patterns")
    devices = {
        k: _get(data, f"devices.{k}", str) for k in ("head", "left_controller", "right_controller", "tracker_prefix")
    }
    return PicoFormat(
        convention=frame_convention(_get(data, "world_convention", str)),
        body=body,
        hand=hand,
        timestamp_unit_s=float(_positive(data, "timestamp_unit_s")),
        head_status_tracked_mask=int(_positive(data, "head_status_tracked_mask", int)),
        quat_norm_tolerance=float(_positive(data, "quat_norm_tolerance")),
        units={k: _range(data, f"units.{k}") for k in ("metres", "centimetres", "millimetres")},
        handedness_min_agreement=float(agreement),
        min_foot_vector_m=float(_positive(data, "handedness.min_foot_vector_m")),
        video_candidates=tuple(candidates),
        devices=devices,
    )


# ---- parsing -----------------------------------------------------------------------------------------------------
@dataclass
class RawRecording:
    """Everything parsed from one file, in source units and world (before any conversion).

    Pose arrays hold ``x, y, z, qx, qy, qz, qw`` (m, scalar-last) in the source world; where a pose is absent or
    untrusted they hold zeros and the identity quaternion.

    Attributes:
        sha256: hex digest of the file.
        header: the header line, or None when the file has none.
        lines: (F,) 1-based line number of each frame line.
        timestamps_ns: (F,) int64 ``timeStampNs``.
        body: (F, 24, 7); body_present: (F,) frames with 24 solved joints.
        hands: (F, 2, 26, 7) (left, right), None when no frame has a ``Hand`` entry; hand_active: (F, 2).
        head: (F, 7); head_valid: (F,); head_seen: some frame has a ``Head`` pose.
        controllers: (F, 2, 7) (left, right); controller_valid: (F, 2); controller_seen: (left, right) some frame
            has that controller's pose.
        trackers: serial number -> ((F, 7) poses, (F,) present) of Motion-mode trackers.
        motion_frames: number of frames with a ``Motion`` entry.
        repairs: notes of what the parser repaired (a dropped truncated last line).
    """

    sha256: str
    header: dict | None
    lines: np.ndarray
    timestamps_ns: np.ndarray
    body: np.ndarray
    body_present: np.ndarray
    hands: np.ndarray | None
    hand_active: np.ndarray | None
    head: np.ndarray
    head_valid: np.ndarray
    head_seen: bool
    controllers: np.ndarray
    controller_valid: np.ndarray
    controller_seen: tuple[bool, bool]
    trackers: dict[str, tuple[np.ndarray, np.ndarray]]
    motion_frames: int
    repairs: list[str] = field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return int(self.lines.shape[0])


#: Frames the parser allocates before it grows (its arrays double as frames arrive).
_INITIAL_CAPACITY = 1024
#: timeStampNs bound: ns since the epoch stay below 2^62 until the year 2116, and differences never overflow int64.
_MAX_TIMESTAMP = 1 << 62


def _identity_poses(*shape: int) -> np.ndarray:
    return np.tile(np.asarray(_IDENTITY_POSE), (*shape, 1))


class _Deferred(NamedTuple):
    """Pose strings queued by _FrameParser: ``deferred_poses[start:start + count]`` go to group ``group`` of
    array ``target``; ``line``/``frame`` locate them, ``name(i)`` names pose i in errors."""

    target: str
    group: int
    start: int
    count: int
    line: int
    frame: int
    name: Callable[[int], str]


# Characters of plain decimal numbers and their separator. float() and np.loadtxt (numpy's textreading
# conversions.c) both parse a value with Python's PyOS_string_to_double and require all of it to be consumed; they
# differ only outside this set (float() also takes surrounding whitespace, '_' between digits and non-ASCII
# digits), so on this set they accept the same values and give the same doubles.
_PLAIN_NUMBER_BYTES = b"0123456789+-.eE,"


def _plain_pose_values(poses: list[Any]) -> np.ndarray | None:
    """(N, 7) float64 of N pose strings ``"x,y,z,qx,qy,qz,qw"`` in one call, or None when any pose is not a
    string of 7 plain decimal numbers (the caller then checks and converts value by value, naming the bad one).

    np.loadtxt over the list instead of ``float()`` per value: one C loop over the file, ~3x faster
    (benchmarks/ingest.py). Any pose it cannot vouch for sends the whole file down the exact path.
    """
    try:
        text = ",".join(poses)
    except TypeError:
        return None
    if text.count(",") != 7 * len(poses) - 1 or text.encode("utf-8", "surrogatepass").translate(
        None, _PLAIN_NUMBER_BYTES
    ):
        return None
    try:
        values = np.loadtxt(poses, dtype=np.float64, delimiter=",", comments=None, ndmin=2)
    except ValueError:
        return None
    # loadtxt skips empty rows and takes its column count from the first row: insist on N rows of 7
    return values if values.shape == (len(poses), 7) else None


class _FrameParser:
    """Fills preallocated arrays line by line (one instance per file).

    The structure of each line is checked as it is read; its pose strings are queued (``defer``) and checked and
    converted for the whole file at once (``flush``): ``float()`` per value was ~70% of a read. Errors stay those
    of a line-by-line conversion: a queued pose's error is raised before any error found on a later line.
    """

    def __init__(self, path: Path, capacity: int, fmt: PicoFormat):
        self.path = path
        self.num_body = fmt.body.num_joints
        self.num_hand = fmt.hand.num_joints
        self.head_mask = fmt.head_status_tracked_mask
        self.count = 0
        self.lines = np.zeros(capacity, np.int64)
        self.ts = np.zeros(capacity, np.int64)
        self.body = _identity_poses(capacity, self.num_body)
        self.body_present = np.zeros(capacity, bool)
        self.hands = _identity_poses(capacity, 2, self.num_hand)
        self.hand_active = np.zeros((capacity, 2), bool)
        self.hand_seen = False
        self.head = _identity_poses(capacity)
        self.head_valid = np.zeros(capacity, bool)
        self.head_seen = False
        self.controllers = _identity_poses(capacity, 2)
        self.controller_valid = np.zeros((capacity, 2), bool)
        self.controller_seen = [False, False]
        self.tracker_rows: dict[str, list[tuple[int, int, str, str]]] = {}
        self.motion_frames = 0
        # queued pose strings, in file order, and where each run of them goes (flush)
        self.deferred_poses: list[str] = []
        self.deferred: list[_Deferred] = []
        self.body_name = lambda i: f"Body.joints[{i}].p"
        self.hand_names = [lambda i, key=key: f"Hand.{key}.HandJointLocations[{i}].p" for key in _HANDS]
        self.head_name = lambda i: "Head.pose"
        self.controller_names = [lambda i, key=key: f"Controller.{key}.pose" for key in _CONTROLLERS]

    #: per-frame arrays (name -> fill: "pose" for identity poses, else zeros); grown together by ``_grow``.
    _FRAME_ARRAYS = (
        "lines",
        "ts",
        "body",
        "body_present",
        "hands",
        "hand_active",
        "head",
        "head_valid",
        "controllers",
        "controller_valid",
    )

    def _grow(self, need: int) -> None:
        """Make room for ``need`` frames (capacity doubles): memory follows the frames parsed so far, never the
        line count of the file (a file of tiny lines must not preallocate KBs of poses per line)."""
        capacity = self.lines.shape[0]
        if need <= capacity:
            return
        new_capacity = max(need, 2 * capacity)
        for name in self._FRAME_ARRAYS:
            old = getattr(self, name)
            shape = (new_capacity, *old.shape[1:])
            new = (
                _identity_poses(*shape[:-1])
                if old.dtype == np.float64 and old.shape[-1] == 7
                else np.zeros(shape, old.dtype)
            )
            new[:capacity] = old
            setattr(self, name, new)

    def error(self, line: int, reason: str, field: str | None = None, frame: int | None = None) -> CaptureError:
        return CaptureError(
            self.path, f"line {line}: {reason}", frame=self.count if frame is None else frame, field=field
        )

    def pose_list(self, items: Any, line: int, where: str) -> list[str]:
        """The ``p`` entry of every item of a joint list (not yet checked to be a pose string: check_poses)."""
        try:
            return [item["p"] for item in items]
        except (KeyError, TypeError):
            for i, item in enumerate(items):
                if not isinstance(item, dict) or "p" not in item:
                    raise self.error(line, f"{where}[{i}] has no pose string 'p'", f"{where}[{i}].p") from None
            raise

    def check_poses(self, poses: list[Any], line: int, name: Callable[[int], str], frame: int | None = None) -> None:
        """Each pose is a string of 7 comma-separated values; ``name(i)`` names pose i in errors."""
        for i, p in enumerate(poses):
            if not isinstance(p, str):
                raise self.error(line, f"pose is a {type(p).__name__}, expected a string", name(i), frame)
            if p.count(",") != 6:
                raise self.error(
                    line, f"pose has {p.count(',') + 1} values, expected 7 (x,y,z,qx,qy,qz,qw)", name(i), frame
                )

    def pose_strings(self, items: Any, line: int, where: str) -> list[str]:
        """The ``p`` string of every entry of a joint list, each checked to hold 7 comma-separated values."""
        poses = self.pose_list(items, line, where)
        self.check_poses(poses, line, lambda i: f"{where}[{i}].p")
        return poses

    def check_numbers(self, poses: list[str], line: int, name: Callable[[int], str], frame: int | None = None) -> None:
        """Every value of checked pose strings is a number (``float()`` accepts it)."""
        for i, p in enumerate(",".join(poses).split(",")):
            try:
                float(p)
            except ValueError:
                raise self.error(line, f"value {p!r} is not a number", name(i // 7), frame) from None

    def fill(self, target: np.ndarray, poses: list[str], line: int, name: Callable[[int], str]) -> None:
        """Parse checked pose strings into ``target`` (n, 7) or (7,); ``name(i)`` names pose i in errors."""
        try:
            target.reshape(-1)[:] = list(map(float, ",".join(poses).split(",")))
        except ValueError:
            self.check_numbers(poses, line, name)
            raise

    # -- deferred pose strings (one bulk conversion per file)
    def defer(self, target: str, group: int, poses: list[Any], line: int, name: Callable[[int], str]) -> None:
        """Queue ``poses`` (the n pose strings of group ``group`` of ``target``) for flush."""
        self.deferred.append(_Deferred(target, group, len(self.deferred_poses), len(poses), line, self.count, name))
        self.deferred_poses += poses

    def deferred_error(self) -> CaptureError | None:
        """The first error among the queued poses, in file order (the one a line-by-line conversion meets first)."""
        for d in self.deferred:
            poses = self.deferred_poses[d.start : d.start + d.count]
            try:
                self.check_poses(poses, d.line, d.name, d.frame)
                self.check_numbers(poses, d.line, d.name, d.frame)
            except CaptureError as exc:
                return exc
        return None

    def flush(self) -> None:
        """Check and convert every queued pose string into its array; raises the first error in file order."""
        if not self.deferred:
            return
        values = _plain_pose_values(self.deferred_poses)
        if values is None:  # not plain decimal text, or a malformed pose: the exact per-value path
            error = self.deferred_error()
            if error is not None:
                raise error
            values = np.array(list(map(float, ",".join(self.deferred_poses).split(","))), np.float64).reshape(-1, 7)
        # target -> (its poses as rows of 7, poses per group): group g of target holds rows g*n .. g*n + n - 1
        targets = {
            "body": (self.body, self.num_body),
            "hands": (self.hands, self.num_hand),
            "head": (self.head, 1),
            "controllers": (self.controllers, 1),
        }
        for target, (array, size) in targets.items():
            rows = [(d.group, d.start) for d in self.deferred if d.target == target]
            if rows:
                groups, starts = np.asarray(rows, np.int64).T
                offsets = np.arange(size)
                array.reshape(-1, 7)[(groups[:, None] * size + offsets).ravel()] = values[
                    (starts[:, None] + offsets).ravel()
                ]
        self.deferred_poses, self.deferred = [], []

    # -- one frame line
    def add(self, line: int, obj: Any) -> None:
        if not isinstance(obj, dict):
            raise self.error(line, f"expected a JSON object, found {type(obj).__name__}")
        ts = obj.get("timeStampNs")
        if isinstance(ts, float) and ts.is_integer():
            ts = int(ts)
        if not isinstance(ts, int) or isinstance(ts, bool):
            raise self.error(
                line, "timeStampNs " + ("missing" if ts is None else f"{ts!r} is not an integer (ns)"), "timeStampNs"
            )
        if not 0 <= ts < _MAX_TIMESTAMP:
            shown = f"{ts}" if abs(ts) < 10**30 else f"{float(ts):.4g}"  # a 300-digit integer is not one line
            raise self.error(line, f"timeStampNs {shown} is outside [0, 2^62) ns", "timeStampNs")
        k = self.count
        self._grow(k + 1)
        self.lines[k] = line
        self.ts[k] = ts
        self._body(k, line, obj.get("Body"))
        self._motion(k, line, obj.get("Motion"))
        self._hands(k, line, obj.get("Hand"))
        self._head(k, line, obj.get("Head"))
        self._controllers(k, line, obj.get("Controller"))
        self.count += 1

    def _body(self, k: int, line: int, body: Any) -> None:
        if body is None:
            return
        if not isinstance(body, dict):
            raise self.error(line, "Body is not an object", "Body")
        joints = body.get("joints")
        if not joints:  # the client writes an empty list until the body is calibrated: a tracking loss
            return
        if not isinstance(joints, list):
            raise self.error(line, "Body.joints is not a list", "Body.joints")
        if len(joints) != self.num_body:
            raise self.error(
                line, f"Body.joints has {len(joints)} joints, expected {self.num_body} (SMPL-24 order)", "Body.joints"
            )
        self.defer("body", k, self.pose_list(joints, line, "Body.joints"), line, self.body_name)
        self.body_present[k] = True

    def _motion(self, k: int, line: int, motion: Any) -> None:
        if motion is None:
            return
        self.motion_frames += 1
        joints = motion.get("joints") if isinstance(motion, dict) else None
        if not isinstance(joints, list):
            return
        for i, (joint, pose) in enumerate(zip(joints, self.pose_strings(joints, line, "Motion.joints"))):
            sn = str(joint.get("sn", "")).strip() or f"index{i}"
            self.tracker_rows.setdefault(sn, []).append((k, line, pose, f"Motion.joints[{i}].p"))

    def _hands(self, k: int, line: int, hand: Any) -> None:
        if hand is None:
            return
        if not isinstance(hand, dict):
            raise self.error(line, "Hand is not an object", "Hand")
        self.hand_seen = True
        for side, key in enumerate(_HANDS):
            entry = hand.get(key)
            if not isinstance(entry, dict) or not entry.get("isActive"):
                continue  # inactive or absent: nothing is trusted
            where = f"Hand.{key}.HandJointLocations"
            locations = entry.get("HandJointLocations")
            if not isinstance(locations, list) or len(locations) != self.num_hand:
                n = len(locations) if isinstance(locations, list) else 0
                raise self.error(line, f"active {key} has {n} joints, expected {self.num_hand}", where)
            self.defer("hands", 2 * k + side, self.pose_list(locations, line, where), line, self.hand_names[side])
            self.hand_active[k, side] = True

    def _head(self, k: int, line: int, head: Any) -> None:
        if not isinstance(head, dict) or not isinstance(head.get("pose"), str):
            return
        self.defer("head", k, [head["pose"]], line, self.head_name)
        self.head_seen = True
        status = head.get("status")
        self.head_valid[k] = not isinstance(status, int) or (status & self.head_mask) == self.head_mask

    def _controllers(self, k: int, line: int, ctrl: Any) -> None:
        if not isinstance(ctrl, dict):
            return
        for side, key in enumerate(_CONTROLLERS):
            entry = ctrl.get(key)
            if not isinstance(entry, dict) or not isinstance(entry.get("pose"), str):
                continue
            self.defer("controllers", 2 * k + side, [entry["pose"]], line, self.controller_names[side])
            self.controller_seen[side] = True
            # the enterprise SDK says hasPose false; otherwise an untracked controller reports a zero position
            self.controller_valid[k, side] = entry.get("hasPose", True) is not False

    def finish(self, sha256: str, header: dict | None, repairs: list[str]) -> RawRecording:
        self.flush()
        n = self.count
        trackers = {}
        for sn, rows in self.tracker_rows.items():
            poses, present = _identity_poses(n), np.zeros(n, bool)
            for k, line, pose, where in rows:
                self.count = k
                self.fill(poses[k], [pose], line, lambda i, where=where: where)
                present[k] = True
            trackers[sn] = (poses, present)
        controllers = self.controllers[:n].copy()
        return RawRecording(
            sha256=sha256,
            header=header,
            lines=self.lines[:n].copy(),
            timestamps_ns=self.ts[:n].copy(),
            body=self.body[:n].copy(),
            body_present=self.body_present[:n].copy(),
            hands=self.hands[:n].copy() if self.hand_seen else None,
            hand_active=self.hand_active[:n].copy() if self.hand_seen else None,
            head=self.head[:n].copy(),
            head_valid=self.head_valid[:n].copy(),
            head_seen=self.head_seen,
            controllers=controllers,
            controller_valid=self.controller_valid[:n] & np.any(controllers[..., :3] != 0.0, axis=-1),
            controller_seen=(self.controller_seen[0], self.controller_seen[1]),
            trackers=trackers,
            motion_frames=self.motion_frames,
            repairs=repairs,
        )


def _is_header(obj: Any) -> bool:
    return isinstance(obj, dict) and any(k in obj for k in _HEADER_KEYS) and not any(k in obj for k in _FRAME_KEYS)


def parse_recording(path: Path, fmt: PicoFormat | None = None) -> RawRecording:
    """Parse a recorded file line by line into a :class:`RawRecording` (no conversion; values are only checked
    for syntax). Raises CaptureError naming the line and field of anything malformed."""
    fmt = fmt or pico_format()
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise CaptureError(path, f"cannot read: {exc.strerror or exc}") from None
    sha256 = hashlib.sha256(data).hexdigest()
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    check_count(path, data.count(b"\n") + 1, "max_lines", "lines")
    rows = [(i + 1, ln) for i, ln in enumerate(data.splitlines()) if ln.strip()]
    if not rows:
        raise CaptureError(path, "empty file (no JSON lines)")
    parser = _FrameParser(path, min(len(rows), _INITIAL_CAPACITY), fmt)
    header = None
    repairs: list[str] = []
    last_line = rows[-1][0]
    try:
        for line, raw in rows:
            try:
                obj = orjson.loads(raw)
            except orjson.JSONDecodeError as exc:
                if line == last_line and len(rows) > 1:
                    repairs.append(
                        f"dropped the last line ({line}): not valid JSON ({exc}); the recording was cut off mid-write"
                    )
                    break
                raise CaptureError(path, f"line {line} is not valid JSON: {exc}", frame=parser.count) from None
            if line == rows[0][0] and _is_header(obj):
                header = obj
                continue
            parser.add(line, obj)
    except Exception:
        # a bad pose string on an earlier line (queued, not yet converted) is the first error of the file
        error = parser.deferred_error()
        if error is not None:
            raise error from None
        raise
    if parser.count == 0:
        raise CaptureError(path, "no frame lines (only a header)" if header else "no frame lines")
    return parser.finish(sha256, header, repairs)


# ---- checks on parsed arrays ---------------------------------------------------------------------------------------
def _check_values(path: Path, raw: RawRecording, fmt: PicoFormat) -> None:
    """Non-finite values and non-unit quaternions of every trusted pose -> CaptureError naming line and field."""
    all_zero_body = np.all(raw.body[..., :3] == 0.0, axis=(1, 2))
    # (poses (F, n, 7), trusted (F, n), quaternion checked (F, n), field name of pose n)
    checks: list[tuple[np.ndarray, np.ndarray, np.ndarray, Callable[[int], str]]] = [
        (
            raw.body,
            raw.body_present[:, None] & np.ones((1, raw.body.shape[1]), bool),
            (raw.body_present & ~all_zero_body)[:, None],
            lambda j: f"Body.joints[{j}].p",
        ),
        (raw.head[:, None], raw.head_valid[:, None], raw.head_valid[:, None], lambda j: "Head.pose"),
        (raw.controllers, raw.controller_valid, raw.controller_valid, lambda j: f"Controller.{_CONTROLLERS[j]}.pose"),
    ]
    if raw.hands is not None:
        for side, key in enumerate(_HANDS):
            act = raw.hand_active[:, side, None]
            checks.append((raw.hands[:, side], act, act, lambda j, key=key: f"Hand.{key}.HandJointLocations[{j}].p"))
    for sn, (poses, present) in raw.trackers.items():
        checks.append(
            (poses[:, None], present[:, None], present[:, None], lambda j, sn=sn: f"Motion.joints[sn={sn}].p")
        )
    tol = fmt.quat_norm_tolerance
    for poses, trusted, quat_checked, name in checks:
        finite = np.all(np.isfinite(poses), axis=-1)
        bad = ~finite & trusted
        if bad.any():
            k, j = (int(x) for x in np.argwhere(bad)[0])
            value = poses[k, j][~np.isfinite(poses[k, j])][0]
            raise CaptureError(path, f"line {raw.lines[k]}: non-finite value {value}", frame=k, field=name(j))
        check_positions(
            path, np.where(trusted[..., None], poses[..., :3], 0.0), name, where=lambda k: f"line {raw.lines[k]}"
        )
        norm = np.linalg.norm(np.where(finite[..., None], poses[..., 3:], 1.0), axis=-1)
        off = quat_checked & (np.abs(norm - 1.0) > tol)
        if off.any():
            k, j = (int(x) for x in np.argwhere(off)[0])
            raise CaptureError(
                path,
                f"line {raw.lines[k]}: quaternion norm {norm[k, j]:.4f} is not 1 (tolerance {tol})",
                frame=k,
                field=name(j),
            )


def _check_units(path: Path, body_pos: np.ndarray, fmt: PicoFormat) -> float:
    """Median over frames of the largest joint distance from the pelvis (any world, source units); rejects values
    that are not metres, naming the unit they look like."""
    reach = float(np.median(np.max(np.linalg.norm(body_pos - body_pos[:, :1], axis=-1), axis=1)))
    lo, hi = fmt.units["metres"]
    if lo <= reach <= hi:
        return reach
    for unit in ("millimetres", "centimetres"):
        ulo, uhi = fmt.units[unit]
        if ulo <= reach <= uhi:
            raise CaptureError(
                path,
                f"positions look like {unit}: the body reaches {reach:.1f} units from the pelvis "
                f"(expected {lo}-{hi} m); the stream must be in metres",
                field="Body.joints",
            )
    raise CaptureError(
        path,
        f"implausible body size: joints reach {reach:.3g} units from the pelvis (expected {lo}-{hi} m)",
        field="Body.joints",
    )


def _frozen(body: np.ndarray, times_s: np.ndarray, frozen_after_s: float) -> np.ndarray:
    """(F,) True for frames bit-identical to the previous one, inside a run lasting more than ``frozen_after_s``
    (measured from the run's first frame, which stays valid)."""
    same = np.zeros(body.shape[0], bool)
    same[1:] = np.all(body[1:] == body[:-1], axis=(1, 2))
    starts = np.flatnonzero(~same)
    ends = np.r_[starts[1:] - 1, body.shape[0] - 1]
    long_run = (times_s[ends] - times_s[starts]) > frozen_after_s
    return same & long_run[np.cumsum(~same) - 1]


def _describe_runs(mask: np.ndarray, lines: np.ndarray, limit: int = 4) -> str:
    """'line 7' / 'lines 10-14, 80-91' for the runs of True in ``mask`` (source line numbers)."""
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    runs = [
        f"{lines[a]}" if a == b else f"{lines[a]}-{lines[b]}"
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1)
    ]
    more = f" and {len(runs) - limit} more" if len(runs) > limit else ""
    return ("line " if runs == [runs[0]] and "-" not in runs[0] else "lines ") + ", ".join(runs[:limit]) + more


def _check_handedness(path: Path, pos_world_m: np.ndarray, fmt: PicoFormat, handedness: str) -> float | None:
    """Fraction of usable frames with Left_Hip on the subject's left (None: no usable frame); rejects a mirrored
    capture. Forward is the horizontal sum of both feet (ankle -> foot), which does not depend on the left/right
    labels; the subject's left is up x forward with up = world +z."""
    b = fmt.body
    p = pos_world_m
    fwd = (p[:, b.index("Left_Foot")] - p[:, b.index("Left_Ankle")]) + (
        p[:, b.index("Right_Foot")] - p[:, b.index("Right_Ankle")]
    )
    left = np.stack([-fwd[:, 1], fwd[:, 0], np.zeros(len(fwd))], axis=-1)
    hips = p[:, b.index("Left_Hip")] - p[:, b.index("Right_Hip")]
    usable = np.linalg.norm(fwd[:, :2], axis=-1) > fmt.min_foot_vector_m
    if not usable.any():
        return None
    agreement = float(np.mean(np.sum(hips[usable] * left[usable], axis=-1) > 0.0))
    if agreement < fmt.handedness_min_agreement:
        other = "left" if handedness == "right" else "right"
        raise CaptureError(
            path,
            f"left and right look mirrored: Left_Hip is on the subject's right in {100 * (1 - agreement):.0f}% of "
            f"frames (forward taken from the feet, up = world z). The stream's handedness is probably '{other}', "
            f"not '{handedness}': set the ingest option pico_handedness to '{other}' (or the recording swapped the "
            "left and right joints)",
            field="Body.joints",
        )
    return agreement


# ---- conversion ----------------------------------------------------------------------------------------------------
def _mirror_z(poses: np.ndarray) -> np.ndarray:
    """Mirror x,y,z,qx,qy,qz,qw poses through the XY plane: z -> -z, (qx, qy, qz, qw) -> (-qx, -qy, qz, qw)."""
    out = poses.copy()
    out[..., 2] *= -1.0
    out[..., 3:5] *= -1.0
    return out


def _quat_wxyz(poses: np.ndarray) -> np.ndarray:
    """(..., 7) poses -> (..., 4) unit wxyz quaternions (zero quaternions of untracked poses -> identity)."""
    q = np.concatenate([poses[..., 6:7], poses[..., 3:6]], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(norm > 1e-9, q / np.where(norm > 1e-9, norm, 1.0), _IDENTITY_WXYZ)


def _to_wbdata(poses: np.ndarray, conv: FrameConvention, joint_frames: bool) -> tuple[np.ndarray, np.ndarray]:
    """(..., 7) source poses -> (..., 3) positions (m) and (..., 4) wxyz quaternions in the wbdata world.

    ``joint_frames``: body joints (canonical frames, M R C); otherwise the source's frame re-expressed (M R).
    """
    rot = quat_wxyz_to_matrix(_quat_wxyz(poses))
    rot = conv.rotations(rot) if joint_frames else conv.world_to_wbdata @ rot
    return conv.positions(poses[..., :3]), matrix_to_quat_wxyz(rot)


@dataclass
class _Channels:
    """Per-frame arrays to resample together (wbdata world), by channel name."""

    positions: dict[str, np.ndarray] = field(default_factory=dict)
    quaternions_wxyz: dict[str, np.ndarray] = field(default_factory=dict)
    flags: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, name: str, pos_m: np.ndarray, quat_wxyz: np.ndarray, flag: np.ndarray) -> None:
        self.positions[name], self.quaternions_wxyz[name], self.flags[name] = pos_m, quat_wxyz, flag


def _tracked_sources(raw: RawRecording, fmt: PicoFormat) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Device name -> (poses (F, 7), tracked (F,)) for every device that appears in the file."""
    names = fmt.devices
    out = {}
    if raw.head_seen:
        out[names["head"]] = (raw.head, raw.head_valid)
    for side, key in enumerate(("left_controller", "right_controller")):
        if raw.controller_seen[side]:
            out[names[key]] = (raw.controllers[:, side], raw.controller_valid[:, side])
    for sn, (poses, present) in sorted(raw.trackers.items()):
        out[names["tracker_prefix"] + sn] = (poses, present)
    return out


def _find_video(path: Path, fmt: PicoFormat) -> Path | None:
    stem = path.stem
    stamp = stem[len("trackingData_") :] if stem.startswith("trackingData_") else None
    for pattern in fmt.video_candidates:
        if "{stamp}" in pattern and stamp is None:
            continue
        candidate = path.with_name(pattern.format(stem=stem, stamp=stamp))
        if candidate.is_file():
            return candidate
    return None


# ---- the reader ------------------------------------------------------------------------------------------------------
class PicoReader:
    """PICO 4 Ultra / XRoboToolkit recording (trackingData_*.txt JSON lines, Body mode)."""

    name = "pico"
    version = 1
    suffixes = (".txt",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """The first line is a JSON object with the recording header's keys or a frame's keys."""
        text = (head[3:] if head.startswith(b"\xef\xbb\xbf") else head).lstrip()
        if not text.startswith(b"{"):
            return False
        first, newline, _ = text.partition(b"\n")
        if b'"timeStampNs"' in first and any(f'"{k}"'.encode() in first for k in _HEADER_KEYS + _FRAME_KEYS):
            return True
        # a frame line longer than the sniffed bytes (timeStampNs comes after the tracking data)
        return not newline and first.startswith(b'{"predictTime"') and (b'"Head"' in first or b'"Body"' in first)

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        fmt = pico_format()
        raw = parse_recording(path, fmt)
        if not raw.body_present.any():
            if raw.motion_frames:
                sns = sorted(raw.trackers)
                raise CaptureError(
                    path,
                    f"Motion mode recording has no solved body; record in Body mode (found "
                    f"{raw.motion_frames} Motion frames with {len(sns)} raw tracker(s): {', '.join(sns) or 'none'})",
                    field="Motion",
                )
            raise CaptureError(path, "no frame has a solved body (no Body joints): body tracking was off", field="Body")
        _check_values(path, raw, fmt)
        repairs = list(raw.repairs)
        times_s = (raw.timestamps_ns - raw.timestamps_ns[0]) * fmt.timestamp_unit_s
        plan = plan_timeline(
            times_s,
            max_gap_s=config.max_gap_s,
            gap_policy=config.gap_policy,
            min_segment_s=config.min_segment_s,
            labels=SourceLabels(path, raw.lines, "line"),
        )
        repairs += plan.repairs
        valid = self._valid_frames(path, raw, times_s, plan.kept, config, repairs)
        reach_m = _check_units(path, raw.body[valid, :, :3], fmt)
        channels, agreement = self._channels(path, raw, valid, plan.kept, fmt, config, repairs)
        body_pos = channels.positions["body"]
        height_m = estimate_subject_height_m(body_pos[valid])
        span_s = float(times_s[plan.kept[-1]] - times_s[plan.kept[0]])
        header_ns = raw.header.get("timeStampNs") if raw.header else None
        header_ns = header_ns if isinstance(header_ns, int) and not isinstance(header_ns, bool) else None
        source = {
            "format": self.name,
            "reader_version": self.version,
            "path": str(path.resolve()),
            "sha256": raw.sha256,
            "frames_read": raw.num_frames,
            "duplicates_dropped": plan.duplicates_dropped,
            "gaps": [
                {"after_line": int(raw.lines[g.after_index]), "start_s": g.start_s, "duration_s": g.duration_s}
                for g in plan.gaps
            ],
            "invalid_frames": int(plan.kept.shape[0] - valid[plan.kept].sum()),
            "original_mean_rate_hz": (plan.kept.shape[0] - 1) / span_s if span_s > 0 else None,
            "handedness": config.pico_handedness,
            "handedness_agreement": agreement,
            "world_convention": fmt.convention.name,
            "body_reach_m": reach_m,
            "header_time_ns": header_ns,
            "first_frame_time_ns": int(raw.timestamps_ns[0]),
        }
        video = _find_video(path, fmt)
        if video is not None and header_ns is None:
            repairs.append("no header timeStampNs: the video offset is measured from the first frame line")
        return CaptureResult(
            segments=self._segments(
                path, raw, times_s, plan, channels, height_m, video, header_ns, source, config, fmt, repairs
            ),
            repairs=repairs,
            format=self.name,
        )

    # -- steps of read()
    @staticmethod
    def _valid_frames(
        path: Path, raw: RawRecording, times_s: np.ndarray, kept: np.ndarray, config: IngestConfig, repairs: list[str]
    ) -> np.ndarray:
        """(F,) frames with a tracked, moving body; notes the losses, rejects too many."""
        no_body = ~raw.body_present | np.all(raw.body[..., :3] == 0.0, axis=(1, 2))
        frozen = np.zeros(raw.num_frames, bool)
        frozen[kept] = _frozen(raw.body[kept], times_s[kept], config.frozen_after_s) & ~no_body[kept]
        valid = ~no_body & ~frozen
        n_kept = kept.shape[0]
        n_invalid = int(n_kept - valid[kept].sum())
        if n_invalid == 0:
            return valid
        parts = []
        if no_body[kept].any():
            parts.append(
                f"{int(no_body[kept].sum())} without a tracked body (all-zero or missing joints: "
                f"{_describe_runs(no_body[kept], raw.lines[kept])})"
            )
        if frozen.any():
            parts.append(
                f"{int(frozen.sum())} frozen for more than frozen_after_s {config.frozen_after_s} s "
                f"({_describe_runs(frozen[kept], raw.lines[kept])})"
            )
        note = f"{n_invalid} of {n_kept} frames are tracking losses: " + "; ".join(parts)
        if n_invalid > config.max_invalid_fraction * n_kept or not valid.any():
            raise CaptureError(
                path,
                f"{note}: {100 * n_invalid / n_kept:.0f}% invalid exceeds max_invalid_fraction "
                f"{config.max_invalid_fraction}",
                field="Body.joints",
            )
        repairs.append(note + "; marked invalid (frame_valid False) and filled by holding the last valid pose")
        return valid

    @staticmethod
    def _channels(
        path: Path,
        raw: RawRecording,
        valid: np.ndarray,
        kept: np.ndarray,
        fmt: PicoFormat,
        config: IngestConfig,
        repairs: list[str],
    ) -> tuple[_Channels, float | None]:
        """Convert body, hands and devices to the wbdata world, check handedness, hold-fill untracked samples."""
        conv = fmt.convention
        mirror = _mirror_z if config.pico_handedness == "left" else (lambda poses: poses)
        channels = _Channels()
        body_pos_world_m, body_quat_world_wxyz = _to_wbdata(mirror(raw.body), conv, joint_frames=True)
        agreement = _check_handedness(path, body_pos_world_m[valid], fmt, config.pico_handedness)
        if agreement is None:
            repairs.append("handedness not checked: no frame with a usable foot direction")
        channels.add("body", hold_fill(body_pos_world_m, valid), hold_fill(body_quat_world_wxyz, valid), valid)
        if raw.hands is not None:
            hand_pos_world_m, hand_quat_world_wxyz = _to_wbdata(mirror(raw.hands), conv, joint_frames=False)
            for side, key in enumerate(_HANDS):
                active = raw.hand_active[:, side]
                hand_pos_world_m[:, side] = hold_fill(hand_pos_world_m[:, side], active, np.zeros(3))
                hand_quat_world_wxyz[:, side] = hold_fill(hand_quat_world_wxyz[:, side], active, _IDENTITY_WXYZ)
                inactive = ~active[kept]
                if inactive.any():
                    repairs.append(
                        f"{key} inactive in {int(inactive.sum())} of {kept.shape[0]} frames "
                        f"({_describe_runs(inactive, raw.lines[kept])}): hand_active False, pose held"
                    )
            channels.add("hands", hand_pos_world_m, hand_quat_world_wxyz, raw.hand_active)
        for name, (poses, tracked) in _tracked_sources(raw, fmt).items():
            pos_world_m, quat_world_wxyz = _to_wbdata(mirror(poses), conv, joint_frames=False)
            channels.add(
                f"device/{name}",
                hold_fill(pos_world_m, tracked, np.zeros(3)),
                hold_fill(quat_world_wxyz, tracked, _IDENTITY_WXYZ),
                tracked,
            )
        return channels, agreement

    @staticmethod
    def _segments(
        path: Path,
        raw: RawRecording,
        times_s: np.ndarray,
        plan: TimelinePlan,
        channels: _Channels,
        height_m: float,
        video: Path | None,
        header_ns: int | None,
        source: dict,
        config: IngestConfig,
        fmt: PicoFormat,
        repairs: list[str],
    ) -> list[HumanMotion]:
        """Resample every segment and build its HumanMotion."""
        fps = float(config.target_fps or config.default_fps_unfixed_rate)
        video_sha = sha256_file(video) if video is not None else None
        origin_ns = header_ns if header_ns is not None else int(raw.timestamps_ns[0])
        devices = [k[len("device/") :] for k in channels.positions if k.startswith("device/")]
        built = []
        for seg in plan.segments:
            idx = seg.indices
            lines = (int(raw.lines[idx[0]]), int(raw.lines[idx[-1]]))
            res = resample_uniform(
                times_s[idx],
                fps,
                positions={k: v[idx] for k, v in channels.positions.items()},
                quaternions_wxyz={k: v[idx] for k, v in channels.quaternions_wxyz.items()},
                flags={k: v[idx] for k, v in channels.flags.items()},
            )
            if res.num_frames < 2 or not res.flags["body"].any():
                repairs.append(f"dropped segment lines {lines[0]}-{lines[1]}: no valid body sample at {fps} Hz")
                continue
            ref = None
            if video is not None:
                offset_s = (int(raw.timestamps_ns[idx[0]]) - origin_ns) * fmt.timestamp_unit_s
                ref = VideoRef(str(video.resolve()), video_sha, float(offset_s))
            built.append((res, seg, lines, ref))
        motions = []
        for number, (res, seg, lines, ref) in enumerate(built):
            seg_source = dict(
                source,
                segment_index=number,
                segment_count=len(built),
                segment_start_s=seg.start_s,
                segment_lines=list(lines),
                resampled_fps=fps,
                repairs=list(repairs),
            )
            try:
                motions.append(
                    HumanMotion(
                        joint_pos_world_m=res.positions["body"],
                        joint_quat_world_wxyz=res.quaternions_wxyz["body"],
                        timestamps_s=res.timestamps_s,
                        fps=fps,
                        subject_height_m=height_m,
                        frame_valid=res.flags["body"],
                        hand_joint_pos_world_m=res.positions.get("hands"),
                        hand_joint_quat_world_wxyz=res.quaternions_wxyz.get("hands"),
                        hand_active=res.flags.get("hands"),
                        devices={
                            name: PoseTrack(
                                res.positions[f"device/{name}"],
                                res.quaternions_wxyz[f"device/{name}"],
                                res.flags[f"device/{name}"],
                            )
                            for name in devices
                        },
                        video=ref,
                        source=seg_source,
                    )
                )
            except MotionValidationError as exc:
                raise CaptureError(path, f"segment lines {lines[0]}-{lines[1]}: {exc}") from None
        return motions
