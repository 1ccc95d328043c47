"""BVH (BioVision Hierarchy) reader: parse, forward kinematics, skeleton map to SMPL-24, HumanMotion.

A BVH file has a ``HIERARCHY`` (ROOT / JOINT / End Site blocks with an OFFSET and a CHANNELS list each) and a
``MOTION`` block (``Frames:``, ``Frame Time:``, then one line of channel values per frame).

Conventions implemented here:

- A joint's local rotation is the product of its rotation channels in the order listed (intrinsic), degrees:
  ``CHANNELS 3 Zrotation Yrotation Xrotation`` gives R = Rz @ Ry @ Rx.
- A joint's local translation is its OFFSET, with each axis that has a position channel replaced by that
  channel's value (LAFAN1 / MotionBuilder roots repeat the first frame's position in the root OFFSET).
- Global rotation G_j = G_parent @ R_j; position p_j = p_parent + G_parent @ t_j. End Sites carry no channels:
  their rotation is their joint's.

Which BVH joint stands for each SMPL-24 joint, the unit scale, the source world and the joint rest frames are
data: ``schemas/skeletons/bvh_*.yaml`` (schema kind ``wbdata.bvh_skeleton``). A file is matched to the skeleton
whose ``identify_joints`` it contains. Output: Z-up world, metres, canonical joint frames (wbdata/motion.py):
orientation = M @ G_j @ C_j with M the convention's world_to_wbdata and C_j the joint's canonical-to-rest axes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.capture.anthropometry import estimate_subject_height_m
from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.discontinuity import teleport_frames
from wbdata.capture.frames import FrameConvention, frame_convention
from wbdata.capture.limits import check_count, check_fps, check_positions, input_limits
from wbdata.capture.resample import hold_fill, resample_uniform
from wbdata.capture.skeleton_fk import global_rotations
from wbdata.errors import CaptureError, MotionValidationError, SchemaError
from wbdata.motion import SUBJECT_HEIGHT_RANGE_M, HumanMotion
from wbdata.rotations import matrix_to_quat_wxyz
from wbdata.schema import load_schema, require, schemas_root
from wbdata.skeleton import smpl24

#: Suffix naming an End Site after its joint, e.g. "LeftHand/End Site".
END_SITE = "/End Site"

_BOM = b"\xef\xbb\xbf"
_CHANNELS = {f"{axis}{kind}".lower(): f"{axis}{kind}" for axis in "XYZ" for kind in ("position", "rotation")}
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
_SIGNED_AXES = {"+X": (0, 1.0), "-X": (0, -1.0), "+Y": (1, 1.0), "-Y": (1, -1.0), "+Z": (2, 1.0), "-Z": (2, -1.0)}
#: A count in the file: ASCII digits only (str.isdigit also takes '²' and other scripts' digits, which int() refuses).
_COUNT_RE = re.compile(r"[0-9]{1,12}")
_MOTION_RE = re.compile(r"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE | re.IGNORECASE)


# ---- parsed file ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BvhJoint:
    """One ROOT / JOINT / End Site of the hierarchy.

    Attributes:
        name: joint name; End Sites are named ``"<joint>/End Site"``.
        parent: index of the parent joint, -1 for the root.
        offset: (3,) OFFSET in the parent's frame, file units.
        channels: channel names in file order, normalised ("Xposition", "Zrotation", ...); () for End Sites.
        first_column: column of the first channel in a MOTION frame line.
        line: line of the joint's declaration in the file (1-based).
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    first_column: int
    line: int


@dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file (file units, source world).

    Attributes:
        joints: joints in file order (parents before children).
        motion: (T, C) channel values per frame, file units and degrees (NaN where the file says so).
        frame_time_s: the ``Frame Time:`` value, s.
        fps: sample rate, Hz (see :func:`fps_from_frame_time`).
        first_frame_line: file line of frame 0 (1-based), for error messages.
    """

    joints: tuple[BvhJoint, ...]
    motion: np.ndarray
    frame_time_s: float
    fps: float
    first_frame_line: int

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def parents(self) -> np.ndarray:
        return np.array([j.parent for j in self.joints], dtype=np.int64)

    @property
    def num_frames(self) -> int:
        return int(self.motion.shape[0])


class _Tokens:
    """Whitespace tokens of the HIERARCHY text with their line numbers."""

    def __init__(self, text: str, path: Path):
        self.items = [(n, tok) for n, line in enumerate(text.split("\n"), 1) for tok in line.split()]
        self.pos = 0
        self.path = path

    def peek(self) -> str | None:
        return self.items[self.pos][1] if self.pos < len(self.items) else None

    @property
    def line(self) -> int:
        if not self.items:
            return 1
        return self.items[min(self.pos, len(self.items) - 1)][0]

    def next(self, what: str) -> str:
        if self.pos >= len(self.items):
            reason = f"HIERARCHY ends early (line {self.line}): expected {what}"
            raise CaptureError(self.path, reason, field="HIERARCHY")
        tok = self.items[self.pos][1]
        self.pos += 1
        return tok

    def expect(self, keyword: str) -> None:
        line = self.line
        tok = self.next(f"'{keyword}'")
        if tok.upper() != keyword.upper():
            raise CaptureError(self.path, f"line {line}: expected '{keyword}', found '{tok}'", field="HIERARCHY")

    def floats(self, count: int, what: str) -> np.ndarray:
        line = self.line
        values = []
        for _ in range(count):
            tok = self.next(what)
            try:
                values.append(float(tok))
            except ValueError:
                reason = f"line {line}: {what}: '{tok}' is not a number"
                raise CaptureError(self.path, reason, field="HIERARCHY") from None
        arr = np.array(values)
        if not np.all(np.isfinite(arr)):
            raise CaptureError(self.path, f"line {line}: {what}: non-finite value", field="HIERARCHY")
        return arr


def _parse_hierarchy(text: str, path: Path) -> tuple[BvhJoint, ...]:
    """Parse the HIERARCHY section (everything before the MOTION line)."""
    toks = _Tokens(text, path)
    toks.expect("HIERARCHY")
    joints: list[dict[str, Any]] = []
    num_columns = 0

    def parse_joint(parent: int, keyword_line: int, depth: int) -> None:
        nonlocal num_columns
        check_count(path, depth, "max_hierarchy_depth", f"line {keyword_line}: HIERARCHY nesting depth", "HIERARCHY")
        check_count(path, len(joints) + 1, "max_joints", f"line {keyword_line}: HIERARCHY joints", "HIERARCHY")
        name = toks.next("a joint name")
        if name in ("{", "}"):
            raise CaptureError(path, f"line {keyword_line}: joint without a name", field="HIERARCHY")
        if any(j["name"] == name for j in joints):
            raise CaptureError(path, f"line {keyword_line}: duplicate joint name '{name}'", field="HIERARCHY")
        index = len(joints)
        joint: dict[str, Any] = {"name": name, "parent": parent, "offset": None, "channels": None}
        joint.update(first=0, line=keyword_line)
        joints.append(joint)
        toks.expect("{")
        end_sites = 0
        while True:
            line = toks.line
            tok = toks.next(f"'}}' closing joint '{name}'")
            key = tok.upper()
            if key == "}":
                break
            if key in ("OFFSET", "CHANNELS") and joint[key.lower() if key == "OFFSET" else "channels"] is not None:
                raise CaptureError(path, f"line {line}: joint '{name}' has a second {key} line", field="HIERARCHY")
            if key == "OFFSET":
                joint["offset"] = toks.floats(3, f"OFFSET of joint '{name}'")
            elif key == "CHANNELS":
                joint["channels"] = _parse_channels(toks, name, line, path)
                joint["first"] = num_columns
                num_columns += len(joint["channels"])
            elif key == "JOINT":
                parse_joint(index, line, depth + 1)
            elif key == "END":
                toks.expect("Site")
                end_sites += 1
                site = f"{name}{END_SITE}" + ("" if end_sites == 1 else f" {end_sites}")
                toks.expect("{")
                toks.expect("OFFSET")
                offset = toks.floats(3, f"OFFSET of the End Site of '{name}'")
                toks.expect("}")
                check_count(path, len(joints) + 1, "max_joints", f"line {line}: HIERARCHY joints", "HIERARCHY")
                site_joint = {"name": site, "parent": index, "offset": offset, "channels": (), "first": 0, "line": line}
                joints.append(site_joint)
            else:
                raise CaptureError(path, f"line {line}: unexpected '{tok}' in joint '{name}'", field="HIERARCHY")
        if joint["offset"] is None:
            raise CaptureError(path, f"joint '{name}' (line {keyword_line}) has no OFFSET", field="HIERARCHY")
        if joint["channels"] is None:
            raise CaptureError(path, f"joint '{name}' (line {keyword_line}) has no CHANNELS line", field="HIERARCHY")

    line = toks.line
    toks.expect("ROOT")
    parse_joint(-1, line, 1)
    if toks.peek() is not None:
        tok, line = toks.peek(), toks.line
        reason = "more than one ROOT is not supported" if tok.upper() == "ROOT" else f"unexpected '{tok}' after ROOT"
        raise CaptureError(path, f"line {line}: {reason}", field="HIERARCHY")
    return tuple(
        BvhJoint(j["name"], j["parent"], j["offset"], tuple(j["channels"]), j["first"], j["line"]) for j in joints
    )


def _parse_channels(toks: _Tokens, joint: str, line: int, path: Path) -> tuple[str, ...]:
    """The names after ``CHANNELS <n>``, normalised ("xposition" -> "Xposition"); checks count and names."""
    count_tok = toks.next(f"the channel count of joint '{joint}'")
    if not _COUNT_RE.fullmatch(count_tok) or int(count_tok) > len(_CHANNELS):
        reason = f"line {line}: CHANNELS of joint '{joint}': '{count_tok}' is not a count of 0 to {len(_CHANNELS)}"
        raise CaptureError(path, reason, field="HIERARCHY")
    channels = []
    for _ in range(int(count_tok)):
        tok = toks.next(f"a channel name of joint '{joint}'")
        if tok.lower() not in _CHANNELS:
            raise CaptureError(
                path,
                f"line {line}: CHANNELS of joint '{joint}': '{tok}' is not a channel name "
                f"(the count says {count_tok}; known: {', '.join(sorted(_CHANNELS.values()))})",
                field="HIERARCHY",
            )
        channels.append(_CHANNELS[tok.lower()])
    positions = [c[0] for c in channels if c.endswith("position")]
    if len(set(positions)) != len(positions):
        raise CaptureError(path, f"line {line}: joint '{joint}' repeats a position channel", field="HIERARCHY")
    return tuple(channels)


def fps_from_frame_time(frame_time_text: str) -> float:
    """Sample rate (Hz) from the ``Frame Time:`` text.

    ``Frame Time`` is printed with finite precision (CMU: ``.0083333``). When an integer rate r has 1/r within
    half a unit of the last printed decimal of the value, the rate is exactly r (120, 30, ...); otherwise 1/value.
    """
    text = frame_time_text.strip()
    frame_time = float(text)
    rate = round(1.0 / frame_time)
    if rate > 0 and "." in text and "e" not in text.lower():
        half_unit = 0.5 * 10.0 ** -len(text.split(".")[1])
        if abs(1.0 / rate - frame_time) <= half_unit * (1 + 1e-9):
            return float(rate)
    return 1.0 / frame_time


def _line_at(text: str, start: int) -> tuple[str, int]:
    """The line of ``text`` starting at offset ``start`` and the offset of the next line."""
    end = text.find("\n", start)
    if end < 0:
        return text[start:], len(text)
    return text[start:end], end + 1


def _header_value(text: str, start: int, label: str, line_no: int, path: Path) -> tuple[str, int]:
    """Parse ``<label>: value`` on the first non-blank line at ``start``; returns (value, next offset)."""
    line, nxt = _line_at(text, start)
    while not line.strip() and nxt < len(text):
        start, line_no = nxt, line_no + 1
        line, nxt = _line_at(text, start)
    match = re.match(rf"\s*{label}\s*:\s*(\S+)\s*$", line, re.IGNORECASE)
    if not match:
        reason = f"line {line_no}: expected '{label}: <value>' in the MOTION header, found {line.strip()!r}"
        raise CaptureError(path, reason, field=label)
    return match.group(1), nxt


def _tokens_per_line(block: bytes) -> np.ndarray:
    """Number of whitespace-separated tokens on each line of ``block`` (vectorised over bytes)."""
    buf = np.frombuffer(block, dtype=np.uint8)
    num_lines = int(np.count_nonzero(buf == 10)) + 1
    if buf.size == 0:
        return np.zeros(num_lines, dtype=np.int64)
    space = np.isin(buf, np.frombuffer(b" \t\r\n\x0b\x0c", dtype=np.uint8))
    starts = ~space & np.concatenate(([True], space[:-1]))
    line_of_byte = np.cumsum(buf == 10) - (buf == 10)
    return np.bincount(line_of_byte[starts], minlength=num_lines)


def _parse_motion_values(
    block: str, frame_lines: np.ndarray, num_columns: int, first_line: int, path: Path
) -> np.ndarray:
    """(T, C) float values of the frame lines (already checked to hold C tokens each).

    ``frame_lines`` are the indices of the non-blank lines of ``block``; ``first_line`` is the file line of its
    first line (for error messages).
    """
    try:
        values = np.loadtxt(io.StringIO(block), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        values = None
    if values is not None and values.shape == (len(frame_lines), num_columns):
        return values
    # Error path: find the first value that is not a number, to name its frame, line and column.
    lines = block.split("\n")
    for frame, line_index in enumerate(frame_lines):
        for column, tok in enumerate(lines[line_index].split()):
            try:
                float(tok)
            except ValueError:
                raise CaptureError(
                    path,
                    f"non-numeric value '{tok}' in frame {frame} "
                    f"(line {first_line + int(line_index)}, column {column})",
                    frame=frame,
                    field="MOTION",
                ) from None
    raise CaptureError(path, "the MOTION block could not be read as numbers", field="MOTION")


def _frame_lines(block: str, num_columns: int, declared: int, first_line: int, path: Path) -> np.ndarray:
    """Indices of the frame lines (non-blank lines) of the MOTION data ``block``, checked against the header.

    Every frame must hold ``num_columns`` values and there must be ``declared`` frames (``Frames:``);
    ``first_line`` is the file line of the block's first line (for error messages).
    """
    counts = _tokens_per_line(block.encode("utf-8"))
    frame_lines = np.flatnonzero(counts)
    frame_counts = counts[frame_lines]
    bad = np.flatnonzero(frame_counts != num_columns)
    if bad.size:
        frame = int(bad[0])
        got = int(frame_counts[frame])
        line = first_line + int(frame_lines[frame])
        ends_file = frame == len(frame_lines) - 1 and not block.rstrip(" \t").endswith("\n")
        if ends_file and got < num_columns:
            reason = (
                f"truncated MOTION block: the file ends inside frame {frame} "
                f"(line {line}: {got} of {num_columns} values)"
            )
        else:
            reason = (
                f"frame {frame} (line {line}) has {got} values, but the CHANNELS of the HIERARCHY declare "
                f"{num_columns} per frame"
            )
        raise CaptureError(path, reason, frame=frame, field="MOTION")
    if len(frame_lines) != declared:
        found = len(frame_lines)
        if found < declared:
            reason = f"truncated MOTION block: 'Frames: {declared}' but the file holds only {found} frames"
        else:
            reason = f"'Frames: {declared}' does not match the {found} frames in the MOTION block"
        raise CaptureError(path, reason, field="Frames")
    return frame_lines


def parse_bvh(text: str, path: str | Path = "<bvh>") -> BvhClip:
    """Parse BVH text into a :class:`BvhClip`; raises CaptureError naming the file, line and frame."""
    path = Path(path)
    if not text.strip():
        raise CaptureError(path, "empty file")
    check_count(path, text.count("\n") + 1, "max_lines", "lines")
    if text.lstrip()[:9].upper() != "HIERARCHY":
        raise CaptureError(path, "not a BVH file: it does not start with 'HIERARCHY'")
    motion_match = _MOTION_RE.search(text)
    if motion_match is None:
        raise CaptureError(path, "no MOTION section (truncated file?)", field="MOTION")
    joints = _parse_hierarchy(text[: motion_match.start()], path)
    num_columns = sum(len(j.channels) for j in joints)

    line_no = text.count("\n", 0, motion_match.end()) + 2
    frames_text, pos = _header_value(text, motion_match.end() + 1, "Frames", line_no, path)
    if not _COUNT_RE.fullmatch(frames_text):
        raise CaptureError(path, f"'Frames: {frames_text}' is not a frame count", field="Frames")
    declared = int(frames_text)
    check_count(path, declared, "max_frames", "'Frames:'", "Frames")
    line_no = text.count("\n", 0, pos) + 1
    frame_time_text, pos = _header_value(text, pos, "Frame Time", line_no, path)
    try:
        frame_time = float(frame_time_text)
    except ValueError:
        frame_time = float("nan")
    if not (np.isfinite(frame_time) and frame_time > 0):
        reason = f"'Frame Time: {frame_time_text}' is not a positive number of seconds"
        raise CaptureError(path, reason, field="Frame Time")
    check_fps(path, 1.0 / frame_time, "Frame Time")  # a denormal or huge frame time is no sample rate

    block = text[pos:]
    first_line = text.count("\n", 0, pos) + 1
    frame_lines = _frame_lines(block, num_columns, declared, first_line, path)
    if declared == 0:
        motion = np.zeros((0, num_columns))
    else:
        motion = _parse_motion_values(block, frame_lines, num_columns, first_line, path)
    return BvhClip(joints, motion, frame_time, fps_from_frame_time(frame_time_text), first_line)


# ---- forward kinematics ----------------------------------------------------------------------------------------
def axis_rotations(axis: str, angle_rad: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices by ``angle_rad`` (...,) about the "X", "Y" or "Z" axis (right-handed)."""
    a = _AXIS_INDEX[axis]
    i, k = (a + 1) % 3, (a + 2) % 3
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    m = np.zeros(np.shape(angle_rad) + (3, 3))
    m[..., a, a] = 1.0
    m[..., i, i] = c
    m[..., k, k] = c
    m[..., i, k] = -s
    m[..., k, i] = s
    return m


def _check_angles(clip: BvhClip, motion: np.ndarray, path: Path) -> None:
    """CaptureError naming line, frame and channel when a rotation channel is beyond ``limits.max_abs_angle_deg``
    (finite values only; non-finite ones are repaired or refused by ``_repair_non_finite``)."""
    limit = input_limits().max_abs_angle_deg
    columns = [
        (joint.first_column + k, f"{joint.name} {channel}")
        for joint in clip.joints
        for k, channel in enumerate(joint.channels)
        if not channel.endswith("position")
    ]
    if not columns:
        return
    angles = motion[:, [c for c, _ in columns]]
    with np.errstate(invalid="ignore"):
        over = np.isfinite(angles) & (np.abs(angles) > limit)
    if over.any():
        frame, col = (int(i) for i in np.argwhere(over)[0])
        raise CaptureError(
            path,
            f"line {clip.first_frame_line + frame}: rotation {angles[frame, col]:.4g} deg is "
            f"beyond {limit:g} deg (limits.max_abs_angle_deg of schemas/capture/ingest.yaml): an "
            "overflowing or garbage value",
            frame=frame,
            field=f"MOTION ({columns[col][1]})",
        )


def local_transforms(clip: BvhClip, motion: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint local rotations (T, J, 3, 3) and translations (T, J, 3) (file units) from the channels.

    Rotation = product of the rotation channels in file order (R = R_c1 @ R_c2 @ R_c3, degrees).
    """
    motion = clip.motion if motion is None else motion
    num_frames, num_joints = motion.shape[0], len(clip.joints)
    rot = np.broadcast_to(np.eye(3), (num_frames, num_joints, 3, 3)).copy()
    trans = np.broadcast_to(np.stack([j.offset for j in clip.joints]), (num_frames, num_joints, 3)).copy()
    for j, joint in enumerate(clip.joints):
        for k, channel in enumerate(joint.channels):
            values = motion[:, joint.first_column + k]
            if channel.endswith("position"):
                trans[:, j, _AXIS_INDEX[channel[0]]] = values
            else:
                rot[:, j] = rot[:, j] @ axis_rotations(channel[0], np.deg2rad(values))
    return rot, trans


def forward_kinematics(clip: BvhClip, motion: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Global joint positions (T, J, 3) in file units and global rotations (T, J, 3, 3), source world.

    Vectorised over frames; loops over joints (parents precede children in a BVH).
    """
    local_rot, trans = local_transforms(clip, motion)
    parents = clip.parents
    glob = global_rotations(local_rot, parents)
    pos = np.empty_like(trans)
    for j, parent in enumerate(parents):
        if parent < 0:
            pos[:, j] = trans[:, j]
        else:
            pos[:, j] = pos[:, parent] + np.einsum("tik,tk->ti", glob[:, parent], trans[:, j])
    return pos, glob


# ---- skeleton maps (schemas/skeletons/bvh_*.yaml) --------------------------------------------------------------
@dataclass(frozen=True)
class BvhSkeletonMap:
    """How one family of BVH files maps onto SMPL-24.

    Attributes:
        name: skeleton id (``cmu_cgspeed``, ``lafan1``).
        source: schema file it was loaded from.
        identify_joints: joints a file must contain to be this skeleton.
        unit_scale_m: metres per file length unit.
        convention: source-world convention (M = world_to_wbdata).
        rest: ``world_aligned`` (C of the convention for every joint) or ``per_joint``.
        joint_axes: per-joint C (3, 3) mapping canonical axes into the joint's local axes (``per_joint`` only).
        smpl24_joints: the BVH joint (or End Site) name for each SMPL-24 joint, in SMPL-24 order.
    """

    name: str
    source: str
    identify_joints: tuple[str, ...]
    unit_scale_m: float
    convention: FrameConvention
    rest: str
    joint_axes: dict[str, np.ndarray]
    smpl24_joints: tuple[str, ...]

    def canonical_to_rest(self, bvh_joint: str) -> np.ndarray:
        """(3, 3) C of one BVH joint (an End Site uses its joint's)."""
        if self.rest == "world_aligned":
            return self.convention.canonical_to_joint_rest
        return self.joint_axes[bvh_joint.split(END_SITE)[0]]

    def matches(self, joint_names: set[str]) -> bool:
        return set(self.identify_joints) <= joint_names


def _axes_matrix(entry: Any, key: str, source: Path) -> np.ndarray:
    """C from ``{forward: +Y, left: +Z, up: +X}`` (columns: local vectors of canonical x, y, z)."""
    if not isinstance(entry, dict) or set(entry) != {"forward", "left", "up"}:
        raise SchemaError(source, key, "expected a mapping with exactly the keys forward, left, up")
    c = np.zeros((3, 3))
    for column, axis_name in enumerate(("forward", "left", "up")):
        value = entry[axis_name]
        if value not in _SIGNED_AXES:
            reason = f"expected one of {', '.join(_SIGNED_AXES)}, found {value!r}"
            raise SchemaError(source, f"{key}.{axis_name}", reason)
        row, sign = _SIGNED_AXES[value]
        c[row, column] = sign
    if not np.isclose(np.linalg.det(c), 1.0):
        raise SchemaError(source, key, "forward, left, up must be three different axes forming a right-handed frame")
    c.setflags(write=False)
    return c


@lru_cache(maxsize=None)
def load_bvh_skeleton(relative_path: str) -> BvhSkeletonMap:
    """Load and validate one ``schemas/skeletons/bvh_*.yaml`` (errors name the file and the key)."""
    source = schemas_root() / relative_path
    data = load_schema(relative_path, "wbdata.bvh_skeleton")
    name = require(data, "name", str, source)
    identify = require(data, "identify_joints", list, source)
    if not identify or not all(isinstance(j, str) for j in identify):
        raise SchemaError(source, "identify_joints", "expected a non-empty list of joint names")
    scale = require(data, "unit_scale_m", (int, float), source)
    if isinstance(scale, bool) or not (np.isfinite(scale) and scale > 0):
        raise SchemaError(source, "unit_scale_m", f"expected a positive number of metres per unit, found {scale!r}")
    convention_name = require(data, "frame_convention", str, source)
    try:
        convention = frame_convention(convention_name)
    except SchemaError as exc:
        raise SchemaError(source, "frame_convention", f"unknown convention '{convention_name}' ({exc})") from None
    orientation = require(data, "orientation", dict, source)
    rest = orientation.get("rest")
    if rest not in ("world_aligned", "per_joint"):
        raise SchemaError(source, "orientation.rest", f"expected 'world_aligned' or 'per_joint', found {rest!r}")
    mapping = require(data, "smpl24", dict, source)
    smpl_names = smpl24().joint_names
    for key in mapping:
        if key not in smpl_names:
            raise SchemaError(source, f"smpl24.{key}", "not an SMPL-24 joint name")
    joints = []
    for smpl_name in smpl_names:
        value = mapping.get(smpl_name)
        if not isinstance(value, str):
            raise SchemaError(source, f"smpl24.{smpl_name}", "missing (expected a BVH joint name)")
        if value.split(END_SITE)[0] not in identify:
            raise SchemaError(source, f"smpl24.{smpl_name}", f"'{value}' is not among identify_joints")
        joints.append(value)
    axes: dict[str, np.ndarray] = {}
    if rest == "per_joint":
        entries = orientation.get("joint_axes")
        if not isinstance(entries, dict):
            raise SchemaError(source, "orientation.joint_axes", "expected a mapping joint -> {forward, left, up}")
        for joint, entry in entries.items():
            axes[joint] = _axes_matrix(entry, f"orientation.joint_axes.{joint}", source)
        for smpl_name, value in zip(smpl_names, joints):
            bvh_joint = value.split(END_SITE)[0]
            if bvh_joint not in axes:
                key = f"orientation.joint_axes.{bvh_joint}"
                raise SchemaError(source, key, f"missing (used by smpl24.{smpl_name})")
    return BvhSkeletonMap(name, str(source), tuple(identify), float(scale), convention, rest, axes, tuple(joints))


@lru_cache(maxsize=1)
def bvh_skeletons() -> tuple[BvhSkeletonMap, ...]:
    """Every supported BVH skeleton (``schemas/skeletons/bvh_*.yaml``), by name."""
    files = sorted((schemas_root() / "skeletons").glob("bvh_*.yaml"))
    skeletons = tuple(load_bvh_skeleton(f"skeletons/{f.name}") for f in files)
    names = [s.name for s in skeletons]
    if len(set(names)) != len(names):
        raise SchemaError(schemas_root() / "skeletons", "name", f"duplicate BVH skeleton names: {names}")
    return skeletons


def bvh_skeleton(name: str) -> BvhSkeletonMap:
    """One supported BVH skeleton by name."""
    for skeleton in bvh_skeletons():
        if skeleton.name == name:
            return skeleton
    known = ", ".join(s.name for s in bvh_skeletons())
    raise SchemaError(schemas_root() / "skeletons", name, f"unknown BVH skeleton (known: {known})")


def check_skeleton(skeleton: BvhSkeletonMap, joint_names: tuple[str, ...], path: str | Path) -> BvhSkeletonMap:
    """``skeleton`` if the file has every joint (and End Site) it needs, else CaptureError naming the missing ones."""
    present = set(joint_names)
    missing = [j for j in (*skeleton.identify_joints, *skeleton.smpl24_joints) if j not in present]
    if missing:
        reason = f"BVH skeleton '{skeleton.name}' needs joints the file lacks: {', '.join(dict.fromkeys(missing))}"
        raise CaptureError(path, reason, field="HIERARCHY")
    return skeleton


def detect_skeleton(joint_names: tuple[str, ...], path: str | Path) -> BvhSkeletonMap:
    """The supported skeleton whose identify_joints the file has; CaptureError listing the supported ones."""
    present = set(joint_names)
    matches = [s for s in bvh_skeletons() if s.matches(present)]
    if len(matches) == 1:
        return check_skeleton(matches[0], joint_names, path)
    if matches:
        reason = f"ambiguous BVH skeleton: matches {', '.join(s.name for s in matches)}"
        raise CaptureError(path, reason, field="HIERARCHY")
    lines = []
    for s in bvh_skeletons():
        missing = [j for j in s.identify_joints if j not in present]
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        lines.append(f"{s.name} (missing {', '.join(missing[:5])}{more})")
    shown = ", ".join(n for n in joint_names if not n.endswith(END_SITE))
    raise CaptureError(
        path,
        f"unknown BVH skeleton with joints [{shown}]; supported skeletons: {'; '.join(lines)}. "
        "Add a schemas/skeletons/bvh_<name>.yaml for it.",
        field="HIERARCHY",
    )


# ---- conversion ------------------------------------------------------------------------------------------------
def _ancestor_clip(clip: BvhClip, names: tuple[str, ...]) -> BvhClip:
    """The clip restricted to the joints ``names`` and their ancestors (file order kept, parents re-indexed;
    channel columns unchanged, so the same (T, C) motion drives it)."""
    index = {n: i for i, n in enumerate(clip.joint_names)}
    keep: set[int] = set()
    for name in names:
        j = index.get(name, -1)
        while j >= 0 and j not in keep:
            keep.add(j)
            j = clip.joints[j].parent
    order = sorted(keep)
    new_index = {old: new for new, old in enumerate(order)}
    joints = tuple(dataclasses.replace(clip.joints[j], parent=new_index.get(clip.joints[j].parent, -1)) for j in order)
    return dataclasses.replace(clip, joints=joints)


def to_smpl24(
    clip: BvhClip, skeleton: BvhSkeletonMap, motion: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """SMPL-24 joint positions (T, 24, 3) in metres and canonical orientations (T, 24, 4) wxyz, Z-up world.

    Orientation of SMPL joint j = M @ G_b @ C_b for its BVH joint b (M: world_to_wbdata, G_b: BVH global rotation,
    C_b: the skeleton's canonical-to-rest axes). ``motion`` replaces the clip's channel values (e.g. repaired).
    """
    clip = _ancestor_clip(clip, skeleton.smpl24_joints)  # FK memory ~ T x (mapped joints), not T x (file joints)
    pos_src, rot_src = forward_kinematics(clip, motion)
    names = clip.joint_names
    index = [names.index(n) for n in skeleton.smpl24_joints]
    pos_m = skeleton.convention.positions(pos_src[:, index] * skeleton.unit_scale_m)
    m = skeleton.convention.world_to_wbdata
    rest = np.stack([skeleton.canonical_to_rest(n) for n in skeleton.smpl24_joints])  # (24, 3, 3)
    canonical = m @ rot_src[:, index] @ rest
    return pos_m, matrix_to_quat_wxyz(canonical)


def _repair_non_finite(clip: BvhClip, config: IngestConfig, path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Frames with NaN/inf channels: marked invalid and held from the previous valid frame, or CaptureError.

    Returns (filled motion (T, C), frame_valid (T,), repair notes).
    """
    valid = np.all(np.isfinite(clip.motion), axis=1)
    num_bad = int(np.count_nonzero(~valid))
    if not num_bad:
        return clip.motion, valid, []
    frame = int(np.argmin(valid))
    where = f"first: frame {frame}, line {clip.first_frame_line + frame}"
    if num_bad / clip.num_frames > config.max_invalid_fraction:
        raise CaptureError(
            path,
            f"NaN/inf channel values in {num_bad} of {clip.num_frames} frames ({where}), "
            f"more than max_invalid_fraction {config.max_invalid_fraction}",
            frame=frame,
            field="MOTION",
        )
    note = f"{num_bad} frame(s) with NaN/inf channel values ({where}) marked invalid, held from the last valid one"
    return hold_fill(clip.motion, valid), valid, [note]


def _check_units(height_m: float, skeleton: BvhSkeletonMap, path: Path) -> None:
    """CaptureError when the estimated subject height shows the skeleton's unit scale does not fit the file."""
    lo, hi = SUBJECT_HEIGHT_RANGE_M
    if not lo <= height_m <= hi:
        raise CaptureError(
            path,
            f"units look wrong: with skeleton '{skeleton.name}' ({skeleton.unit_scale_m} m per unit) the subject "
            f"would be {height_m:.3g} m tall (plausible: {lo}-{hi} m). The file is not in that skeleton's units; "
            f"give it a skeleton schema with the right unit_scale_m (see {Path(skeleton.source).name})",
            field="units",
        )


class BvhReader:
    """BVH motion capture files (CMU cgspeed, LAFAN1, ... as listed in ``schemas/skeletons/bvh_*.yaml``).

    The output keeps the source rate (``1 / Frame Time``) unless ``config.target_fps`` asks for another one.
    ``source`` records the file (path, sha256), the skeleton, its unit scale and frame convention, and the
    source ``frames`` / ``fps`` / ``frame_time_s``.

    Args:
        skeleton: force one skeleton map by name instead of detecting it from the joint names.
    """

    name = "bvh"
    version = 1
    suffixes = (".bvh",)

    def __init__(self, skeleton: str | None = None):
        self.skeleton = skeleton

    def sniff(self, path: Path, head: bytes) -> bool:
        """True when the file starts with ``HIERARCHY`` (after an optional UTF-8 BOM and whitespace)."""
        if head.startswith(_BOM):
            head = head[len(_BOM) :]
        return head.lstrip()[:9].upper() == b"HIERARCHY"

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        """Parse, convert to SMPL-24 in the Z-up world (metres) and validate one BVH file."""
        path = Path(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise CaptureError(path, f"cannot read: {exc.strerror or exc}") from None
        if not raw.strip():
            raise CaptureError(path, "empty file")
        clip = parse_bvh(_decode(raw), path)
        if clip.num_frames < 2:
            reason = f"a motion needs at least 2 frames, the file has {clip.num_frames}"
            raise CaptureError(path, reason, field="Frames")
        if self.skeleton:
            skeleton = check_skeleton(bvh_skeleton(self.skeleton), clip.joint_names, path)
        else:
            skeleton = detect_skeleton(clip.joint_names, path)

        motion, valid, repairs = _repair_non_finite(clip, config, path)
        _check_angles(clip, motion, path)
        pos_m, quat = to_smpl24(clip, skeleton, motion)
        check_positions(
            path,
            pos_m,
            lambda n: f"MOTION ({skeleton.smpl24_joints[n]} position)",
            where=lambda k: f"line {clip.first_frame_line + k}",
        )
        teleports = teleport_frames(pos_m, clip.fps, config.max_joint_speed_m_s, config.lead_in_window_s) & valid
        if teleports.any():
            bad = np.flatnonzero(teleports)
            repairs.append(
                f"{bad.size} frame(s) jump faster than max_joint_speed_m_s {config.max_joint_speed_m_s:g} "
                f"(frames {bad[0]}..{bad[-1]}; e.g. a rest pose before the take): marked invalid, held"
            )
            valid = valid & ~teleports
            pos_m, quat = hold_fill(pos_m, valid), hold_fill(quat, valid)
        height = estimate_subject_height_m(pos_m, valid)
        _check_units(height, skeleton, path)

        fps = clip.fps
        times = np.arange(clip.num_frames) / fps
        if config.target_fps is not None and not np.isclose(config.target_fps, fps, rtol=1e-6):
            target = float(config.target_fps)
            out = resample_uniform(
                times, target, positions={"pos": pos_m}, quaternions_wxyz={"quat": quat}, flags={"valid": valid}
            )
            times, pos_m, quat = out.timestamps_s, out.positions["pos"], out.quaternions_wxyz["quat"]
            valid = out.flags["valid"]
            repairs.append(f"resampled from {fps:g} fps to {target:g} fps (positions linear, rotations SLERP)")
            fps = target
        if times[-1] < config.min_segment_s:
            repairs.append(f"dropped the clip: {times[-1]:.3f} s is shorter than min_segment_s {config.min_segment_s}")
            return CaptureResult(segments=[], repairs=repairs, format=self.name)

        source = {
            "format": "bvh",
            "reader_version": self.version,
            "path": str(path.resolve()),
            "sha256": hashlib.sha256(raw).hexdigest(),
            "skeleton": skeleton.name,
            "skeleton_schema": Path(skeleton.source).name,
            "unit_scale_m": skeleton.unit_scale_m,
            "frame_convention": skeleton.convention.name,
            "joint_rest_frames": skeleton.rest,
            "frames": clip.num_frames,
            "fps": clip.fps,
            "frame_time_s": clip.frame_time_s,
            "repairs": list(repairs),
        }
        try:
            human = HumanMotion(
                joint_pos_world_m=pos_m,
                joint_quat_world_wxyz=quat,
                timestamps_s=times,
                fps=fps,
                subject_height_m=height,
                frame_valid=valid,
                source=source,
            )
        except MotionValidationError as exc:
            raise CaptureError(path, f"invalid motion after conversion: {exc}") from None
        return CaptureResult(segments=[human], repairs=repairs, format=self.name)


def _decode(raw: bytes) -> str:
    """BVH text: UTF-8 (optional BOM); Latin-1 for legacy files with non-UTF-8 joint names."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")
