"""Per-capture instructions: sidecar and manifest parsing, validation (one error naming file, row and field),
precedence, the catalog record, re-ingest with a new instruction (catalog update, no new artifact), and the CLI path
ingest (sidecar) -> retarget -> label -> publish -> LeRobot tasks table + data card."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from wbdata.capture.instructions import (
    Annotation,
    ManifestError,
    read_manifest,
    read_sidecar,
    resolve_annotation,
    rules,
    sidecar_path,
)
from wbdata.errors import CaptureError

REPO = Path(__file__).resolve().parents[2]


def _capture(tmp_path: Path, name: str = "walk.txt") -> Path:
    path = tmp_path / name
    path.write_text("not parsed here")
    return path


def test_sidecar_is_the_capture_file_name_plus_json(tmp_path):
    cap = _capture(tmp_path)
    assert sidecar_path(cap) == tmp_path / "walk.txt.json" and read_sidecar(cap) is None
    sidecar_path(cap).write_text(json.dumps({"instruction": "  pick the cup ", "tags": ["pick", "kitchen"]}))
    ann = read_sidecar(cap)
    assert ann.instruction == "pick the cup" and ann.tags == ("pick", "kitchen") and "walk.txt.json" in ann.source


@pytest.mark.parametrize(
    "content, field, reason",
    [
        ("{not json", "<file>", "unreadable JSON"),
        ('["a"]', "<root>", "expected a JSON object"),
        ('{"tags": ["a"]}', "instruction", "missing"),
        ('{"instruction": "x", "task": "y"}', "task", "unknown key"),
        ('{"instruction": 3}', "instruction", "expected a string"),
        ('{"instruction": "   "}', "instruction", "empty"),
        ('{"instruction": "a\\nb"}', "instruction", "control character"),
        ('{"instruction": "x", "tags": "pick"}', "tags", "list of strings"),
        ('{"instruction": "x", "tags": ["ok", "no spaces"]}', "tags[1]", "is not a tag"),
        ('{"instruction": "x", "tags": ["a", "a"]}', "tags", "duplicate"),
    ],
)
def test_bad_sidecar_names_file_and_field(tmp_path, content, field, reason):
    cap = _capture(tmp_path)
    sidecar_path(cap).write_text(content)
    with pytest.raises(CaptureError, match=reason) as exc:
        read_sidecar(cap)
    assert exc.value.field == field and exc.value.path == str(sidecar_path(cap))


def test_sidecar_limits(tmp_path):
    cap = _capture(tmp_path)
    sidecar_path(cap).write_text(json.dumps({"instruction": "x" * (rules().max_instruction_chars + 1)}))
    with pytest.raises(CaptureError, match="at most"):
        read_sidecar(cap)
    sidecar_path(cap).write_text(
        json.dumps({"instruction": "x", "tags": [f"t{i}" for i in range(rules().max_tags + 1)]})
    )
    with pytest.raises(CaptureError, match="tags, at most"):
        read_sidecar(cap)
    sidecar_path(cap).write_text(" " * (rules().max_sidecar_bytes + 1))
    with pytest.raises(CaptureError, match="bytes, at most"):
        read_sidecar(cap)


def test_sidecar_link_out_of_the_capture_directory_is_refused(tmp_path):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "secret.json").write_text(json.dumps({"instruction": "x"}))
    (tmp_path / "caps").mkdir()
    cap = _capture(tmp_path / "caps")
    sidecar_path(cap).symlink_to(tmp_path / "elsewhere" / "secret.json")
    with pytest.raises(CaptureError, match="outside the capture's directory"):
        read_sidecar(cap)


def _manifest(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "manifest.csv"
    path.write_text(text)
    return path


def test_manifest_rows_resolve_relative_to_the_manifest(tmp_path):
    (tmp_path / "a").mkdir()
    m = read_manifest(
        _manifest(tmp_path, 'path,instruction,tags\na/walk.txt,"walk, then stop",walk; outdoor\nb.bvh,jump,\n')
    )
    assert m[(tmp_path / "a/walk.txt").resolve()] == Annotation(
        "walk, then stop", ("walk", "outdoor"), f"manifest {tmp_path / 'manifest.csv'}:2"
    )
    assert m[(tmp_path / "b.bvh").resolve()].tags == ()


@pytest.mark.parametrize(
    "text, message",
    [
        ("file,instruction\nx,y\n", "line 1: column 'path' missing"),
        ("path,instruction,extra\nx,y,z\n", "line 1: column 'extra': unknown"),
        ("path,instruction\n../x.txt,y\n", "line 2: column 'path': '../x.txt' leaves the manifest's directory"),
        ("path,instruction\n/etc/x.txt,y\n", "line 2: column 'path': must be relative"),
        ("path,instruction\nx.txt,y\nx.txt,z\n", "line 3: column 'path': 'x.txt' is listed twice"),
        ("path,instruction\nx.txt,\n", "line 2: column 'instruction': empty"),
        ("path,instruction,tags\nx.txt,y,bad tag\n", r"line 2: column 'tags\[0\]'"),
        ("path,instruction\nx.txt,y,z\n", "line 2: column '<row>': more fields than the header"),
    ],
)
def test_bad_manifest_names_file_line_and_column(tmp_path, text, message):
    path = _manifest(tmp_path, text)
    with pytest.raises(ManifestError, match=message) as exc:
        read_manifest(path)
    assert str(exc.value).startswith(str(path))


def test_precedence_sidecar_then_manifest_then_cli(tmp_path):
    cap = _capture(tmp_path)
    manifest = read_manifest(_manifest(tmp_path, "path,instruction\nwalk.txt,from the manifest\n"))
    assert resolve_annotation(cap, None, "") is None
    assert resolve_annotation(cap, None, "from the cli").instruction == "from the cli"
    assert resolve_annotation(cap, manifest, "from the cli").instruction == "from the manifest"
    sidecar_path(cap).write_text(json.dumps({"instruction": "from the sidecar"}))
    assert resolve_annotation(cap, manifest, "from the cli").instruction == "from the sidecar"


# ------------------------------------------------------------------------------------------------- ingest, catalog
def _ws_with_sample(tmp_path, **kwargs):
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig
    from wbdata.sample_data import sample_capture_path
    from wbdata.workspace import Workspace

    cap = tmp_path / "caps" / "sample.txt"
    if not cap.exists():
        cap.parent.mkdir(exist_ok=True)
        shutil.copy(sample_capture_path(), cap)
    ws = Workspace.init(tmp_path / "ws")
    return ws, cap, list(ingest_paths(ws, [cap], IngestConfig.defaults(), jobs=1, **kwargs))


def test_reingest_with_a_new_instruction_updates_the_catalog_only(tmp_path):
    ws, cap, (first,) = _ws_with_sample(tmp_path, instruction="walk around")
    assert first.status == "accepted" and first.instruction == "walk around"
    with ws.catalog() as catalog:
        before = catalog.captures()[0]
        artifacts = len(catalog.artifacts("ingest"))
    assert before.instruction == "walk around" and before.instruction_source == "--instruction"
    sidecar_path(cap).write_text(json.dumps({"instruction": "pick up the box", "tags": ["pick"]}))
    _, _, (again,) = _ws_with_sample(tmp_path, instruction="walk around")
    assert again.status == "updated" and again.instruction == "pick up the box" and again.tags == ["pick"]
    assert "was 'walk around'" in again.reason
    with ws.catalog() as catalog:
        after = catalog.captures()[0]
        assert len(catalog.artifacts("ingest")) == artifacts  # nothing re-read
    assert after.artifact_key == before.artifact_key and after.instruction == "pick up the box"
    assert after.tags == ("pick",) and "sample.txt.json" in after.instruction_source
    _, _, (same,) = _ws_with_sample(tmp_path)  # no source given: the catalog keeps its instruction
    assert same.status == "duplicate" and same.instruction == "pick up the box"


def test_bad_sidecar_rejects_only_its_capture(tmp_path):
    (tmp_path / "caps").mkdir()
    from wbdata.sample_data import sample_capture_path

    shutil.copy(sample_capture_path(), tmp_path / "caps" / "sample.txt")
    (tmp_path / "caps" / "sample.txt.json").write_text('{"instruction": "x", "tag": []}')
    ws, cap, (report,) = _ws_with_sample(tmp_path)
    assert report.status == "rejected" and "sample.txt.json" in report.reason and report.field == "tag"
    with ws.catalog() as catalog:
        assert not catalog.captures() and catalog.rejections()[0].field == "tag"


def test_old_catalog_gains_the_annotation_columns(tmp_path):
    import sqlite3

    from wbdata.workspace import Catalog

    db = tmp_path / "catalog.sqlite"
    conn = sqlite3.connect(db)
    conn.execute(
        "CREATE TABLE captures (capture_id TEXT PRIMARY KEY, raw_sha256 TEXT NOT NULL UNIQUE, path TEXT NOT "
        "NULL, format TEXT NOT NULL, kind TEXT NOT NULL, artifact_key TEXT NOT NULL, frames INTEGER NOT NULL,"
        " fps REAL NOT NULL, duration_s REAL NOT NULL, num_segments INTEGER NOT NULL, instruction TEXT NOT "
        "NULL DEFAULT '', updated REAL NOT NULL)"
    )
    conn.execute("INSERT INTO captures VALUES ('c', 's', 'p', 'pico', 'human', 'k', 10, 50, 0.2, 1, 'walk', 0)")
    conn.commit()
    conn.close()
    with Catalog(db) as catalog:
        (row,) = catalog.captures()
    assert row.instruction == "walk" and row.tags == () and row.instruction_source == ""


# ------------------------------------------------------------------------------------------------- the CLI path
def _cli(*args, cwd=REPO):
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=900
    )


def test_cli_manifest_errors_are_usage_errors(tmp_path):
    bad = _manifest(tmp_path, "path,instruction\n../x.txt,y\n")
    proc = _cli("ingest", tmp_path, "--ws", tmp_path / "ws", "--manifest", bad)
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0
    assert "manifest.csv: line 2: column 'path'" in proc.stderr
    proc = _cli("ingest", tmp_path, "--ws", tmp_path / "ws", "--instruction", "x" * 501)
    assert proc.returncode == 2 and "--instruction: 501 characters" in proc.stderr


def test_cli_sidecar_instruction_reaches_the_tasks_table_and_the_card(tmp_path):
    import pandas as pd

    from wbdata.sample_data import sample_capture_path

    caps = tmp_path / "caps"
    caps.mkdir()
    shutil.copy(sample_capture_path(), caps / "sample.txt")
    (caps / "sample.txt.json").write_text(json.dumps({"instruction": "pick up the box", "tags": ["pick", "demo"]}))
    ws = tmp_path / "ws"
    proc = _cli("ingest", caps, "--ws", ws, "--json", "--jobs", "1", "--instruction", "overridden by the sidecar")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["instruction"] == "pick up the box"
    for args in (
        ("retarget", "--ws", ws, "-j", "1", "--hand-model", "dex3"),
        ("label-uwbc", "--ws", ws, "--profiles", "sonic"),
    ):
        proc = _cli(*args)
        assert proc.returncode == 0, proc.stderr
    proc = _cli("publish", "--ws", ws, "--name", "pick", "--version", "1.0.0", "--root", tmp_path / "reg", "--json")
    assert proc.returncode == 0, proc.stderr
    (version_dir,) = [p for p in (tmp_path / "reg").rglob("tasks.parquet")]
    tasks = pd.read_parquet(version_dir)
    assert list(tasks.index) == ["pick up the box"] and tasks["task_index"].tolist() == [0]
    card = (version_dir.parents[1] / "README.md").read_text()
    assert "| pick up the box | 1 | demo (1), pick (1) |" in card
    lineage = json.loads((version_dir.parent / "lineage.json").read_text())
    assert lineage["episodes"][0]["lineage"]["task_tags"] == ["pick", "demo"]
