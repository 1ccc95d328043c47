"""The quality verdict from the thresholds (wbdata/retarget/quality/report.py)."""

from __future__ import annotations

from wbdata.retarget.quality import Threshold, judge


def test_judge_thresholds():
    thresholds = {"a": Threshold(suspect=1.0, reject=2.0), "b": Threshold(suspect=0.0, reject=0.5)}
    assert judge({"a": 0.5, "b": 0.0}, thresholds) == ("ok", [])
    verdict, reasons = judge({"a": 1.5, "b": None}, thresholds)  # unmeasured metrics flag nothing
    assert verdict == "suspect" and reasons == ["suspect: a = 1.5 > 1"]
    verdict, reasons = judge({"a": 1.5, "b": 0.7}, thresholds)
    assert verdict == "reject" and len(reasons) == 2 and reasons[1].startswith("reject: b = 0.7")
    assert judge({"a": 2.0}, thresholds)[0] == "suspect"  # strictly above: equal to reject is not a rejection
