"""Issue 9 item 6 through the CLI: every single-file command (``retarget``, ``label-uwbc``, ``export-smpl``,
``export-native``, ``qa``) on every malformed input of ``tests/bad_input_files.py`` exits 1 with exactly one
``error:`` line naming the file (and the frame and field where the file has them), no traceback, no warning block,
and writes no output; ``ingest`` rejects the same files with a reason naming the frame and field, never "internal
error" or the registry's catch-all ("please report this input").

Speed: each command runs once as a real ``python -m wbdata.cli`` subprocess on one input, and once in a subprocess
that drives every input through click's CliRunner (start-up dominates otherwise: 13 inputs x 6 commands)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.bad_input_files import BAD_INPUTS

REPO = Path(__file__).resolve().parents[1]

COMMANDS = {  # the command line with input FILE and output OUT
    "retarget": lambda file, out: ["retarget", file, "-o", out],
    "label-uwbc": lambda file, out: ["label-uwbc", file, "-o", out, "--no-gate", "--trust-pickle"],
    "export-smpl": lambda file, out: ["export-smpl", file, "-o", out],
    "export-native": lambda file, out: ["export-native", file, "--profile", "amo", "-o", out, "--trust-pickle"],
    "qa": lambda file, out: ["qa", file, "-o", out, "--no-gate", "--trust-pickle"],
}


def expected(command: str, case: str) -> tuple[int | None, str]:
    """(frame or None, text) the error line of ``command`` on input ``case`` must hold besides the file: the
    input's frame and field, except where the command refuses the file before reading a field."""
    _, frame, field = BAD_INPUTS[case]
    if case.startswith("gmr") and command in ("retarget", "export-smpl", "ingest-untrusted"):
        return None, "--trust-pickle"  # these commands cannot unpickle: refused as untrusted
    if case.startswith("label_npz") and command != "export-native":
        return None, "unknown format"  # a label file is not a capture
    return frame, field


#: Run in a subprocess: every (command, input) through CliRunner; one JSON object per run on stdout.
_DRIVER = r"""
import json, sys, traceback
from pathlib import Path
from click.testing import CliRunner
from wbdata.cli import cli
for argv, out in json.loads(sys.stdin.read()):
    result = CliRunner().invoke(cli, argv)
    exc = result.exception
    crash = None if exc is None or isinstance(exc, SystemExit) else "".join(
        traceback.format_exception(type(exc), exc, exc.__traceback__))
    print(json.dumps({"argv": argv, "code": result.exit_code, "stderr": result.stderr, "stdout": result.stdout,
                      "crash": crash, "out_exists": any(Path(out).parent.glob(Path(out).stem + "*"))}))
"""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    directory = tmp_path_factory.mktemp("bad_inputs")
    return {case: make(directory) for case, (make, _, _) in BAD_INPUTS.items()}


def _out(tmp: Path, command: str, case: str) -> Path:
    return tmp / f"{command}-{case}" / "out.npz"


@pytest.fixture(scope="module")
def runs(inputs, tmp_path_factory) -> dict[tuple[str, str], dict]:
    """(command, case) -> the run's exit code, stderr, crash (a traceback CliRunner caught) and out_exists."""
    tmp = tmp_path_factory.mktemp("outs")
    jobs = [
        ([str(a) for a in COMMANDS[cmd](inputs[case], _out(tmp, cmd, case))], str(_out(tmp, cmd, case)))
        for cmd in COMMANDS
        for case in BAD_INPUTS
    ]
    proc = subprocess.run(
        [sys.executable, "-c", _DRIVER], input=json.dumps(jobs), capture_output=True, text=True, cwd=REPO, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert len(results) == len(jobs), proc.stderr[-3000:]
    return {(cmd, case): r for (cmd, case), r in zip([(c, k) for c in COMMANDS for k in BAD_INPUTS], results)}


def _check_error_line(stderr: str, path: Path, command: str, case: str) -> str:
    assert "Traceback" not in stderr and "Warning" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    line = lines[0]
    assert str(path) in line, line
    assert "internal error" not in line and "please report this input" not in line, line
    frame, text = expected(command, case)
    if frame is not None:
        assert f"frame {frame}" in line, line
    assert text in line, line
    return line


@pytest.mark.parametrize("case", list(BAD_INPUTS))
@pytest.mark.parametrize("command", list(COMMANDS))
def test_single_file_command_gives_one_error_line(command, case, runs, inputs):
    run = runs[command, case]
    assert run["crash"] is None, run["crash"]
    assert run["code"] == 1, run
    _check_error_line(run["stderr"], inputs[case], command, case)
    assert run["stdout"] == "" and not run["out_exists"], run


#: One real console run per command (a different input each), the same promise as above.
REAL_RUNS = {
    "retarget": "bvh_10000_deep",
    "label-uwbc": "beyondmimic_npz_declaring_terabytes",
    "export-smpl": "pico_timestamp_1e300",
    "export-native": "label_npz_declaring_terabytes",
    "qa": "pico_joint_1e300",
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_real_subprocess_per_command(command, inputs, tmp_path):
    case = REAL_RUNS[command]
    out = tmp_path / "out" / "out.npz"
    proc = subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, COMMANDS[command](inputs[case], out))],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr
    _check_error_line(proc.stderr, inputs[case], command, case)
    assert proc.stdout == "" and not (tmp_path / "out").exists()


def test_ingest_rejects_each_naming_file_frame_and_field(inputs, tmp_path):
    files = [inputs[case] for case in BAD_INPUTS]
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "wbdata.cli",
            "ingest",
            *map(str, files),
            "--ws",
            str(tmp_path / "ws"),
            "--trust-pickle",
            "--json",
            "-j",
            "1",
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    assert proc.returncode == 1, proc.stderr
    reports = {Path(r["path"]).name: r for r in map(json.loads, proc.stdout.splitlines()) if "path" in r}
    for case in BAD_INPUTS:
        report = reports[inputs[case].name]
        assert report["status"] == "rejected", report
        reason = report["reason"]
        assert "\n" not in reason and "internal error" not in reason and "please report" not in reason, reason
        frame, text = expected("ingest", case)
        if frame is not None:
            assert f"frame {frame}" in reason, reason
        assert text in reason, reason
