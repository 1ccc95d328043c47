"""``wbdata label-uwbc`` / ``wbdata export-native`` (wbdata/commands/uwbc.py): the OUT.npz contract, JSON, exit
codes, the workspace stage."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wbdata.commands.uwbc import export_native, label_uwbc
from wbdata.skeleton import g1_joint_names

CSV_FPS = 30.0


def robot_csv(path, num_frames=90, speed_m_s=0.9):
    """A robot CSV (x y z qx qy qz qw + 29 joints): walking along +x at ``speed_m_s`` (outside AMO's 0.5 m/s)."""
    t = np.arange(num_frames) / CSV_FPS
    rows = np.zeros((num_frames, 36))
    rows[:, 0] = speed_m_s * t
    rows[:, 2] = 0.78
    rows[:, 6] = 1.0  # qw
    rows[:, 7:] = 0.2 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


def invoke(command, *args):
    return CliRunner().invoke(command, [str(a) for a in args], catch_exceptions=False)


def test_out_npz_contract(tmp_path):
    csv = robot_csv(tmp_path / "walk.csv")
    out = tmp_path / "OUT.npz"
    result = invoke(label_uwbc, csv, "-o", out, "--no-gate", "--csv-fps", CSV_FPS, "--fps", "source")
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "OUT.robot.npz").exists()  # not resampled: the input is the labelled motion
    with np.load(out, allow_pickle=False) as data:
        keys = set(data.files)
        assert {
            "uwbc",
            "uwbc_valid",
            "mask_sonic",
            "mask_amo",
            "mask_gear_wbc",
            "manipulation",
            "manipulation_names",
            "gate",
            "fps",
        } <= keys
        assert data["uwbc"].shape == (90, 56) and data["uwbc"].dtype == np.float32
        assert data["uwbc_valid"].shape == (90, 56) and data["uwbc_valid"].dtype == bool
        for name in ("sonic", "amo", "gear_wbc"):
            assert data[f"mask_{name}"].shape == (56,) and data[f"mask_{name}"].dtype == bool
        assert data["manipulation"].shape == (90, 14) and data["manipulation"].dtype == np.float32
        assert data["manipulation_names"].shape == (14,)
        assert tuple(data["manipulation_names"]) == g1_joint_names()[15:]
        assert data["gate"].shape == (90,) and np.isnan(data["gate"]).all()
        assert data["fps"].shape == () and float(data["fps"]) == CSV_FPS
        np.testing.assert_allclose(data["uwbc"][:, 0], 0.9, atol=1e-4)  # vx
        np.testing.assert_allclose(data["uwbc"][:, 10], 0.78, atol=1e-6)  # pelvis height


def test_labels_are_made_at_the_profiles_control_rate(tmp_path):
    """90 frames at 30 Hz span 89/30 s: 149 frames at the profiles' 50 Hz; the resampled motion is written beside."""
    from wbdata.motion import RobotMotion

    csv = robot_csv(tmp_path / "walk.csv")
    out = tmp_path / "walk.labels.npz"
    result = invoke(label_uwbc, csv, "-o", out, "--no-gate", "--csv-fps", CSV_FPS, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["fps"] == 50.0 and summary["source_fps"] == CSV_FPS and summary["frames"] == 149
    assert summary["motion_output"] == str(tmp_path / "walk.robot.npz")
    motion = RobotMotion.load(tmp_path / "walk.robot.npz")
    assert motion.fps == 50.0 and motion.num_frames == 149
    with np.load(out, allow_pickle=False) as data:
        assert data["uwbc"].shape == (149, 56) and float(data["fps"]) == 50.0
        np.testing.assert_allclose(data["uwbc"][:, 0], 0.9, atol=1e-4)  # vx is the same walk at any rate
    at_25 = invoke(
        label_uwbc, csv, "-o", tmp_path / "o25.npz", "--no-gate", "--csv-fps", CSV_FPS, "--fps", "25", "--json"
    )
    assert json.loads(at_25.output)["frames"] == 75
    bad = CliRunner().invoke(label_uwbc, [str(csv), "-o", str(tmp_path / "x.npz"), "--fps", "fast"])
    assert bad.exit_code == 2 and "--fps" in bad.output


def test_json_summary_has_the_range_report(tmp_path):
    csv = robot_csv(tmp_path / "walk.csv")
    result = invoke(
        label_uwbc,
        csv,
        "-o",
        tmp_path / "o.npz",
        "--no-gate",
        "--csv-fps",
        CSV_FPS,
        "--profiles",
        "homie,amo",
        "--json",
        "--fps",
        "source",
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["frames"] == 90 and summary["profiles"] == ["amo", "homie"]
    vx = summary["ranges"]["amo"]["fields"]["base_lin_vel.x"]
    assert vx["frames_outside"] == 90 and vx["fraction_outside"] == 1.0  # 0.9 m/s > 0.5 m/s on every frame
    assert summary["ranges"]["homie"]["fields"]["base_lin_vel.x"]["frames_outside"] == 0  # HOMIE: up to 1.2 m/s
    assert "base_lin_vel.x" in summary["masks"]["amo"] and "turning_flag" in summary["masks"]["amo"]


def test_usage_errors_exit_2(tmp_path):
    csv = robot_csv(tmp_path / "walk.csv")
    assert invoke(label_uwbc).exit_code == 2
    assert invoke(label_uwbc, csv).exit_code == 2  # no -o
    assert invoke(label_uwbc, csv, "-o", tmp_path / "o.npz", "--ws", tmp_path / "ws").exit_code == 2
    assert invoke(export_native, csv, "-o", tmp_path / "n.npz").exit_code == 2  # no --profile


@pytest.mark.parametrize(
    "content, message",
    [
        (b"\x00\x01garbage", "no data rows"),
        (b"1,2,3\n4,5,6\n", "expected 36 columns"),
    ],
)
def test_bad_input_exits_1_with_one_line(tmp_path, content, message):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(content)
    result = CliRunner().invoke(label_uwbc, [str(bad), "-o", str(tmp_path / "o.npz"), "--no-gate"])
    assert result.exit_code == 1
    assert result.stderr.startswith("error: ") and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and message in result.stderr
    assert not (tmp_path / "o.npz").exists()


def test_unknown_profile_is_bad_input(tmp_path):
    csv = robot_csv(tmp_path / "walk.csv")
    result = CliRunner().invoke(
        label_uwbc, [str(csv), "-o", str(tmp_path / "o.npz"), "--no-gate", "--profiles", "amo,nope"]
    )
    assert result.exit_code == 1 and "no such controller profile" in result.stderr


def test_file_mode_is_the_api_on_one_input(tmp_path):
    """label-uwbc FILE writes what wbdata.api.label makes of the file's motion (plus the file's provenance)."""
    from wbdata import api
    from wbdata.capture.config import IngestConfig
    from wbdata.labels import Labels

    csv = robot_csv(tmp_path / "walk.csv")
    assert invoke(label_uwbc, csv, "-o", tmp_path / "cli.npz", "--no-gate", "--csv-fps", CSV_FPS).exit_code == 0
    (motion,) = api.read_capture(csv, IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)).segments
    expected = api.label(motion, gate=False).labels
    got = Labels.load(tmp_path / "cli.npz")
    expected_arrays, expected_meta = expected.to_arrays()
    got_arrays, got_meta = got.to_arrays()
    assert list(got_arrays) == list(expected_arrays)
    for key, value in expected_arrays.items():
        np.testing.assert_array_equal(got_arrays[key], value, err_msg=key)
    assert got_meta["source"] == {"path": str(csv), "format": "robot_csv", "segment_index": 0}
    assert {k: v for k, v in got_meta.items() if k != "source"} == json.loads(json.dumps(expected_meta))


def test_export_native_from_labels_and_from_a_motion(tmp_path):
    csv = robot_csv(tmp_path / "walk.csv")
    labels = tmp_path / "labels.npz"
    assert invoke(label_uwbc, csv, "-o", labels, "--no-gate", "--csv-fps", CSV_FPS).exit_code == 0
    from_labels, from_motion = tmp_path / "amo_a.npz", tmp_path / "amo_b.npz"
    assert invoke(export_native, labels, "--profile", "amo", "-o", from_labels).exit_code == 0
    result = invoke(export_native, csv, "--profile", "amo", "-o", from_motion, "--csv-fps", CSV_FPS, "--json")
    assert result.exit_code == 0 and json.loads(result.output)["native_names"][1] == "target_yaw"
    with np.load(from_labels) as a, np.load(from_motion) as b:
        assert a["native"].shape == (149, 8) and float(a["fps"]) == 50.0  # both at AMO's 50 Hz control rate
        np.testing.assert_array_equal(a["native"], b["native"])
        np.testing.assert_allclose(a["native"][:, 3], 0.78 - 0.75, atol=1e-6)  # AMO height offset
    # a profile the label file was not made for
    result = CliRunner().invoke(export_native, [str(labels), "--profile", "homie", "-o", str(tmp_path / "h.npz")])
    assert result.exit_code == 1 and "no profile 'homie'" in result.stderr


def test_workspace_labelling_is_resumable(tmp_path):
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    robot_csv(tmp_path / "a.csv")
    robot_csv(tmp_path / "b.csv", speed_m_s=0.2)
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)
    reports = list(ingest_paths(ws, [tmp_path / "a.csv", tmp_path / "b.csv"], config, jobs=1))
    assert all(r.status == "accepted" for r in reports)

    first = invoke(label_uwbc, "--ws", ws.root, "--no-gate", "--json", "--jobs", 2)
    assert first.exit_code == 0, first.output
    lines = [json.loads(line) for line in first.output.splitlines()]
    assert len(lines) == 2 and {line["status"] for line in lines} == {"labelled"}
    for line in lines:
        seg = line["segments"][0]
        with np.load(seg["labels"]) as data:
            assert data["uwbc"].shape == (149, 56)  # 90 frames at 30 Hz -> the profiles' 50 Hz
        assert set(seg["ranges"]) == {"sonic", "amo", "gear_wbc"}
    again = invoke(label_uwbc, "--ws", ws.root, "--no-gate", "--json")
    assert {json.loads(line)["status"] for line in again.output.splitlines()} == {"cached"}
    with ws.catalog() as catalog:
        for line in lines:
            assert catalog.artifact(line["segments"][0]["artifact_key"]).stage == "label"

    out_dir = tmp_path / "native"
    exported = invoke(export_native, "--ws", ws.root, "--profile", "gear_wbc", "-o", out_dir, "--json")
    assert exported.exit_code == 0, exported.output
    files = sorted(p.name for p in out_dir.glob("*.npz"))
    assert len(files) == 2 and all(f.endswith("-seg000.gear_wbc.npz") for f in files)


@pytest.mark.slow
def test_gate_in_out_npz(tmp_path, monkeypatch):
    monkeypatch.setenv("WBDATA_CACHE", str(tmp_path / "cache"))
    csv = robot_csv(tmp_path / "walk.csv")
    out = tmp_path / "OUT.npz"
    assert invoke(label_uwbc, csv, "-o", out, "--gate", "--csv-fps", CSV_FPS).exit_code == 0
    with np.load(out) as data:
        assert data["gate"].shape == (149,) and np.isfinite(data["gate"]).all()
        assert ((data["gate"] >= 0) & (data["gate"] <= 1)).all()
        assert data["gate_direction_torso"].shape == (149, 2, 3)
