"""Every command's error holes, through the real console script: an ambiguous or unknown capture id prefix, an
output (-o) that cannot be written (its parent is a file, a read-only directory, the output is a directory), a
missing input file, a workspace path under a file. Each is one ``error:`` line on stderr, no traceback, exit 2 for a
usage error (found before any work) or 1 for a failure, and nothing is written."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner

from pipelines.ingest import ingest_paths
from wbdata.capture.config import IngestConfig
from wbdata.commands._errors import handle_errors, output_path_problem
from wbdata.errors import AmbiguousCaptureIdError
from wbdata.sample_data import sample_capture_path
from wbdata.workspace import Workspace

REPO = Path(__file__).resolve().parents[1]
#: Captures in the workspace: with 17 ids, two share their first hex digit (pigeonhole), an ambiguous prefix.
NUM_CAPTURES = 17


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)], capture_output=True, text=True, cwd=REPO
    )


def assert_one_error_line(result: subprocess.CompletedProcess, code: int, *texts: str) -> str:
    """The run exited with ``code`` and printed exactly one ``error: ...`` line holding every text."""
    assert "Traceback" not in result.stderr + result.stdout, result.stderr
    lines = result.stderr.strip().splitlines()
    assert result.returncode == code, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert result.stdout == "", "an error before any work prints nothing on stdout (--json consumers)"
    for text in texts:
        assert text in lines[0], lines[0]
    return lines[0]


def robot_csv(path: Path, seed: int, num_frames: int = 60) -> Path:
    """A robot-motion CSV (36 columns: root xyz, root quat xyzw, 29 joints in SDK order), pelvis at 0.78 m."""
    rng = np.random.default_rng(seed)
    rows = np.zeros((num_frames, 36))
    rows[:, 2], rows[:, 6] = 0.78, 1.0
    rows[:, 7:] = rng.uniform(-0.3, 0.3, size=(num_frames, 29))
    np.savetxt(path, rows, delimiter=",")
    return path


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("errors")
    workspace = Workspace.init(root / "ws")
    files = [robot_csv(root / f"m{i}.csv", seed=i) for i in range(NUM_CAPTURES)]
    reports = list(ingest_paths(workspace, files, IngestConfig.defaults(), jobs=1))
    assert [r.status for r in reports] == ["accepted"] * NUM_CAPTURES
    return workspace.root


@pytest.fixture(scope="module")
def ambiguous_prefix(ws) -> str:
    with Workspace.open(ws).catalog() as catalog:
        ids = [row.capture_id for row in catalog.captures()]
    first, count = Counter(i[0] for i in ids).most_common(1)[0]
    assert count > 1
    return first


@pytest.fixture
def motion(tmp_path) -> Path:
    return robot_csv(tmp_path / "walk.csv", seed=0)


# ---- capture id prefixes --------------------------------------------------------------------------------------------
def test_catalog_raises_a_typed_error_for_an_ambiguous_prefix(ws, ambiguous_prefix):
    with Workspace.open(ws).catalog() as catalog:
        with pytest.raises(AmbiguousCaptureIdError, match=f"'{ambiguous_prefix}' is ambiguous"):
            catalog.find_capture(ambiguous_prefix)
        assert catalog.find_capture("zzzz") is None


ID_COMMANDS = {
    "captures show": lambda ws, cid, tmp: ["captures", "show", cid, "--ws", ws, "--json"],
    "export-smpl --ws": lambda ws, cid, tmp: ["export-smpl", cid, "--ws", ws, "-o", tmp / "out.npz"],
    "qa --ws": lambda ws, cid, tmp: ["qa", cid, "--ws", ws, "-o", tmp / "out.rrd", "--json"],
}


@pytest.mark.parametrize("command", list(ID_COMMANDS))
def test_ambiguous_capture_id_prefix_is_one_line_exit_1(command, ws, ambiguous_prefix, tmp_path):
    result = run_cli(*ID_COMMANDS[command](ws, ambiguous_prefix, tmp_path))
    assert_one_error_line(result, 1, f"capture id prefix '{ambiguous_prefix}' is ambiguous")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("command", list(ID_COMMANDS))
def test_unknown_capture_id_is_one_line_exit_1(command, ws, tmp_path):
    result = run_cli(*ID_COMMANDS[command](ws, "zzzz", tmp_path))
    assert_one_error_line(result, 1, "no capture 'zzzz'")
    assert not list(tmp_path.iterdir())


# ---- outputs that cannot be written ---------------------------------------------------------------------------------
OUTPUT_COMMANDS = {  # the command line with input FILE and output OUT (-o)
    "export-smpl": lambda file, out: ["export-smpl", file, "-o", out],
    "retarget": lambda file, out: ["retarget", file, "-o", out],
    "label-uwbc": lambda file, out: ["label-uwbc", file, "-o", out, "--no-gate"],
    "export-native": lambda file, out: ["export-native", file, "--profile", "amo", "-o", out],
    "qa": lambda file, out: ["qa", file, "-o", out, "--no-gate"],
}


def command_line(command: str, motion: Path, out: Path) -> list:
    """The command on a valid input: the bundled human sample for the human-only commands, else ``motion``."""
    file = sample_capture_path() if command in ("export-smpl", "retarget") else motion
    return OUTPUT_COMMANDS[command](file, out)


@pytest.mark.parametrize("command", list(OUTPUT_COMMANDS))
def test_output_under_a_file_is_a_usage_error(command, motion, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    result = run_cli(*command_line(command, motion, blocker / "out.npz"))
    assert_one_error_line(result, 2, "-o", f"{blocker} is not a directory", f"wbdata {command} --help")


@pytest.mark.parametrize("command", list(OUTPUT_COMMANDS))
def test_output_that_is_a_directory_is_a_usage_error(command, motion, tmp_path):
    out = tmp_path / "out_dir"
    out.mkdir()
    result = run_cli(*command_line(command, motion, out))
    assert_one_error_line(result, 2, "-o", str(out), "is a directory")
    assert not list(out.iterdir())


@pytest.mark.skipif(
    os.name != "posix" or os.geteuid() == 0,
    reason="permission bits do not stop root (or non-POSIX) from writing a read-only directory",
)
@pytest.mark.parametrize("command", list(OUTPUT_COMMANDS))
def test_output_in_a_read_only_directory_is_a_usage_error(command, motion, tmp_path):
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    read_only.chmod(0o555)
    try:
        result = run_cli(*command_line(command, motion, read_only / "sub" / "out.npz"))
    finally:
        read_only.chmod(0o755)
    assert_one_error_line(result, 2, "-o", f"directory {read_only} is not writable")
    assert not list(read_only.iterdir())


def test_export_native_workspace_output_directory_under_a_file(ws, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    result = run_cli("export-native", "--ws", ws, "--profile", "amo", "-o", blocker / "native")
    assert_one_error_line(result, 2, f"{blocker} is not a directory")


def test_output_path_problem_known_answers(tmp_path):
    blocker = tmp_path / "f"
    blocker.write_text("x")
    assert output_path_problem(tmp_path / "new" / "deeper" / "out.npz") is None  # writers create parents
    assert output_path_problem(tmp_path / "out.npz") is None
    assert output_path_problem(blocker) is None  # an existing file is replaced
    assert output_path_problem(tmp_path) == "is a directory"
    assert output_path_problem(tmp_path, directory=True) is None
    assert output_path_problem(blocker, directory=True) == "exists and is not a directory"
    assert output_path_problem(blocker / "x" / "out.npz") == f"{blocker} is not a directory"


# ---- missing inputs, workspaces under a file ------------------------------------------------------------------------
@pytest.mark.parametrize("command", list(OUTPUT_COMMANDS))
def test_missing_input_file_is_one_line_exit_1(command, tmp_path):
    missing = tmp_path / "no such capture.csv"
    result = run_cli(*OUTPUT_COMMANDS[command](missing, tmp_path / "out.npz"))
    assert_one_error_line(result, 1, str(missing))
    assert not (tmp_path / "out.npz").exists()


@pytest.mark.parametrize("command", [["init"], ["ingest", "{motion}"], ["demo"]])
def test_workspace_under_a_file_is_one_line_exit_1(command, motion, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    args = [str(motion) if a == "{motion}" else a for a in command]
    result = run_cli(*args, "--ws", blocker / "ws")
    assert_one_error_line(result, 1, str(blocker / "ws"), "Not a directory")


# ---- the one handler --------------------------------------------------------------------------------------------------
def test_usage_errors_of_the_group_and_of_subcommands_are_one_line_exit_2():
    assert_one_error_line(run_cli("--bogus"), 2, "No such option '--bogus'", "wbdata --help")
    assert_one_error_line(run_cli("nosuch"), 2, "No such command 'nosuch'")
    assert_one_error_line(
        run_cli("captures", "show"), 2, "Missing argument 'CAPTURE_ID'", "wbdata captures show --help"
    )
    assert_one_error_line(run_cli("label-uwbc"), 2, "give either FILE")
    help_text = run_cli("captures")  # a bare group still prints its help, not an error line
    assert "Usage:" in help_text.stderr + help_text.stdout and "error:" not in help_text.stderr


def test_handle_errors_reports_os_errors_as_one_line_exit_1(tmp_path):
    target = tmp_path / "x" / "out.npz"

    @click.command()
    @handle_errors
    def write() -> None:
        target.write_text("never")  # the parent does not exist: FileNotFoundError

    result = CliRunner().invoke(write, [])
    assert result.exit_code == 1 and not isinstance(result.exception, OSError)
    assert result.stderr.strip() == f"error: {target}: No such file or directory"
