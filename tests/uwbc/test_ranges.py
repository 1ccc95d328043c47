"""The per-profile range report (wbdata/uwbc/ranges.py) counts out-of-range frames exactly."""

from __future__ import annotations

import numpy as np

from wbdata.uwbc.profiles import load_profile
from wbdata.uwbc.ranges import range_report
from wbdata.uwbc.spec import default_spec

SPEC = default_spec()


def test_range_report_counts_exactly():
    amo = load_profile("amo")  # vx [-0.5, 0.5], vy [-0.4, 0.4]
    u = np.zeros((10, 56), np.float32)
    valid = np.ones((10, 56), bool)
    u[:, 0] = [0.0, 0.5, -0.5, 0.51, -0.6, 2.0, 0.1, 0.7, 0.0, 0.0]  # 0.5 and -0.5 are inside
    valid[7, 0] = False  # an out-of-range value on an invalid frame is not counted
    u[:, 1] = [0.4, -0.4, 0.41, 0, 0, 0, 0, 0, 0, 0]  # float32(0.4) > 0.4, still inside
    u[:, 15] = [0, 0, 0, 0, 0, 0, 0, 0, 0, 1.6]  # torso yaw [-1.57, 1.57]
    report = range_report(u, valid, amo, SPEC)
    vx = report["fields"]["base_lin_vel.x"]
    assert (vx["frames_valid"], vx["frames_below"], vx["frames_above"], vx["frames_outside"]) == (9, 1, 2, 3)
    assert vx["fraction_outside"] == 3 / 9
    assert (vx["min"], vx["max"]) == (-0.6000000238418579, 2.0)
    vy = report["fields"]["base_lin_vel.y"]
    assert (vy["frames_above"], vy["frames_below"]) == (1, 0)
    assert report["fields"]["torso_orient.yaw"]["frames_outside"] == 1
    assert report["fields"]["torso_orient.roll"]["frames_outside"] == 0
    assert "pelvis_height.z" not in report["fields"]  # no range in the AMO profile
    assert set(report["fields"]) == {
        "base_lin_vel.x",
        "base_lin_vel.y",
        "torso_orient.roll",
        "torso_orient.pitch",
        "torso_orient.yaw",
    }
    # frames with some field outside: 3, 4, 5 (vx), 2 (vy), 9 (torso yaw)
    assert report["frames_any_outside"] == 5


def test_range_report_for_joint_limits():
    sonic = load_profile("sonic")
    u = np.zeros((4, 56))
    u[1, 16 + 3] = -0.2  # left knee below -0.087267
    u[2, 31 + 12] = 40.0  # waist yaw velocity above 32 rad/s
    report = range_report(u, np.ones((4, 56), bool), sonic, SPEC)
    assert report["fields"]["lower_q.left_knee_joint"]["frames_below"] == 1
    assert report["fields"]["lower_dq.waist_yaw_joint"]["frames_above"] == 1
    assert report["frames_any_outside"] == 2
    empty = range_report(u, np.zeros((4, 56), bool), sonic, SPEC)
    assert empty["fields"]["lower_q.left_knee_joint"] == {
        **empty["fields"]["lower_q.left_knee_joint"],
        "frames_valid": 0,
        "fraction_outside": 0.0,
        "min": None,
    }
