"""The quality of a retargeted clip: the report and its verdict (:mod:`.report`), the thresholds and measurement
parameters of ``schemas/retarget/quality.yaml`` (:mod:`.params`) and the measurements (:mod:`.measures`,
:func:`quality_report`)."""

from .measures import (
    foot_measures,
    joint_limit_hits,
    keypoint_errors,
    mean_abs_jerk_rad_s3,
    quality_report,
    sole_spheres_world_m,
)
from .params import QUALITY_FILE, QUALITY_KIND, MeasureParams, QualityParams, Threshold, quality_params
from .report import VERDICTS, QualityReport, Stats, Verdict, judge, metric_names

__all__ = [
    "QUALITY_FILE",
    "QUALITY_KIND",
    "VERDICTS",
    "MeasureParams",
    "QualityParams",
    "QualityReport",
    "Stats",
    "Threshold",
    "Verdict",
    "foot_measures",
    "joint_limit_hits",
    "judge",
    "keypoint_errors",
    "mean_abs_jerk_rad_s3",
    "metric_names",
    "quality_params",
    "quality_report",
    "sole_spheres_world_m",
]
