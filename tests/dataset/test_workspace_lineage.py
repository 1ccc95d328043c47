"""Publishing from a workspace reads only inside it (every catalog path through ``Workspace.resolve``) and its lineage
describes exactly the bytes used: a retarget of an earlier ingest is skipped with the reason, and a file rewritten
between hashing and reading is never stored under the old hash."""

from __future__ import annotations

import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wbdata.errors import WorkspaceError

REPO = Path(__file__).resolve().parents[2]
CSV_FPS = 30.0


def robot_csv(path: Path, num_frames: int = 50, speed_m_s: float = 0.3) -> Path:
    t = np.arange(num_frames) / CSV_FPS
    rows = np.zeros((num_frames, 36))
    rows[:, 0], rows[:, 2], rows[:, 6] = speed_m_s * t, 0.78, 1.0
    rows[:, 7:] = 0.2 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


def _csv_config():
    from wbdata.capture.config import IngestConfig

    return IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)


@pytest.fixture()
def labelled_ws(tmp_path):
    from pipelines.ingest import ingest_paths
    from pipelines.label import label_workspace
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    assert [r.status for r in ingest_paths(ws, [robot_csv(tmp_path / "a.csv")], _csv_config(), jobs=1)] == ["accepted"]
    assert [r.status for r in label_workspace(ws, ["sonic"], jobs=1)] == ["labelled"]
    return ws


def _label_artifact(ws):
    with ws.catalog() as catalog:
        (art,) = catalog.artifacts("label")
    return art


def _publish_cli(ws, root):
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "wbdata.cli",
            "publish",
            "--ws",
            str(ws.root),
            "--name",
            "w",
            "--version",
            "1.0.0",
            "--root",
            str(root),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )


def test_an_absolute_label_path_in_the_catalog_is_refused(labelled_ws, tmp_path):
    from wbdata.dataset.workspace import plan_workspace_episodes

    art = _label_artifact(labelled_ws)
    outside = tmp_path / "outside_labels"
    shutil.copytree(labelled_ws.resolve(art.relpath), outside)
    with sqlite3.connect(labelled_ws.catalog_path) as conn:
        conn.execute("UPDATE artifacts SET relpath = ? WHERE key = ?", (str(outside), art.key))
    with pytest.raises(WorkspaceError, match=f"path '{outside}/.*' escapes the workspace"):
        plan_workspace_episodes(labelled_ws)
    proc = _publish_cli(labelled_ws, tmp_path / "reg")
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1 and "escapes the workspace" in proc.stderr
    assert not (tmp_path / "reg" / "w").exists()


def test_an_absolute_file_name_in_a_label_summary_is_refused(labelled_ws, tmp_path):
    import json

    from wbdata.dataset.workspace import plan_workspace_episodes

    art = _label_artifact(labelled_ws)
    elsewhere = tmp_path / "labels.npz"
    shutil.copy(labelled_ws.resolve(f"{art.relpath}/labels.npz"), elsewhere)
    summary = art.summary | {"file": str(elsewhere)}
    with sqlite3.connect(labelled_ws.catalog_path) as conn:
        conn.execute("UPDATE artifacts SET summary_json = ? WHERE key = ?", (json.dumps(summary), art.key))
    with pytest.raises(WorkspaceError, match="escapes the workspace"):
        plan_workspace_episodes(labelled_ws)


def test_a_symlinked_labels_file_is_refused_at_publish(labelled_ws, tmp_path):
    art = _label_artifact(labelled_ws)
    labels = labelled_ws.resolve(f"{art.relpath}/labels.npz")
    outside = tmp_path / "elsewhere.npz"
    shutil.copy(labels, outside)
    labels.unlink()
    labels.symlink_to(outside)
    proc = _publish_cli(labelled_ws, tmp_path / "reg")
    assert proc.returncode == 1, proc.stdout
    assert proc.stderr.count("\n") == 1 and "escapes the workspace" in proc.stderr and "elsewhere.npz" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_publish_with_a_symlinked_registry_staging_refuses_in_one_line(labelled_ws, tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("mine")
    (outside / "keep.txt").chmod(0o444)
    root = tmp_path / "reg"
    assert _publish_cli(labelled_ws, root).returncode == 0
    (root / ".staging").rmdir()
    (root / ".staging").symlink_to(outside, target_is_directory=True)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "wbdata.cli",
            "publish",
            "--ws",
            str(labelled_ws.root),
            "--name",
            "w",
            "--version",
            "1.1.0",
            "--root",
            str(root),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1 and ".staging is a symbolic link" in proc.stderr
    assert (outside / "keep.txt").read_text() == "mine" and oct(
        (outside / "keep.txt").stat().st_mode & 0o777
    ) == "0o444"


def test_a_file_rewritten_after_hashing_is_not_stored_under_the_old_hash(tmp_path):
    from pipelines.ingest import _prepare
    from pipelines.stage import run_task
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    path = robot_csv(tmp_path / "a.csv")
    with ws.catalog() as catalog:
        report, task = _prepare(ws, catalog, path, _csv_config(), None, "", None, {})
    assert report is None
    robot_csv(path, num_frames=50, speed_m_s=0.9)  # same size class, other content, after the hash was taken
    result = run_task(task)
    assert not result.ok and "changed after it was hashed" in result.error["message"]
    assert not task.final_dir.exists()
    robot_csv(path)  # the planned content again: the task goes through and records the bytes it parsed
    result = run_task(task)
    assert result.ok and result.summary["input_sha256"] == {"raw": task.tag["sha256"]}


def test_a_file_rewritten_while_being_read_is_refused(tmp_path):
    from pipelines.stage import InputChangedError, load_hashed

    path = tmp_path / "x.bin"
    path.write_bytes(b"first")

    def loader(p):
        content = p.read_bytes()
        p.write_bytes(b"second")  # a concurrent writer, simulated
        return content

    with pytest.raises(InputChangedError, match="changed while it was being read"):
        load_hashed(path, loader)
    import hashlib

    assert load_hashed(path, Path.read_bytes) == (b"second", hashlib.sha256(b"second").hexdigest())


def test_a_retarget_of_an_earlier_ingest_is_not_published(tmp_path):
    """Re-ingesting with another config (--target-fps 30) makes a new ingest artifact: the old retarget (of other
    frames) is skipped with the reason until the capture is retargeted again."""
    from pipelines.ingest import ingest_paths
    from pipelines.label import label_workspace
    from pipelines.retarget import retarget_workspace
    from wbdata.capture.config import IngestConfig
    from wbdata.dataset.workspace import plan_workspace_episodes
    from wbdata.sample_data import sample_capture_path
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    assert [r.status for r in ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), jobs=1)] == [
        "accepted"
    ]
    assert all(r.status == "done" for r in retarget_workspace(ws, jobs=1))
    assert all(r.status == "labelled" for r in label_workspace(ws, ["sonic"], jobs=1))
    (src,), _ = plan_workspace_episodes(ws)
    with ws.catalog() as catalog:
        (retarget,) = catalog.artifacts("retarget")
        segment = catalog.segments(src.lineage["capture_id"])[0]
    from wbdata.io import sha256_file

    # the retarget records the sha256 of the exact segment bytes it read
    assert retarget.summary["input_sha256"] == {"human": sha256_file(ws.resolve(segment.relpath))}

    at_30 = IngestConfig.defaults().with_overrides(target_fps=30.0)
    assert [r.status for r in ingest_paths(ws, [sample_capture_path()], at_30, jobs=1)] == ["accepted"]
    sources, skipped = plan_workspace_episodes(ws)
    assert not sources and "retarget is of an earlier ingest" in skipped[0]["reason"]
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "wbdata.cli",
            "publish",
            "--ws",
            str(ws.root),
            "--name",
            "s",
            "--version",
            "1.0.0",
            "--root",
            str(tmp_path / "reg"),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert proc.returncode == 1 and "earlier ingest" in proc.stderr and not (tmp_path / "reg" / "s").exists()
