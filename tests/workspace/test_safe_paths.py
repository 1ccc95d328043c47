"""Nothing outside a root is ever deleted, created, renamed into or read: symlinked staging/artifact directories are
refused (their targets' files survive), and every catalog path goes through ``Workspace.resolve``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wbdata.errors import WorkspaceError
from wbdata.safefs import UnsafePathError, check_dir, clean_dir, ensure_dir, safe_rmtree
from wbdata.workspace import Workspace

REPO = Path(__file__).resolve().parents[2]


def _victim(tmp_path: Path) -> Path:
    """A directory outside every root, with a read-only file, a sub-directory and a file in it."""
    outside = tmp_path / "outside"
    (outside / "sub").mkdir(parents=True)
    (outside / "keep.txt").write_text("mine")
    (outside / "keep.txt").chmod(0o444)
    (outside / "sub" / "deep.txt").write_text("also mine")
    return outside


def _intact(outside: Path) -> bool:
    return (
        (outside / "keep.txt").read_text() == "mine"
        and (outside / "sub" / "deep.txt").read_text() == "also mine"
        and oct((outside / "keep.txt").stat().st_mode & 0o777) == "0o444"
    )


def _robot_csv(path: Path, num_frames: int = 40) -> Path:
    t = np.arange(num_frames) / 30.0
    rows = np.zeros((num_frames, 36))
    rows[:, 0], rows[:, 2], rows[:, 6] = 0.3 * t, 0.78, 1.0
    rows[:, 7:] = 0.2 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


# ------------------------------------------------------------------------------------------------ safefs
def test_clean_dir_and_rmtree_never_follow_a_link(tmp_path):
    root, outside = tmp_path / "root", _victim(tmp_path)
    ensure_dir(root / "a" / "b", root)
    (root / "a" / "link").symlink_to(outside)
    with pytest.raises(UnsafePathError, match=r"a/link is a symbolic link .*never follows a link"):
        clean_dir(root / "a" / "link", root)
    with pytest.raises(UnsafePathError, match="symbolic link"):
        ensure_dir(root / "a" / "link" / "new", root)
    with pytest.raises(UnsafePathError, match="symbolic link"):
        safe_rmtree(root / "a" / "link" / "sub", root)
    with pytest.raises(UnsafePathError, match="symbolic link"):
        check_dir(root / "a" / "link", root)
    assert _intact(outside) and not (outside / "new").exists()
    # a link inside a tree being removed is unlinked, not followed; a read-only directory inside is removed too
    (root / "a" / "b" / "inner").symlink_to(outside)
    (root / "a" / "b" / "ro").mkdir()
    (root / "a" / "b" / "ro" / "f").write_text("x")
    (root / "a" / "b" / "ro").chmod(0o500)
    assert clean_dir(root / "a", root) == 2
    assert list((root / "a").iterdir()) == [] and _intact(outside)
    with pytest.raises(UnsafePathError, match="outside"):
        safe_rmtree(tmp_path / "elsewhere", root)
    with pytest.raises(UnsafePathError, match="outside"):
        ensure_dir(root / ".." / "escaped", root)
    with pytest.raises(UnsafePathError, match="root .* itself"):
        safe_rmtree(root, root)
    assert not check_dir(root / "missing", root) and clean_dir(root / "missing", root) == 0


def test_a_file_where_a_directory_should_be_is_refused(tmp_path):
    root = tmp_path / "root"
    ensure_dir(root, root)
    (root / "f").write_text("x")
    with pytest.raises(UnsafePathError, match="f is not a directory"):
        ensure_dir(root / "f" / "x", root)


# ------------------------------------------------------------------------------------------------ workspace
@pytest.mark.parametrize("linked", ["artifacts/.staging", "artifacts"])
def test_symlinked_workspace_staging_is_refused_and_its_target_survives(tmp_path, linked):
    ws = Workspace.init(tmp_path / "ws")
    outside = _victim(tmp_path)
    target = ws.root / linked
    if target.exists():
        target.rmdir()
    target.symlink_to(outside, target_is_directory=True)
    with pytest.raises(WorkspaceError, match="is a symbolic link"):
        with ws.writer_lock():
            pass
    assert _intact(outside)


def test_cli_ingest_with_a_symlinked_staging_refuses_in_one_line(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    outside = _victim(tmp_path)
    ws.staging_dir.symlink_to(outside, target_is_directory=True)
    csv = _robot_csv(tmp_path / "walk.csv")
    proc = subprocess.run(
        [sys.executable, "-m", "wbdata.cli", "ingest", str(csv), "--ws", str(ws.root), "--csv-fps", "30"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and ".staging is a symbolic link" in lines[0]
    assert "Traceback" not in proc.stderr and _intact(outside)
    with ws.catalog() as catalog:
        assert catalog.captures() == []


def test_a_symlinked_artifact_stage_directory_is_never_renamed_into(tmp_path):
    """A link planted at artifacts/<stage> (after the lock's cleaning) fails the task; nothing lands outside."""
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig

    ws = Workspace.init(tmp_path / "ws")
    outside = _victim(tmp_path)
    (ws.artifacts_dir / "ingest").symlink_to(outside, target_is_directory=True)
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=30.0)
    (report,) = ingest_paths(ws, [_robot_csv(tmp_path / "walk.csv")], config, jobs=1)
    assert report.status == "rejected" and "ingest is a symbolic link" in report.reason
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt", "sub"] and _intact(outside)
    assert not ws.staging_dir.exists() or list(ws.staging_dir.iterdir()) == []


def test_resolve_refuses_absolute_dotdot_and_escaping_links(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    outside = _victim(tmp_path)
    assert ws.resolve("artifacts/x/y.npz") == Path(os.path.realpath(ws.root)) / "artifacts/x/y.npz"
    for bad in (str(outside / "keep.txt"), "../outside/keep.txt", "artifacts/../../outside/keep.txt", ""):
        with pytest.raises(WorkspaceError, match="escapes the workspace"):
            ws.resolve(bad)
    (ws.artifacts_dir / "labels.npz").symlink_to(outside / "keep.txt")
    with pytest.raises(WorkspaceError, match=r"escapes the workspace .*resolves to .*outside/keep.txt"):
        ws.resolve("artifacts/labels.npz")
    # a link that stays inside the workspace is fine
    (ws.artifacts_dir / "real.npz").write_bytes(b"x")
    (ws.artifacts_dir / "alias.npz").symlink_to(ws.artifacts_dir / "real.npz")
    assert ws.resolve("artifacts/alias.npz").name == "real.npz"
