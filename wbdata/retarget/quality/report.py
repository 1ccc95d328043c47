"""The quality report of a retargeted clip (:class:`QualityReport`), its flat metrics and the verdict from the
thresholds (:func:`judge`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np

if TYPE_CHECKING:
    from .params import Threshold

Verdict = Literal["ok", "suspect", "reject"]
VERDICTS: tuple[str, ...] = get_args(Verdict)


@dataclass(frozen=True)
class Stats:
    """mean / p95 / max of a sample; all None for an empty sample."""

    mean: float | None = None
    p95: float | None = None
    max: float | None = None

    @classmethod
    def of(cls, samples: np.ndarray) -> Stats:
        x = np.asarray(samples, dtype=np.float64).ravel()
        if x.size == 0:
            return cls()
        return cls(float(np.mean(x)), float(np.percentile(x, 95)), float(np.max(x)))


_STATS_FIELDS = (
    "keypoint_pos_err_m",
    "keypoint_ori_err_rad",
    "foot_skating_m_s",
    "ground_penetration_m",
    "ground_float_m",
)
# Scalar metrics that are worse when larger (so "above a threshold" flags); the report holds more figures.
_SCALAR_METRICS = (
    "ground_penetration_any_frame_max_m",
    "self_penetration_fraction",
    "self_penetration_max_depth_m",
    "joint_limit_hit_fraction",
    "jitter_mean_abs_jerk_rad_s3",
    "ik_nonconverged_fraction",
)


def metric_names() -> tuple[str, ...]:
    """Names of the flat metrics that thresholds may refer to (``QualityReport.metrics()`` keys)."""
    return tuple(f"{s}.{k}" for s in _STATS_FIELDS for k in ("mean", "p95", "max")) + _SCALAR_METRICS


@dataclass(frozen=True)
class QualityReport:
    """Quality of one retargeted clip; see the module docstring for how each figure is measured.

    Attributes:
        verdict: "ok", "suspect" or "reject".
        reasons: one readable line per flag.
        frames: number of frames; fps: their rate, Hz.
        solve_seconds: wall time of the IK loop, s; frames_per_second: frames / solve_seconds.
        keypoint_pos_err_m, keypoint_ori_err_rad: statistics over frames of the per-frame mean error.
        keypoint_pos_err_by_target_m, keypoint_ori_err_by_target_rad: mean error of each target frame.
        contact_fraction: fraction of (frame, foot) samples with the foot planted.
        foot_skating_m_s: sole horizontal speed over planted (frame, foot) samples, m/s.
        ground_penetration_m, ground_float_m: lowest sole point below / above z = 0 over planted samples, m.
        ground_penetration_any_frame_max_m: deepest sole point below z = 0 in any frame, m.
        self_penetration_frames: checked frames deeper than the threshold;
        self_penetration_frames_checked, self_collision_stride, self_penetration_max_depth_m (m),
        self_penetration_pairs: 'body_a|body_b' -> frames where that pair was the deepest beyond the threshold.
        self_collision_note: what to know about the geometry checked ("" for the official meshes).
        self_collision_geometry: "official_meshes" or "embedded_hulls" (``wbdata.retarget.collision``).
        joint_limit_hit_fraction: fraction of frames with a joint within epsilon of a limit;
        joint_limit_hits_by_joint: that fraction per joint (joints that hit at all).
        jitter_mean_abs_jerk_rad_s3: mean |jerk| of q over frames and joints (None for fewer than 4 frames).
        ik_nonconverged_fraction: fraction of frames whose IK did not converge.
    """

    verdict: str
    reasons: list[str]
    frames: int
    fps: float
    solve_seconds: float
    frames_per_second: float | None
    keypoint_pos_err_m: Stats
    keypoint_ori_err_rad: Stats
    keypoint_pos_err_by_target_m: dict[str, float]
    keypoint_ori_err_by_target_rad: dict[str, float]
    contact_fraction: float
    foot_skating_m_s: Stats
    ground_penetration_m: Stats
    ground_float_m: Stats
    ground_penetration_any_frame_max_m: float | None
    self_penetration_frames: int | None
    self_penetration_frames_checked: int | None
    self_collision_stride: int
    self_penetration_max_depth_m: float | None
    self_penetration_pairs: dict[str, int]
    self_collision_note: str
    self_collision_geometry: str
    joint_limit_hit_fraction: float | None
    joint_limit_hits_by_joint: dict[str, float]
    jitter_mean_abs_jerk_rad_s3: float | None
    ik_nonconverged_fraction: float

    @property
    def self_penetration_fraction(self) -> float | None:
        if not self.self_penetration_frames_checked:
            return None
        return self.self_penetration_frames / self.self_penetration_frames_checked

    def metrics(self) -> dict[str, float | None]:
        """The flat metrics that thresholds refer to (see :func:`metric_names`)."""
        out: dict[str, float | None] = {}
        for name in _STATS_FIELDS:
            stats = getattr(self, name)
            for key in ("mean", "p95", "max"):
                out[f"{name}.{key}"] = getattr(stats, key)
        for name in _SCALAR_METRICS:
            out[name] = getattr(self, name)
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-able: nested plain types, None for what could not be measured (never NaN)."""
        out = dataclasses.asdict(self)
        out["self_penetration_fraction"] = self.self_penetration_fraction
        return out


def judge(metrics: Mapping[str, float | None], thresholds: Mapping[str, Threshold]) -> tuple[str, list[str]]:
    """Verdict (the worst flag; "ok" without any) and one reason per flagged metric, in threshold order."""
    rank = 0
    reasons = []
    for name, threshold in thresholds.items():
        value = metrics.get(name)
        if value is None:
            continue
        if value > threshold.reject:
            rank = max(rank, 2)
            reasons.append(f"reject: {name} = {value:.4g} > {threshold.reject:g}")
        elif value > threshold.suspect:
            rank = max(rank, 1)
            reasons.append(f"suspect: {name} = {value:.4g} > {threshold.suspect:g}")
    return VERDICTS[rank], reasons
