"""``label-uwbc --ws WS --publish NAME@X.Y.Z``: the version written while labelling is byte for byte the one
``label-uwbc --ws`` then ``publish --ws`` writes, whatever order the label tasks complete in; a failure or a crash
mid-stream leaves no version, and a rerun completes it."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from pipelines.stage import run_task
from tests.dataset.test_workspace import CSV_FPS, robot_csv
from wbdata.dataset.published import CARD_FILE, RECORD_FILE

REPO = Path(__file__).resolve().parents[2]
LABEL_ARGS = ("--profiles", "sonic,amo", "--no-gate")  # label_and_publish's defaults


class CompletionOrderExecutor:
    """Runs every task in this process, then yields the results in reverse (the latest planned completes first)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def map(self, tasks):
        yield from reversed([run_task(task) for task in tasks])


@pytest.fixture(scope="module")
def ingested(tmp_path_factory):
    """A workspace of four ingested robot captures (not labelled), kept as a pristine copy."""
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig
    from wbdata.workspace import Workspace

    tmp = tmp_path_factory.mktemp("ingested")
    ws = Workspace.init(tmp / "ws")
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)
    paths = [robot_csv(tmp / f"{n}.csv", frames, speed) for n, frames, speed in
             (("a", 60, 0.4), ("b", 75, 0.2), ("c", 45, 0.3), ("d", 52, 0.5))]  # fmt: skip
    assert all(r.status == "accepted" for r in ingest_paths(ws, paths, config, jobs=1, instruction="walk"))
    return ws.root


def fresh(pristine: Path, where: Path) -> Path:
    """A copy of the pristine workspace at ``where`` (the same path for runs that are compared)."""
    if where.exists():
        shutil.rmtree(where)
    shutil.copytree(pristine, where)
    return where


def invoke(command, *args):
    return CliRunner().invoke(command, [str(a) for a in args], catch_exceptions=False)


def version_files(path: Path) -> dict[str, bytes]:
    """Every file of a published version, the record and card without their wall-clock fields."""
    record = json.loads((path / RECORD_FILE).read_text())
    created = record.pop("created_utc")
    for entry in record["files"].values():
        entry.pop("mtime_ns", None)
    record["files"].pop(CARD_FILE)  # its bytes name the time (compared below without it)
    out = {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}
    out[RECORD_FILE] = json.dumps(record, sort_keys=True).encode()
    out[CARD_FILE] = out[CARD_FILE].replace(created.encode(), b"<created>")
    return out


def plain(pristine: Path, ws_path: Path, root: Path) -> dict[str, bytes]:
    """label-uwbc --ws then publish --ws, the serial way."""
    from wbdata.commands.dataset import publish
    from wbdata.commands.uwbc import label_uwbc

    ws = fresh(pristine, ws_path)
    out = invoke(label_uwbc, "--ws", ws, *LABEL_ARGS, "-j", 1)
    assert out.exit_code == 0, out.output
    out = invoke(publish, "--ws", ws, "--name", "walks", "--version", "1.0.0", "--root", root, "--json")
    assert out.exit_code == 0, out.output
    return version_files(root / "walks" / "1.0.0")


def test_streamed_publish_equals_label_then_publish(ingested, tmp_path):
    from pipelines.label_publish import label_and_publish
    from wbdata.workspace import Workspace

    ws_path = tmp_path / "ws"
    expected = plain(ingested, ws_path, tmp_path / "plain")

    ws = Workspace.open(fresh(ingested, ws_path))
    reports = []
    published, skipped = label_and_publish(
        ws,
        ["sonic", "amo"],
        name="walks",
        version="1.0.0",
        root=tmp_path / "streamed",
        selection={"workspace": str(ws_path.absolute()), "select": []},
        executor=CompletionOrderExecutor(),
        on_report=reports.append,
    )
    with ws.catalog() as catalog:
        order = [c.capture_id for c in catalog.captures()]
    assert [r.capture_id for r in reports] == order[::-1]  # labels completed last capture first
    assert all(r.status == "labelled" for r in reports) and not skipped
    assert published.record["episodes"] == 4
    lineage = published.reader().meta_json("meta/lineage.json")
    assert [e["lineage"]["capture_id"] for e in lineage["episodes"]] == order  # written in catalog order
    assert version_files(published.path) == expected


def test_streamed_publish_cli_equals_label_then_publish(ingested, tmp_path):
    from wbdata.commands.uwbc import label_uwbc

    ws_path = tmp_path / "ws"
    expected = plain(ingested, ws_path, tmp_path / "plain")
    ws = fresh(ingested, ws_path)
    root = tmp_path / "streamed"
    out = invoke(label_uwbc, "--ws", ws, *LABEL_ARGS, "-j", 2, "--publish", "walks@1.0.0", "--root", root)
    assert out.exit_code == 0, out.output
    assert "published walks@1.0.0: 4 episodes" in out.output
    assert version_files(root / "walks" / "1.0.0") == expected


def test_a_failure_mid_stream_leaves_no_version_and_a_rerun_completes(ingested, tmp_path, monkeypatch):
    from pipelines.label_publish import label_and_publish
    from wbdata.dataset.errors import VersionNotFoundError
    from wbdata.dataset.registry import open_version
    from wbdata.dataset.workspace import EpisodeSource
    from wbdata.workspace import Workspace

    ws_path = tmp_path / "ws"
    expected = plain(ingested, ws_path, tmp_path / "plain")
    ws = Workspace.open(fresh(ingested, ws_path))
    root = tmp_path / "streamed"
    load = EpisodeSource.load
    calls = []

    def fail_second(self):
        calls.append(self.episode_id)
        if len(calls) == 2:
            raise OSError(5, "Input/output error", str(self.robot_path))
        return load(self)

    monkeypatch.setattr(EpisodeSource, "load", fail_second)
    kwargs = dict(name="walks", version="1.0.0", root=root, selection={"workspace": str(ws_path), "select": []})
    with pytest.raises(OSError, match="Input/output error"):
        label_and_publish(ws, ["sonic", "amo"], jobs=1, **kwargs)
    with pytest.raises(VersionNotFoundError):
        open_version("walks@1.0.0", root)
    assert not [p for p in (root / ".staging").iterdir()]  # the half-written version was removed
    with ws.catalog() as catalog:
        labelled = len(catalog.artifacts("label"))
    assert 2 <= labelled < 4  # the labels made before the failure are kept, the run stopped there

    monkeypatch.setattr(EpisodeSource, "load", load)
    reports = []
    published, _ = label_and_publish(ws, ["sonic", "amo"], jobs=1, on_report=reports.append, **kwargs)
    assert sorted(r.status for r in reports).count("cached") == labelled
    assert version_files(published.path) == expected


CRASH = """
import os, signal, sys
from wbdata.dataset.workspace import EpisodeSource
load, calls = EpisodeSource.load, []
def crash_second(self):
    calls.append(1)
    if len(calls) == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return load(self)
EpisodeSource.load = crash_second
from wbdata.cli import main
sys.argv = ["wbdata", *sys.argv[1:]]
main()
"""


def test_a_crash_mid_stream_leaves_no_version_and_a_rerun_completes(ingested, tmp_path):
    from wbdata.cli import main  # noqa: F401 - the entry point the crash script runs

    ws_path = tmp_path / "ws"
    expected = plain(ingested, ws_path, tmp_path / "plain")
    ws = fresh(ingested, ws_path)
    root = tmp_path / "streamed"
    args = ["label-uwbc", "--ws", str(ws), *LABEL_ARGS, "-j", "1", "--publish", "walks@1.0.0"]
    args += ["--root", str(root)]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    crashed = subprocess.run([sys.executable, "-c", CRASH, *args], cwd=REPO, env=env, capture_output=True, timeout=300)
    assert crashed.returncode == -9, crashed.stderr
    assert not (root / "walks" / "1.0.0").exists()
    assert any((root / ".staging").iterdir())  # the crash's leftover, invisible
    rerun = subprocess.run([sys.executable, "-m", "wbdata.cli", *args], cwd=REPO, env=env, capture_output=True)
    assert rerun.returncode == 0, rerun.stderr
    assert not any((root / ".staging").iterdir())
    assert version_files(root / "walks" / "1.0.0") == expected


def test_publish_options_need_publish_and_ws(tmp_path):
    from wbdata.commands.uwbc import label_uwbc

    out = CliRunner().invoke(label_uwbc, ["--ws", str(tmp_path), "--description", "x"])
    assert out.exit_code == 2 and "apply with --publish" in out.output
    out = CliRunner().invoke(label_uwbc, [str(tmp_path / "a.npz"), "-o", "b.npz", "--publish", "a@1.0.0"])
    assert out.exit_code == 2 and "--publish is for --ws" in out.output


def test_label_planning_reads_catalog_rows_not_files(ingested, tmp_path, monkeypatch):
    import pipelines.label as label
    from wbdata.workspace import Workspace

    ws = Workspace.open(fresh(ingested, tmp_path / "ws"))
    hashed = []
    monkeypatch.setattr(label, "sha256_file", lambda path: hashed.append(path))
    reports = list(label.label_workspace(ws, ["sonic"], jobs=1))
    assert [r.status for r in reports] == ["labelled"] * 4 and not hashed  # keys from the sha256 ingest recorded
    with ws.catalog() as catalog:
        rows = [(c, s) for c in catalog.captures() for s in catalog.segments(c.capture_id)]
        for capture, segment in rows:
            art = catalog.artifact(
                catalog.segment_artifact(capture.capture_id, segment.segment_index, "label").artifact_key
            )
            assert list(art.inputs) == [segment.sha256]


def test_a_failed_capture_is_skipped_alike(ingested, tmp_path):
    """A segment whose label fails (its file damaged after ingest) is skipped the same way by both paths."""
    from wbdata.commands.dataset import publish
    from wbdata.commands.uwbc import label_uwbc
    from wbdata.workspace import Workspace

    def damaged(where: Path) -> Path:
        ws = Workspace.open(fresh(ingested, where))
        with ws.catalog() as catalog:
            capture = catalog.captures()[1]
            path = ws.resolve(catalog.segments(capture.capture_id)[0].relpath)
        path.write_bytes(path.read_bytes()[:-7])
        return ws.root

    ws_path = tmp_path / "ws"
    ws = damaged(ws_path)
    assert invoke(label_uwbc, "--ws", ws, *LABEL_ARGS, "-j", 1).exit_code == 1  # a capture failed
    out = invoke(publish, "--ws", ws, "--name", "walks", "--version", "1.0.0", "--root", tmp_path / "plain", "--json")
    assert out.exit_code == 0, out.output
    plain_skipped = json.loads(out.output)["skipped"]
    assert len(plain_skipped) == 1

    ws = damaged(ws_path)
    args = ["--ws", ws, *LABEL_ARGS, "-j", 2, "--publish", "walks@1.0.0", "--root", tmp_path / "streamed", "--json"]
    out = invoke(label_uwbc, *args)
    assert out.exit_code == 1  # the label failure is reported; the version is published without it
    lines = [json.loads(line) for line in out.output.splitlines()]
    assert [line["status"] for line in lines[:-1]].count("failed") == 1
    assert lines[-1]["skipped"] == plain_skipped and lines[-1]["episodes"] == 3
    assert version_files(tmp_path / "streamed" / "walks" / "1.0.0") == version_files(
        tmp_path / "plain" / "walks" / "1.0.0"
    )


def test_an_existing_version_fails_before_anything_is_labelled(ingested, tmp_path):
    from wbdata.commands.uwbc import label_uwbc
    from wbdata.workspace import Workspace

    ws = fresh(ingested, tmp_path / "ws")
    args = ["--ws", ws, *LABEL_ARGS, "-j", 1, "--publish", "walks@1.0.0", "--root", tmp_path / "reg"]
    assert invoke(label_uwbc, *args).exit_code == 0
    again = fresh(ingested, tmp_path / "ws")
    out = invoke(label_uwbc, *args)
    assert out.exit_code == 1 and "published already" in out.output and "Traceback" not in out.output
    with Workspace.open(again).catalog() as catalog:
        assert not catalog.artifacts("label")


def test_a_capture_not_retargeted_is_skipped_and_the_rest_streams(ingested, tmp_path):
    from pipelines.ingest import ingest_paths
    from pipelines.label_publish import label_and_publish
    from wbdata.capture.config import IngestConfig
    from wbdata.sample_data import sample_capture_path
    from wbdata.workspace import Workspace

    ws = Workspace.open(fresh(ingested, tmp_path / "ws"))
    human = tmp_path / "human.txt"
    human.write_text("\n".join(sample_capture_path().read_text().splitlines()[:121]) + "\n")  # 2 s of the sample
    assert [r.status for r in ingest_paths(ws, [human], IngestConfig.defaults(), jobs=1)] == ["accepted"]
    reports = []
    published, skipped = label_and_publish(
        ws, ["sonic"], name="walks", version="1.0.0", root=tmp_path / "reg", jobs=1, on_report=reports.append
    )
    assert sorted(r.status for r in reports) == ["labelled"] * 4 + ["skipped"]
    assert "retarget it to a robot motion first" in next(r.reason for r in reports if r.status == "skipped")
    assert published.record["episodes"] == 4 and [s["reason"] for s in skipped] == [
        "not retargeted (run `wbdata retarget --ws WS`)"
    ]
