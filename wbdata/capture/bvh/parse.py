"""BVH (BioVision Hierarchy) text -> :class:`BvhClip`: the parsed hierarchy and channel values, file units.

A BVH file has a ``HIERARCHY`` (ROOT / JOINT / End Site blocks with an OFFSET and a CHANNELS list each) and a
``MOTION`` block (``Frames:``, ``Frame Time:``, then one line of channel values per frame). Declared sizes are
checked against ``limits:`` of ``schemas/capture/ingest.yaml`` before anything of that size is allocated; every
error names the line and the field.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.capture.limits import check_count, check_fps
from wbdata.errors import CaptureError

#: Suffix naming an End Site after its joint, e.g. "LeftHand/End Site".
END_SITE = "/End Site"

_CHANNELS = {f"{axis}{kind}".lower(): f"{axis}{kind}" for axis in "XYZ" for kind in ("position", "rotation")}
#: A count in the file: ASCII digits only (str.isdigit also takes '²' and other scripts' digits, which int() refuses).
_COUNT_RE = re.compile(r"[0-9]{1,12}")
_MOTION_RE = re.compile(r"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE | re.IGNORECASE)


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
