"""What the robot-file readers share: values -> validated arrays (shapes, names, rates), the :class:`Track` a reader
fills in wbdata conventions, and :func:`finish`, which checks it and builds the one RobotMotion.

Every reader validates shapes (the error names the field and the expected shape), NaN/inf (frame and field), root
quaternion norms (zero/garbage -> error with the frame, slightly off -> renormalised), joint units (|q| above a full
turn -> "looks like degrees"; values outside the G1 limits are kept, the labeller reports ranges) and fps > 0. The
bounds live in ``schemas/capture/robot_files.yaml``. ``IngestConfig.target_fps`` resamples (linear joints and
position, slerp root); a motion shorter than ``min_segment_s`` yields no segment. Frames in errors are 0-based
sample indices (for CSVs: data rows, header and blank lines not counted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.limits import check_fps, check_positions
from wbdata.capture.resample import resample_uniform
from wbdata.capture.robot_files.bounds import RobotFileBounds, robot_file_bounds
from wbdata.errors import CaptureError, MotionValidationError
from wbdata.io import sha256_file
from wbdata.motion import RobotMotion
from wbdata.skeleton import g1_joint_names


def shape_text(shape: tuple[int | None, ...]) -> str:
    """'(T, 3)', '(T, N, 4)': None is T (frames) on the first axis, N (any length) elsewhere."""
    dims = [str(s) if s is not None else ("T" if axis == 0 else "N") for axis, s in enumerate(shape)]
    return "(" + ", ".join(dims) + ")"


def float_array(path: Path, field: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (None = any length); CaptureError naming the field otherwise."""
    try:
        arr = np.asarray(value)
        if arr.dtype == object:  # only reachable for trusted pickles / object arrays
            arr = arr.astype(np.float64)
    except (ValueError, TypeError, OverflowError) as exc:  # OverflowError: an int like 10**400 from a pickle
        raise CaptureError(path, f"expected numbers of shape {shape_text(shape)}: {exc}", field=field) from None
    if arr.dtype.kind not in "iuf":
        raise CaptureError(path, f"expected numbers, found dtype {arr.dtype}", field=field)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise CaptureError(path, f"expected shape {shape_text(shape)}, got {arr.shape}", field=field)
    return arr.astype(np.float64, copy=False)


def as_array(path: Path, field: str, value: Any) -> np.ndarray:
    try:
        return np.asarray(value)
    except (ValueError, TypeError, OverflowError) as exc:  # ragged lists from a pickle
        raise CaptureError(path, f"not an array: {exc}", field=field) from None


def frame_rate_hz(path: Path, field: str, value: Any) -> float:
    """One positive, finite rate (Hz) from a scalar, a 0-d or a one-element array."""
    arr = as_array(path, field, value)
    if arr.dtype.kind not in "iuf" or arr.size != 1:
        raise CaptureError(
            path, f"expected one positive number (Hz), found {arr.dtype} of shape {arr.shape}", field=field
        )
    fps = float(arr.reshape(-1)[0])
    if not math.isfinite(fps) or fps <= 0:
        raise CaptureError(path, f"expected a positive frame rate (Hz), got {fps}", field=field)
    return check_fps(path, fps, field)


def name_list(path: Path, field: str, value: Any) -> list[str]:
    arr = as_array(path, field, value)
    if arr.dtype.kind not in "USO" or arr.ndim != 1:
        raise CaptureError(path, f"expected a list of names, found {arr.dtype} of shape {arr.shape}", field=field)
    return [item.decode("utf-8", "replace") if isinstance(item, bytes) else str(item) for item in arr.tolist()]


def sdk_order(path: Path, field: str, value: Any) -> np.ndarray:
    """Column index per SDK joint: ``q_sdk = q_file[:, index]``, from the file's joint names."""
    names = name_list(path, field, value)
    expected = g1_joint_names()
    if len(names) != len(expected) or len(set(names)) != len(names):
        raise CaptureError(
            path, f"expected the {len(expected)} distinct G1 joint names, got {len(names)} names", field=field
        )
    missing = [n for n in expected if n not in names]
    if missing:
        unknown = [n for n in names if n not in expected]
        raise CaptureError(path, f"not the G1 29-DoF joints: missing {missing[:3]}, unknown {unknown[:3]}", field=field)
    return np.array([names.index(n) for n in expected])


@dataclass(frozen=True)
class Track:
    """A robot file's content in wbdata conventions (wxyz, SDK order), values not yet checked.

    ``*_fields`` label each column for error messages (the file's own field names); ``quat_field`` labels the
    quaternion as a whole.
    """

    root_pos_m: np.ndarray
    root_quat_wxyz: np.ndarray
    joint_pos_rad: np.ndarray
    fps: float
    pos_fields: tuple[str, ...]
    quat_field: str
    quat_fields: tuple[str, ...]
    joint_fields: tuple[str, ...]


def columns(base: str, labels: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{base}[{label}]" for label in labels)


def check_finite(path: Path, arr: np.ndarray, fields: tuple[str, ...]) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        frame, col = (int(i) for i in np.argwhere(bad)[0])
        raise CaptureError(path, f"value is {arr[frame, col]} (not a finite number)", frame=frame, field=fields[col])


def unit_root_quats(path: Path, track: Track, bounds: RobotFileBounds) -> tuple[np.ndarray, list[str]]:
    """Renormalise near-unit root quaternions; reject zero / garbage ones naming the frame."""
    norm = np.linalg.norm(track.root_quat_wxyz, axis=1)
    off = np.abs(norm - 1.0)
    bad = off > bounds.root_quaternion.renormalise_within
    if bad.any():
        frame = int(np.argmax(bad))
        raise CaptureError(
            path,
            f"root quaternion has norm {norm[frame]:.4g} (zero or garbage, a rotation has norm 1)",
            frame=frame,
            field=track.quat_field,
        )
    repairs = []
    if off.max() > bounds.root_quaternion.report_above:
        count = int(np.count_nonzero(off > bounds.root_quaternion.report_above))
        repairs.append(f"renormalised {count} root quaternions (max |norm - 1| = {off.max():.2g})")
    return track.root_quat_wxyz / norm[:, None], repairs


def check_joint_units(path: Path, track: Track, bounds: RobotFileBounds) -> None:
    over = np.abs(track.joint_pos_rad) > bounds.joint_positions.max_abs_rad
    if over.any():
        frame, joint = (int(i) for i in np.argwhere(over)[0])
        value = track.joint_pos_rad[frame, joint]
        raise CaptureError(
            path,
            f"joint position {value:.4g} is beyond a full turn ({bounds.joint_positions.max_abs_rad:.4g} rad): "
            "the values look like degrees, not radians (convert with numpy.deg2rad)",
            frame=frame,
            field=track.joint_fields[joint],
        )


def resample(track: Track, target_fps: float) -> Track:
    """Resample to ``target_fps`` over the same time span: linear position and joints, slerp root quaternion."""
    times_s = np.arange(track.joint_pos_rad.shape[0]) / track.fps
    out = resample_uniform(
        times_s,
        target_fps,
        positions={"root_pos": track.root_pos_m, "joints": track.joint_pos_rad},
        quaternions_wxyz={"root_quat": track.root_quat_wxyz},
    )
    return replace(
        track,
        root_pos_m=out.positions["root_pos"],
        root_quat_wxyz=out.quaternions_wxyz["root_quat"],
        joint_pos_rad=out.positions["joints"],
        fps=out.fps,
    )


def finish(
    path: Path, reader: RobotReaderBase, track: Track, config: IngestConfig, details: dict[str, Any]
) -> CaptureResult:
    """Check values, apply target_fps / min_segment_s, and build the CaptureResult with one RobotMotion."""
    bounds = robot_file_bounds()
    num_frames = track.joint_pos_rad.shape[0]
    if num_frames < 2:
        raise CaptureError(path, f"a motion needs at least 2 frames, the file has {num_frames}")
    check_finite(path, track.root_pos_m, track.pos_fields)
    check_positions(path, track.root_pos_m, lambda col: track.pos_fields[col])
    check_finite(path, track.root_quat_wxyz, track.quat_fields)
    check_finite(path, track.joint_pos_rad, track.joint_fields)
    quat, repairs = unit_root_quats(path, track, bounds)
    track = replace(track, root_quat_wxyz=quat)
    check_joint_units(path, track, bounds)

    duration_s = (num_frames - 1) / track.fps
    if duration_s < config.min_segment_s:
        repairs.append(
            f"dropped the motion: {duration_s:.3f} s is shorter than min_segment_s ({config.min_segment_s} s)"
        )
        return CaptureResult(segments=[], repairs=repairs, format=reader.name)
    conversions = list(details.pop("conversions", []))
    source_fps = track.fps
    if config.target_fps is not None and not math.isclose(config.target_fps, track.fps, rel_tol=1e-9):
        track = resample(track, config.target_fps)
        if track.joint_pos_rad.shape[0] < 2:
            raise CaptureError(path, f"too short to resample to {config.target_fps} Hz")
        conversions.append(f"resampled from {source_fps:g} Hz to {track.fps:g} Hz")
    source = {
        "format": reader.name,
        "path": str(path.resolve()),
        "sha256": sha256_file(path),
        "reader_version": reader.version,
        "fps": track.fps,
        "frames": int(track.joint_pos_rad.shape[0]),
        "source_fps": source_fps,
        "source_frames": num_frames,
        **details,
        "conversions": conversions,
        "repairs": list(repairs),
    }
    try:
        motion = RobotMotion(
            root_pos_world_m=track.root_pos_m,
            root_quat_world_wxyz=track.root_quat_wxyz,
            joint_pos_rad=track.joint_pos_rad,
            fps=track.fps,
            source=source,
        )
    except MotionValidationError as exc:  # the checks above should make this unreachable
        raise CaptureError(path, f"invalid robot motion: {exc}") from None
    return CaptureResult(segments=[motion], repairs=repairs, format=reader.name)


def require_nonempty_file(path: Path) -> None:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise CaptureError(path, f"cannot read the file: {exc.strerror or exc}") from None
    if not path.is_file():
        raise CaptureError(path, "not a file")
    if size == 0:
        raise CaptureError(path, "empty file")


class RobotReaderBase:
    name = ""
    version = 1
    suffixes: tuple[str, ...] = ()
