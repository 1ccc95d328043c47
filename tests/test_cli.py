"""The command-line contract scripts depend on: JSON lines, exit codes, no tracebacks, idempotence, resume."""

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from tests.shared_data import cmu_bvh
from wbdata.capture.registry import format_names
from wbdata.cli import cli
from wbdata.commands.ingest import _format_choice
from wbdata.sample_data import sample_capture_path

REPO = Path(__file__).resolve().parents[1]


def run_cli(*args, cwd=None):
    """Run the real console script in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd or REPO
    )


def json_lines(stdout):
    return [json.loads(line) for line in stdout.splitlines() if line.strip()]


def robot_csv(path, num_frames=40, seed=0):
    rng = np.random.default_rng(seed)
    rows = np.zeros((num_frames, 36))
    rows[:, 2] = 0.78
    rows[:, 6] = 1.0  # qw (xyzw order)
    rows[:, 7:] = rng.uniform(-0.3, 0.3, size=(num_frames, 29))
    np.savetxt(path, rows, delimiter=",")
    return path


def artifact_files(ws):
    root = Path(ws) / "artifacts"
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if ".staging" not in p.parts)


def test_format_choice_matches_registry():
    assert sorted(_format_choice().choices) == sorted(format_names())


@pytest.mark.parametrize(
    "command",
    [[], ["init"], ["ingest"], ["captures"], ["captures", "list"], ["captures", "show"], ["demo"], ["formats"]],
)
def test_every_command_has_help(command):
    result = CliRunner().invoke(cli, [*command, "--help"])
    assert result.exit_code == 0 and "Usage:" in result.output


def test_ingest_real_bvh_then_duplicate(tmp_path):
    cmu = cmu_bvh()  # the real CMU clip in the shared directory (skipped when absent)
    ws = tmp_path / "ws"
    first = run_cli("ingest", cmu, "--ws", ws, "--json")
    assert first.returncode == 0, first.stderr
    [report] = json_lines(first.stdout)
    assert report["status"] == "accepted" and report["frames"] == 2752 and report["fps"] == pytest.approx(120.0)
    assert report["duration_s"] == pytest.approx(2752 / 120.0, rel=1e-6)
    assert set(report) >= {"path", "status", "capture_id", "frames", "fps", "duration_s", "reason"}
    before = artifact_files(ws)
    again = run_cli("ingest", cmu, "--ws", ws, "--json")
    assert again.returncode == 0
    [dup] = json_lines(again.stdout)
    assert dup["status"] == "duplicate" and dup["capture_id"] == report["capture_id"]
    assert artifact_files(ws) == before, "re-ingest is a no-op"
    listing = run_cli("captures", "list", "--ws", ws, "--json")
    assert [row["capture_id"] for row in json_lines(listing.stdout)] == [report["capture_id"]]
    shown = run_cli("captures", "show", report["capture_id"][:8], "--ws", ws, "--json")
    assert shown.returncode == 0 and json.loads(shown.stdout)["segments"][0]["frames"] == 2752


def test_bad_files_are_rejected_without_traceback_and_leave_workspace_unchanged(tmp_path):
    ws = tmp_path / "ws"
    good = robot_csv(tmp_path / "good motion ü.csv")
    assert run_cli("ingest", good, "--ws", ws).returncode == 0
    before = artifact_files(ws)
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    unknown = tmp_path / "notes.dat"
    unknown.write_text("hello world\n")
    broken = tmp_path / "broken.csv"
    broken.write_text("1,2,3\n4,5\n")
    missing = tmp_path / "missing.bvh"
    result = run_cli("ingest", empty, unknown, broken, missing, "--ws", ws, "--json")
    assert result.returncode == 1
    assert "Traceback" not in result.stderr and "Traceback" not in result.stdout
    reports = {Path(r["path"]).name: r for r in json_lines(result.stdout)}
    assert {r["status"] for r in reports.values()} == {"rejected"}
    assert "empty" in reports["empty.txt"]["reason"]
    assert "unknown format" in reports["notes.dat"]["reason"]
    assert "not found" in reports["missing.bvh"]["reason"]
    assert artifact_files(ws) == before, "rejected files leave no artifact"
    rejected = run_cli("captures", "list", "--ws", ws, "--rejected", "--json")
    assert len(json_lines(rejected.stdout)) == 4


def test_one_bad_file_does_not_stop_the_batch(tmp_path):
    ws = tmp_path / "ws"
    bad = tmp_path / "bad.csv"
    bad.write_text("not,a,motion\n")
    goods = [robot_csv(tmp_path / f"g{i}.csv", seed=i) for i in range(3)]
    result = run_cli("ingest", bad, *goods, "--ws", ws, "--json", "--jobs", "2")
    assert result.returncode == 1
    statuses = sorted(r["status"] for r in json_lines(result.stdout))
    assert statuses == ["accepted", "accepted", "accepted", "rejected"]


def test_usage_errors_exit_2(tmp_path):
    assert run_cli("ingest", "--ws", tmp_path / "ws").returncode == 2  # no PATHS
    assert run_cli("ingest", "x.txt", "--bogus").returncode == 2
    assert run_cli("ingest", "x.txt", "--format", "fbx").returncode == 2
    assert run_cli("captures", "list", "--ws", tmp_path / "nope").returncode == 1  # not a workspace


def test_killed_ingest_resumes_without_half_written_artifacts(tmp_path):
    ws = tmp_path / "ws"
    inputs = tmp_path / "in"
    inputs.mkdir()
    text = sample_capture_path().read_text()  # the bundled PICO sample: ~1 s to ingest, time to kill mid-batch
    for i in range(6):  # distinct content, same motion
        (inputs / f"clip{i}.txt").write_text(text + "\n" * (i + 1))
    proc = subprocess.Popen(
        [sys.executable, "-m", "wbdata.cli", "ingest", str(inputs), "--ws", str(ws), "--json", "--jobs", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=REPO,
    )
    first_line = proc.stdout.readline()
    assert json.loads(first_line)["status"] == "accepted"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    for summary in (ws / "artifacts").rglob("summary.json"):  # every visible artifact is complete
        assert list(summary.parent.glob("segment-*.npz"))
    resumed = run_cli("ingest", inputs, "--ws", ws, "--json")
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    statuses = [r["status"] for r in json_lines(resumed.stdout)]
    assert statuses.count("duplicate") >= 1 and set(statuses) <= {"accepted", "duplicate"}
    listing = json_lines(run_cli("captures", "list", "--ws", ws, "--json").stdout)
    assert len(listing) == 6
    assert not list((ws / "artifacts" / ".staging").iterdir())


def test_demo_runs_and_says_where_outputs_are(tmp_path):
    result = run_cli("demo", "--ws", tmp_path / "demo ws")
    assert result.returncode == 0, result.stdout + result.stderr
    assert str(tmp_path / "demo ws") in result.stdout
    ws = tmp_path / "demo ws"
    assert (ws / "catalog.sqlite").is_file()
    assert list((ws / "exports").glob("*.smpl.npz"))
    [robot_file] = list((ws / "artifacts" / "retarget").rglob("robot.npz"))
    [labels_file] = list((ws / "artifacts" / "label").rglob("labels.npz"))
    assert str(robot_file) in result.stdout and str(labels_file) in result.stdout
    with np.load(labels_file, allow_pickle=False) as labels, np.load(robot_file, allow_pickle=False) as robot:
        assert labels["uwbc"].shape == (robot["q"].shape[0], 56) and labels["uwbc"].dtype == np.float32
        assert labels["mask_amo"].shape == (56,) and np.isfinite(labels["gate"]).any()
    published = ws / "datasets" / "wbdata-demo" / "0.1.0"
    assert (published / "meta" / "info.json").is_file() and (published / "README.md").is_file()
    assert str(published) in result.stdout
    [recording] = list((ws / "qa").glob("*.rrd"))
    assert str(recording) in result.stdout and recording.stat().st_size > 0
    capture_id = json_lines(run_cli("captures", "list", "--ws", ws, "--json").stdout)[0]["capture_id"]
    again = run_cli("qa", capture_id, "--ws", ws, "-o", tmp_path / "again.rrd")
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "again.rrd").stat().st_size > 0


def test_export_smpl_round_trips_through_ingest(tmp_path):
    from wbdata.capture.registry import read_capture

    out = tmp_path / "sample.smpl.npz"
    result = run_cli("export-smpl", sample_capture_path(), "-o", out)
    assert result.returncode == 0, result.stderr
    original = read_capture(sample_capture_path()).segments[0]
    back = read_capture(out).segments[0]
    assert back.num_frames == original.num_frames
    error_m = np.linalg.norm(back.joint_pos_world_m - original.joint_pos_world_m, axis=-1)
    assert np.median(error_m) < 1e-4 and error_m[original.frame_valid].max() < 5e-3
    missing = run_cli("export-smpl", "no-such-capture", "-o", out)
    assert missing.returncode == 1 and "no such file" in missing.stderr and "Traceback" not in missing.stderr
