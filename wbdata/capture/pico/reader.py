"""PICO 4 Ultra / XRoboToolkit recorded tracking files (``trackingData_YYYYMMDD_HHMMSS.txt``) -> HumanMotion.

The reader: parse (:mod:`~wbdata.capture.pico.parse`), check (:mod:`~wbdata.capture.pico.checks`), convert
(:mod:`~wbdata.capture.pico.convert`), then the timeline and one HumanMotion per segment.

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
untracked device has ``valid`` False and holds its last tracked pose.

Video: an ``.mp4`` beside the file (``<stem>.mp4``, or the Unity client's ``CameraRecord_<stamp>.mp4`` for
``trackingData_<stamp>.txt``) becomes ``HumanMotion.video``. The header stamps the video's first frame, so
``offset_s = (timeStampNs of the segment's first sample - header timeStampNs) * 1e-9`` (without a header: from the
first frame line, and noted).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbdata.capture.anthropometry import estimate_subject_height_m
from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.pico.checks import check_handedness, check_units, check_values, describe_runs, frozen_frames
from wbdata.capture.pico.convert import Channels, mirror_z, to_wbdata, tracked_sources
from wbdata.capture.pico.format import FRAME_KEYS, HANDS, HEADER_KEYS, IDENTITY_WXYZ, PicoFormat, pico_format
from wbdata.capture.pico.parse import RawRecording, parse_recording
from wbdata.capture.resample import SourceLabels, TimelinePlan, hold_fill, plan_timeline, resample_uniform
from wbdata.errors import CaptureError, MotionValidationError
from wbdata.io import sha256_file
from wbdata.motion import HumanMotion, PoseTrack, VideoRef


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
        if b'"timeStampNs"' in first and any(f'"{k}"'.encode() in first for k in HEADER_KEYS + FRAME_KEYS):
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
        check_values(path, raw, fmt)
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
        reach_m = check_units(path, raw.body[valid, :, :3], fmt)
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
        frozen[kept] = frozen_frames(raw.body[kept], times_s[kept], config.frozen_after_s) & ~no_body[kept]
        valid = ~no_body & ~frozen
        n_kept = kept.shape[0]
        n_invalid = int(n_kept - valid[kept].sum())
        if n_invalid == 0:
            return valid
        parts = []
        if no_body[kept].any():
            parts.append(
                f"{int(no_body[kept].sum())} without a tracked body (all-zero or missing joints: "
                f"{describe_runs(no_body[kept], raw.lines[kept])})"
            )
        if frozen.any():
            parts.append(
                f"{int(frozen.sum())} frozen for more than frozen_after_s {config.frozen_after_s} s "
                f"({describe_runs(frozen[kept], raw.lines[kept])})"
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
    ) -> tuple[Channels, float | None]:
        """Convert body, hands and devices to the wbdata world, check handedness, hold-fill untracked samples."""
        conv = fmt.convention
        mirror = mirror_z if config.pico_handedness == "left" else (lambda poses: poses)
        channels = Channels()
        body_pos_world_m, body_quat_world_wxyz = to_wbdata(mirror(raw.body), conv, joint_frames=True)
        agreement = check_handedness(path, body_pos_world_m[valid], fmt, config.pico_handedness)
        if agreement is None:
            repairs.append("handedness not checked: no frame with a usable foot direction")
        channels.add("body", hold_fill(body_pos_world_m, valid), hold_fill(body_quat_world_wxyz, valid), valid)
        if raw.hands is not None:
            hand_pos_world_m, hand_quat_world_wxyz = to_wbdata(mirror(raw.hands), conv, joint_frames=False)
            for side, key in enumerate(HANDS):
                active = raw.hand_active[:, side]
                hand_pos_world_m[:, side] = hold_fill(hand_pos_world_m[:, side], active, np.zeros(3))
                hand_quat_world_wxyz[:, side] = hold_fill(hand_quat_world_wxyz[:, side], active, IDENTITY_WXYZ)
                inactive = ~active[kept]
                if inactive.any():
                    repairs.append(
                        f"{key} inactive in {int(inactive.sum())} of {kept.shape[0]} frames "
                        f"({describe_runs(inactive, raw.lines[kept])}): hand_active False, pose held"
                    )
            channels.add("hands", hand_pos_world_m, hand_quat_world_wxyz, raw.hand_active)
        for name, (poses, tracked) in tracked_sources(raw, fmt).items():
            pos_world_m, quat_world_wxyz = to_wbdata(mirror(poses), conv, joint_frames=False)
            channels.add(
                f"device/{name}",
                hold_fill(pos_world_m, tracked, np.zeros(3)),
                hold_fill(quat_world_wxyz, tracked, IDENTITY_WXYZ),
                tracked,
            )
        return channels, agreement

    @staticmethod
    def _segments(
        path: Path,
        raw: RawRecording,
        times_s: np.ndarray,
        plan: TimelinePlan,
        channels: Channels,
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
