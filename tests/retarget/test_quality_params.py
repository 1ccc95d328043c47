"""Quality thresholds and measurement parameters (wbdata/retarget/quality/params.py): packaged, overridden,
validated naming the key."""

from __future__ import annotations

import pytest

from wbdata.errors import SchemaError
from wbdata.retarget.quality import QualityParams, Threshold, metric_names, quality_params


def test_quality_params_validation():
    base = quality_params()
    assert isinstance(base, QualityParams) and set(base.thresholds) <= set(metric_names())
    custom = quality_params(
        {"thresholds": {"jitter_mean_abs_jerk_rad_s3": None, "keypoint_pos_err_m.p95": {"suspect": 0.1, "reject": 0.2}}}
    )
    assert "jitter_mean_abs_jerk_rad_s3" not in custom.thresholds
    assert custom.thresholds["keypoint_pos_err_m.p95"] == Threshold(suspect=0.1, reject=0.2)
    with pytest.raises(SchemaError, match=r"thresholds\.bogus.*unknown metric"):
        quality_params({"thresholds": {"bogus": {"suspect": 1.0, "reject": 2.0}}})
    with pytest.raises(SchemaError, match=r"thresholds\.ground_float_m\.p95\.reject"):
        quality_params({"thresholds": {"ground_float_m.p95": {"suspect": 0.1, "reject": 0.05}}})
    with pytest.raises(SchemaError, match=r"measure\.self_collision_stride"):
        quality_params({"measure": {"self_collision_stride": 0}})
    with pytest.raises(SchemaError, match="unknown key"):
        quality_params({"measures": {}})
