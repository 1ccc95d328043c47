"""PICO checks (wbdata/capture/pico/checks.py): non-finite values, non-unit quaternions, millimetres, mirrored
streams, frozen and missing bodies are found and named (line, field), or marked invalid and held."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.capture.pico.helpers import (
    CONFIG,
    READER,
    edit,
    read_error,
    write,
)


def _negate(s: str) -> str:
    return s if s == "0" else s[1:] if s.startswith("-") else "-" + s


def _mirror_pose(p: str) -> str:
    v = p.split(",")
    for i in (2, 3, 4):  # z, qx, qy
        v[i] = _negate(v[i])
    return ",".join(v)


@pytest.mark.parametrize(
    ("where", "value", "field"),
    [
        (("Body", 5), "NaN", "Body.joints[5].p"),
        (("Body", 0), "Infinity", "Body.joints[0].p"),
        (("Hand", 3), "-Infinity", "Hand.rightHand.HandJointLocations[3].p"),
    ],
)
def test_non_finite_values_name_line_and_field(tmp_path, short_lines, where, value, field):
    def poison(frame):
        part, j = where
        entry = frame["Body"]["joints"][j] if part == "Body" else frame["Hand"]["rightHand"]["HandJointLocations"][j]
        vals = entry["p"].split(",")
        vals[1] = value
        entry["p"] = ",".join(vals)

    err = read_error(write(tmp_path / "nan.txt", edit(short_lines, 50, poison)))
    assert err.field == field and "line 50" in str(err) and "non-finite" in str(err)


def test_all_zero_joints_are_invalid_frames_filled_by_holding(tmp_path, short_lines):
    lines = list(short_lines)

    def zero(frame):
        for joint in frame["Body"]["joints"]:
            joint["p"] = "0,0,0,0,0,0,0"

    for n in range(200, 210):
        lines = edit(lines, n, zero)
    result = READER.read(write(tmp_path / "zeros.txt", lines), CONFIG)
    m = result.segments[0]
    t_bad = [
        (int(json.loads(lines[n - 1])["timeStampNs"]) - int(json.loads(lines[1])["timeStampNs"])) * 1e-9
        for n in (200, 209)
    ]
    inside = (m.timestamps_s > t_bad[0] + 0.02) & (m.timestamps_s < t_bad[1] - 0.02)
    assert inside.sum() >= 5 and not m.frame_valid[inside].any()
    assert m.frame_valid.sum() > 0.95 * m.num_frames
    held = m.joint_pos_world_m[inside]
    np.testing.assert_allclose(held, np.broadcast_to(held[0], held.shape))
    assert any("all-zero" in r and "lines 200-209" in r and "holding" in r for r in result.repairs)


def test_frozen_body_is_invalid_but_a_short_repeat_is_not(tmp_path, short_lines):
    def freeze(first: int, last: int) -> list[str]:
        body = json.loads(short_lines[first - 1])["Body"]
        lines = list(short_lines)
        for n in range(first + 1, last + 1):
            lines = edit(lines, n, lambda f: f.update(Body=body))
        return lines

    result = READER.read(write(tmp_path / "frozen.txt", freeze(200, 230)), CONFIG)
    m = result.segments[0]
    # lines 201-230 are invalid: a sample is invalid iff it lies strictly between lines 200 and 231
    t0 = json.loads(short_lines[1])["timeStampNs"]
    t200, t231 = ((json.loads(short_lines[n - 1])["timeStampNs"] - t0) * 1e-9 for n in (200, 231))
    expect = (m.timestamps_s > t200) & (m.timestamps_s < t231)
    assert expect.sum() > 20
    np.testing.assert_array_equal(m.frame_valid, ~expect)
    assert any("frozen" in r and "lines 201-230" in r for r in result.repairs)
    short = READER.read(write(tmp_path / "short_freeze.txt", freeze(200, 204)), CONFIG).segments[0]
    assert short.frame_valid.all()  # ~56 ms of repeats is below frozen_after_s


def test_too_many_invalid_frames_rejects_the_capture(tmp_path, short_lines):
    lines = list(short_lines)
    for n in range(2, int(0.6 * len(lines))):
        lines = edit(lines, n, lambda f: f.pop("Body"))
    err = read_error(write(tmp_path / "lost.txt", lines))
    assert "max_invalid_fraction" in str(err) and "lost.txt" in str(err)


def test_millimetre_positions_are_rejected(tmp_path, short_lines):
    def scale(frame):
        for joint in frame["Body"]["joints"]:
            v = joint["p"].split(",")
            joint["p"] = ",".join([f"{1000 * float(x):.1f}" for x in v[:3]] + v[3:])

    lines = list(short_lines)
    for n in range(2, len(lines) + 1):
        lines = edit(lines, n, scale)
    err = read_error(write(tmp_path / "mm.txt", lines))
    assert "positions look like millimetres" in str(err)


def test_mirrored_data_is_detected_and_pico_handedness_left_reads_it(tmp_path, short_lines, short_motion):
    def mirror(frame):
        for joint in frame["Body"]["joints"]:
            joint["p"] = _mirror_pose(joint["p"])
        for hand in frame["Hand"].values():
            for loc in hand["HandJointLocations"]:
                loc["p"] = _mirror_pose(loc["p"])
        frame["Head"]["pose"] = _mirror_pose(frame["Head"]["pose"])

    lines = [short_lines[0]]
    for line in short_lines[1:]:
        frame = json.loads(line)
        mirror(frame)
        lines.append(json.dumps(frame, separators=(",", ":")))
    path = write(tmp_path / "mirrored.txt", lines)
    err = read_error(path)
    assert "mirrored" in str(err) and "pico_handedness" in str(err) and "'left'" in str(err)
    fixed = READER.read(path, CONFIG.with_overrides(pico_handedness="left")).segments[0]
    np.testing.assert_allclose(fixed.joint_pos_world_m, short_motion.joint_pos_world_m, atol=1e-9)
    np.testing.assert_allclose(fixed.hand_joint_pos_world_m, short_motion.hand_joint_pos_world_m, atol=1e-9)
    np.testing.assert_allclose(fixed.devices["head"].pos_world_m, short_motion.devices["head"].pos_world_m, atol=1e-9)
    assert fixed.source["handedness"] == "left"


def test_non_unit_quaternion_names_line_and_field(tmp_path, short_lines):
    def fn(frame):
        v = frame["Body"]["joints"][3]["p"].split(",")
        v[6] = "3.0"
        frame["Body"]["joints"][3]["p"] = ",".join(v)

    err = read_error(write(tmp_path / "qnorm.txt", edit(short_lines, 6, fn)))
    assert err.field == "Body.joints[3].p" and "line 6" in str(err) and "quaternion norm" in str(err)
