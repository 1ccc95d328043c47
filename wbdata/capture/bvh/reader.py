"""BVH motion capture files -> HumanMotion (SMPL-24, Z-up world, metres, canonical joint frames).

Parse (:mod:`~wbdata.capture.bvh.parse`), match the skeleton (:mod:`~wbdata.capture.bvh.skeleton_map`,
``schemas/skeletons/bvh_*.yaml``), convert (:mod:`~wbdata.capture.bvh.convert`), then repair and check: NaN/inf
frames are held (or the file refused beyond ``max_invalid_fraction``), teleports are marked invalid, the subject's
height must fit the skeleton's unit scale; the source rate is kept unless ``target_fps`` asks for another one.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from wbdata.capture.anthropometry import estimate_subject_height_m
from wbdata.capture.base import CaptureResult
from wbdata.capture.bvh.convert import to_smpl24
from wbdata.capture.bvh.fk import check_angles
from wbdata.capture.bvh.parse import BvhClip, parse_bvh
from wbdata.capture.bvh.skeleton_map import BvhSkeletonMap, bvh_skeleton, check_skeleton, detect_skeleton
from wbdata.capture.config import IngestConfig
from wbdata.capture.discontinuity import teleport_frames
from wbdata.capture.limits import check_positions
from wbdata.capture.resample import hold_fill, resample_uniform
from wbdata.errors import CaptureError, MotionValidationError
from wbdata.motion import SUBJECT_HEIGHT_RANGE_M, HumanMotion

_BOM = b"\xef\xbb\xbf"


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
        check_angles(clip, motion, path)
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
