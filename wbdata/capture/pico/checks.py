"""Checks on a parsed PICO recording: finite values and unit quaternions of every trusted pose, metres (not cm or
mm), frozen tracking, and handedness against anatomy (a mirrored stream is rejected naming ``pico_handedness``).

Each rejection is a CaptureError naming the line and the field; thresholds come from ``schemas/capture/pico.yaml``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from wbdata.capture.limits import check_positions
from wbdata.capture.pico.format import CONTROLLERS, HANDS, PicoFormat
from wbdata.capture.pico.parse import RawRecording
from wbdata.errors import CaptureError


def check_values(path: Path, raw: RawRecording, fmt: PicoFormat) -> None:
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
        (raw.controllers, raw.controller_valid, raw.controller_valid, lambda j: f"Controller.{CONTROLLERS[j]}.pose"),
    ]
    if raw.hands is not None:
        for side, key in enumerate(HANDS):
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


def check_units(path: Path, body_pos: np.ndarray, fmt: PicoFormat) -> float:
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


def frozen_frames(body: np.ndarray, times_s: np.ndarray, frozen_after_s: float) -> np.ndarray:
    """(F,) True for frames bit-identical to the previous one, inside a run lasting more than ``frozen_after_s``
    (measured from the run's first frame, which stays valid)."""
    same = np.zeros(body.shape[0], bool)
    same[1:] = np.all(body[1:] == body[:-1], axis=(1, 2))
    starts = np.flatnonzero(~same)
    ends = np.r_[starts[1:] - 1, body.shape[0] - 1]
    long_run = (times_s[ends] - times_s[starts]) > frozen_after_s
    return same & long_run[np.cumsum(~same) - 1]


def describe_runs(mask: np.ndarray, lines: np.ndarray, limit: int = 4) -> str:
    """'line 7' / 'lines 10-14, 80-91' for the runs of True in ``mask`` (source line numbers)."""
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    runs = [
        f"{lines[a]}" if a == b else f"{lines[a]}-{lines[b]}"
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1)
    ]
    more = f" and {len(runs) - limit} more" if len(runs) > limit else ""
    return ("line " if runs == [runs[0]] and "-" not in runs[0] else "lines ") + ", ".join(runs[:limit]) + more


def check_handedness(path: Path, pos_world_m: np.ndarray, fmt: PicoFormat, handedness: str) -> float | None:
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
