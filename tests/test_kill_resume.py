"""kill -9 of a parallel run (ingest, retarget, label-uwbc with -j N) leaves no worker behind and no lock held: the
rerun exits 0 and the workspace (catalog and artifacts) equals a clean run's. Real processes, the real CLI."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wbdata.sample_data import sample_capture_path

REPO = Path(__file__).resolve().parents[1]
#: Catalog columns that hold wall-clock times, and summary keys that hold speed measurements: they differ between
#: any two runs, so the comparison leaves them out.
TIME_COLUMNS = {"first_seen", "seen", "created", "updated"}
TIMING_KEYS = {"solve_seconds", "frames_per_second", "build_seconds"}
COMMANDS = {
    "ingest": lambda inputs: ["ingest", str(inputs)],
    "retarget": lambda inputs: ["retarget"],
    "label-uwbc": lambda inputs: ["label-uwbc"],
}


def _cli(args: list[str]) -> list[str]:
    return [sys.executable, "-m", "wbdata.cli", *args]


def _run(ws: Path, inputs: Path, command: str, jobs: int) -> subprocess.CompletedProcess:
    return subprocess.run(
        _cli([*COMMANDS[command](inputs), "--ws", str(ws), "--json", "-j", str(jobs)]),
        capture_output=True,
        text=True,
        cwd=REPO,
    )


def group_members(pgid: int) -> list[int]:
    """Live (non-zombie) processes of process group ``pgid`` (a /proc scan)."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            members.append(int(entry.name))
    return members


def kill_during(ws: Path, inputs: Path, command: str, jobs: int, *, lines: int = 1, delay_s: float | None = None):
    """Start ``command`` in its own process group; SIGKILL it after ``lines`` JSON lines (or ``delay_s``).

    Returns the pids of its process group that were still alive 3 s after the kill (should be none).
    """
    proc = subprocess.Popen(
        _cli([*COMMANDS[command](inputs), "--ws", str(ws), "--json", "-j", str(jobs)]),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=REPO,
        start_new_session=True,
    )
    try:
        if delay_s is not None:
            time.sleep(delay_s)
        else:
            for _ in range(lines):
                assert proc.stdout.readline(), f"{command} ended before printing {lines} line(s)"
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    deadline = time.monotonic() + 3.0
    while (left := group_members(proc.pid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    for pid in left:  # do not leave them behind for the next test
        os.kill(pid, signal.SIGKILL)
    return left


def _untimed(value):
    """``value`` with TIMING_KEYS dropped at any depth; JSON text is parsed first."""
    if isinstance(value, str) and value[:1] in "{[":
        try:
            value = json.loads(value)
        except ValueError:
            return value
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


def snapshot(ws: Path) -> dict:
    """The catalog's rows (time columns left out) and every artifact file's content, as comparable values (arrays
    bit for bit; the npz container itself carries write times)."""
    out: dict = {}
    with sqlite3.connect(ws / "catalog.sqlite") as conn:
        tables = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table' ORDER BY name")]
        for table in tables:
            cols = [r[1] for r in conn.execute(f"PRAGMA table_info({table})") if r[1] not in TIME_COLUMNS]
            rows = conn.execute(f"SELECT {', '.join(cols)} FROM {table}").fetchall()
            out[f"catalog:{table}"] = sorted(json.dumps([_untimed(v) for v in row], sort_keys=True) for row in rows)
    root = ws / "artifacts"
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        if ".staging" in path.parts or path.is_dir():
            continue
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as npz:
                out[rel] = {k: (npz[k].dtype.str, npz[k].shape, npz[k].tobytes()) for k in sorted(npz.files)}
        elif path.suffix == ".json":
            out[rel] = _untimed(json.loads(path.read_text()))
        else:
            out[rel] = path.read_bytes()
    return out


def assert_same_workspace(got: Path, want: Path) -> None:
    a, b = snapshot(got), snapshot(want)
    assert sorted(a) == sorted(b), f"different files/tables: {sorted(set(a) ^ set(b))[:5]}"
    for key in a:
        if a[key] != b[key]:
            first = next(((x, y) for x, y in zip(a[key], b[key]) if x != y), None)
            raise AssertionError(f"{key} differs from the clean run: {str(first)[:2000]}")
    assert not list((got / "artifacts" / ".staging").iterdir())


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """Three short PICO captures (the bundled sample's first 199 frames; distinct bytes)."""
    directory = tmp_path_factory.mktemp("captures")
    lines = sample_capture_path().read_text().splitlines(True)[:200]
    for i in range(3):
        (directory / f"clip{i}.txt").write_text("".join(lines) + "\n" * (i + 1))
    return directory


@pytest.fixture(scope="module")
def clean(inputs, tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp("clean") / "ws"
    for command in COMMANDS:
        done = _run(ws, inputs, command, 2)
        assert done.returncode == 0, done.stdout + done.stderr
    return ws


def _kill_then_resume(ws: Path, inputs: Path, command: str, jobs: int, **when) -> None:
    survivors = kill_during(ws, inputs, command, jobs, **when)
    assert survivors == [], f"{command} -j {jobs}: workers outlived their killed parent: {survivors}"
    again = _run(ws, inputs, command, jobs)
    assert again.returncode == 0, f"{command} -j {jobs} rerun after kill ({when}): {again.stderr.strip()}"
    assert "in use" not in again.stderr


def test_kill_mid_batch_of_each_parallel_command_resumes_to_the_clean_result(inputs, clean, tmp_path):
    ws = tmp_path / "ws"
    for command in COMMANDS:
        _kill_then_resume(ws, inputs, command, 2, lines=1)
    assert_same_workspace(ws, clean)


@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2, 3])
@pytest.mark.parametrize(
    "when",
    [{"delay_s": 0.5}, {"delay_s": 2.5}, {"lines": 1}, {"lines": 2}],
    ids=["at-start", "early", "first-result", "late"],
)
def test_kill_at_any_moment_with_any_jobs_resumes_to_the_clean_result(inputs, clean, tmp_path, jobs, when):
    ws = tmp_path / "ws"
    for command in COMMANDS:
        _kill_then_resume(ws, inputs, command, jobs, **when)
    assert_same_workspace(ws, clean)
