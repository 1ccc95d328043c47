"""Workspace layout, marker, lock and path containment; catalog transactions."""

import sqlite3

import pytest

from wbdata.errors import WorkspaceError
from wbdata.workspace import Catalog, Workspace


def test_init_is_idempotent_and_open_checks_marker(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    assert ws.marker_path.is_file() and ws.catalog_path.is_file()
    assert Workspace.init(tmp_path / "ws").root == ws.root
    with pytest.raises(WorkspaceError, match="not a wbdata workspace"):
        Workspace.open(tmp_path)


def test_init_refuses_foreign_non_empty_directory(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(WorkspaceError, match="non-empty directory"):
        Workspace.init(tmp_path)


def test_init_finishes_a_directory_holding_a_concurrent_inits_marker_temp_file(tmp_path):
    # What another process's init leaves for an instant before it renames the marker into place (it raced the
    # concurrent-ingest test in CI): not foreign content. A look-alike that is not the marker's temp file still is.
    (tmp_path / "ws").mkdir()
    (tmp_path / "ws" / ".workspace.json.k3j2_x.tmp").write_bytes(b"{")
    assert Workspace.init(tmp_path / "ws").marker_path.is_file()
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / ".notes.txt.k3j2_x.tmp").write_bytes(b"mine")
    with pytest.raises(WorkspaceError, match="non-empty directory"):
        Workspace.init(tmp_path / "other")


def test_resolve_refuses_paths_escaping_the_workspace(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    assert ws.resolve("artifacts/x") == (ws.root / "artifacts/x").resolve()
    with pytest.raises(WorkspaceError, match="escapes the workspace"):
        ws.resolve("../outside.npz")
    with pytest.raises(WorkspaceError, match="escapes the workspace"):
        ws.resolve("/etc/passwd")


def test_writer_lock_is_exclusive(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    with ws.writer_lock():
        with pytest.raises(WorkspaceError, match="in use by another wbdata process"):
            with Workspace(ws.root).writer_lock():
                pass
    with ws.writer_lock():  # released
        pass


def test_catalog_transaction_rolls_back(tmp_path):
    with Catalog(tmp_path / "c.sqlite") as catalog:
        with pytest.raises(RuntimeError):
            with catalog.transaction() as cur:
                catalog.record_path(cur, "ab" * 32, 10, "/x")
                raise RuntimeError("crash mid-transaction")
        assert catalog.paths_of("ab" * 32) == []
        catalog.record_rejection("/y", "bad", sha256=None, format_name="pico", frame=3, field="timeStampNs")
        assert catalog.rejections()[0].frame == 3
    with sqlite3.connect(tmp_path / "c.sqlite") as conn:
        assert conn.execute("SELECT count(*) FROM rejections").fetchone()[0] == 1


def test_segment_artifact_points_at_the_current_output(tmp_path):
    with Catalog(tmp_path / "c.sqlite") as catalog:
        assert catalog.segment_artifact("cap", 0, "retarget") is None
        catalog._conn.execute("PRAGMA foreign_keys=OFF")  # the mapping table alone, without captures/artifacts rows
        with catalog.transaction() as cur:
            catalog.set_segment_artifact(cur, "cap", 0, "retarget", "k1", "artifacts/retarget/k1/robot.npz")
        with catalog.transaction() as cur:
            catalog.set_segment_artifact(cur, "cap", 0, "retarget", "k2", "artifacts/retarget/k2/robot.npz")
        current = catalog.segment_artifact("cap", 0, "retarget")
        assert current.artifact_key == "k2" and current.relpath.endswith("k2/robot.npz")
        assert catalog.segment_artifact("cap", 0, "label") is None
