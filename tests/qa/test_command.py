"""``wbdata qa`` (wbdata/commands/qa.py -> wbdata.qa.for_file.qa_for_file, on wbdata.api): a robot CSV is labelled
and recorded, a human capture retargeted first; bad input is one line and exit status 1."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wbdata.cli import cli
from wbdata.qa.readback import read_recording_index

CSV_FPS = 30.0


def robot_csv(path, num_frames=45):
    """A robot CSV (x y z qx qy qz qw + 29 joints, SDK order): walking along +x at 0.5 m/s, swinging joints."""
    t = np.arange(num_frames) / CSV_FPS
    rows = np.zeros((num_frames, 36))
    rows[:, 0] = 0.5 * t
    rows[:, 2] = 0.78
    rows[:, 6] = 1.0  # qw
    rows[:, 7:] = 0.2 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


def invoke(*args):
    return CliRunner().invoke(cli, ["qa", *[str(a) for a in args]], catch_exceptions=False)


def test_robot_csv_is_labelled_and_recorded(tmp_path):
    out = tmp_path / "walk.rrd"
    result = invoke(
        robot_csv(tmp_path / "walk.csv"),
        "-o",
        out,
        "--csv-fps",
        CSV_FPS,
        "--no-gate",
        "--profiles",
        "sonic,homie",
        "--json",
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["output"] == str(out) and summary["kind"] == "robot" and summary["verdict"] is None
    assert summary["frames"] == 45 and summary["time_range_s"] == pytest.approx([0.0, 44 / CSV_FPS], abs=1e-9)
    assert summary["profiles"] == ["homie", "sonic"] and summary["gate"] is False  # labelled in name order
    paths = read_recording_index(out).entity_paths
    assert {"/uwbc/base_lin_vel", "/robot/links", "/labels/masks"} <= paths
    assert not any(p.startswith("/human") for p in paths)


def test_human_capture_is_retargeted_labelled_and_recorded_with_the_gate(tmp_path):
    from wbdata.sample_data import sample_capture_path

    out = tmp_path / "pico.rrd"
    result = invoke(sample_capture_path(), "-o", out, "--gate-cache", tmp_path / "cache")
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f"wrote      {out} (human pico segment 0, 430 frames, 0-8.58 s")
    index = read_recording_index(out)
    assert {"/human/joints", "/errors/keypoint_pos_m", "/gate/g", "/quality/report"} <= index.entity_paths
    assert index.time_range_ns["time"] == (0, 8_580_000_000)


def test_bad_input_is_one_line_and_exit_status_1(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n")
    result = CliRunner().invoke(cli, ["qa", str(bad), "-o", str(tmp_path / "x.rrd"), "--no-gate"])
    assert result.exit_code == 1
    assert result.output.startswith("error: ") and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "x.rrd").exists()
    assert CliRunner().invoke(cli, ["qa", str(bad)]).exit_code == 2  # -o is required


def test_several_segments_get_numbered_outputs(tmp_path):
    from wbdata.api import segment_output

    out = tmp_path / "clip.rrd"
    assert segment_output(out, 0, 1) == out
    assert segment_output(out, 2, 3) == tmp_path / "clip.seg002.rrd"
