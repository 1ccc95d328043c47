"""Parsing a PICO recording (:mod:`wbdata.capture.pico.format`) into arrays, in source units and world.

Line by line: the structure of each line is checked as it is read (errors name the line and field), its pose
strings are queued and converted for the whole file at once (``float()`` per value was ~70% of a read). A
truncated last line (a recording killed mid-write) is dropped and noted; memory follows the frames parsed so far.
Nothing is converted or judged here: that is :mod:`wbdata.capture.pico.checks` and the reader's.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import orjson

from wbdata.capture.limits import check_count
from wbdata.capture.pico.format import (
    CONTROLLERS,
    FRAME_KEYS,
    HANDS,
    HEADER_KEYS,
    IDENTITY_POSE,
    PicoFormat,
    pico_format,
)
from wbdata.errors import CaptureError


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
    return np.tile(np.asarray(IDENTITY_POSE), (*shape, 1))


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
        self.hand_names = [lambda i, key=key: f"Hand.{key}.HandJointLocations[{i}].p" for key in HANDS]
        self.head_name = lambda i: "Head.pose"
        self.controller_names = [lambda i, key=key: f"Controller.{key}.pose" for key in CONTROLLERS]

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
        for side, key in enumerate(HANDS):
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
        for side, key in enumerate(CONTROLLERS):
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
    return isinstance(obj, dict) and any(k in obj for k in HEADER_KEYS) and not any(k in obj for k in FRAME_KEYS)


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
