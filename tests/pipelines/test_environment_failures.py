"""The machine's failures are reported as such, never as the input's fault: a full disk while ingesting, a file name
that is not UTF-8, a damaged catalog. Each is one line, no traceback, and nothing is recorded against the input."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from tests.dataset.test_workspace import CSV_FPS, robot_csv

REPO = Path(__file__).resolve().parents[2]


def _wbdata(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd or REPO,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )


def test_a_full_disk_is_an_environment_failure_not_a_rejection(tmp_path, monkeypatch):
    import pipelines.ingest as ingest
    from pipelines.stage import Stage
    from wbdata.capture.config import IngestConfig
    from wbdata.workspace import Workspace

    def disk_full(inputs, config, out_dir):
        raise OSError(errno.ENOSPC, "No space left on device", str(out_dir / "segment-000.npz"))

    ws = Workspace.init(tmp_path / "ws")
    csv = robot_csv(tmp_path / "a.csv")
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)
    real = ingest.INGEST_STAGE
    monkeypatch.setattr(ingest, "INGEST_STAGE", Stage(real.name, real.version, disk_full))
    [report] = list(ingest.ingest_paths(ws, [csv], config, jobs=1))
    assert report.status == "error" and "environment failure" in report.reason and "ENOSPC" in report.reason
    with ws.catalog() as catalog:
        assert catalog.rejections() == [] and catalog.captures() == []
    assert (
        not any(p for p in (ws.artifacts_dir / "ingest").rglob("*") if p.is_file())
        if (ws.artifacts_dir / "ingest").exists()
        else True
    )
    monkeypatch.setattr(ingest, "INGEST_STAGE", real)  # the disk has room again: the same file goes in
    [again] = list(ingest.ingest_paths(ws, [csv], config, jobs=1))
    assert again.status == "accepted"


def test_a_file_name_that_is_not_utf8_is_rejected_alone(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    robot_csv(src / "good.csv")
    bad = os.path.join(os.fsencode(src), b"caf\xe9.csv")
    with open(bad, "wb") as fh:
        fh.write((src / "good.csv").read_bytes().replace(b"0.78", b"0.77"))
    out = _wbdata("ingest", src, "--ws", tmp_path / "ws", "--csv-fps", CSV_FPS)
    assert out.returncode == 1, out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    lines = out.stdout.splitlines()
    assert any(line.startswith("rejected") and "not valid UTF-8" in line and "caf\\xe9.csv" in line for line in lines)
    assert any(line.startswith("accepted") and "good.csv" in line for line in lines)


def test_a_damaged_catalog_is_one_line(tmp_path):
    ws = tmp_path / "ws"
    assert _wbdata("init", "--ws", ws).returncode == 0
    (ws / "catalog.sqlite").write_bytes(np.random.default_rng(0).bytes(4096))
    for wal in ws.glob("catalog.sqlite-*"):
        wal.unlink()
    out = _wbdata("captures", "list", "--ws", ws)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1 and "not a readable wbdata catalog" in out.stderr
