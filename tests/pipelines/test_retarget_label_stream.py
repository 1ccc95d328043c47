"""One stream from retarget to publish (``label-uwbc --ws WS --retarget --publish NAME@X.Y.Z``): executors take a
task source that may have nothing ready until a result comes back (:data:`pipelines.executor.NOTHING_READY`), and the
version written while retargeting and labelling is byte for byte the one ``retarget --ws``, ``label-uwbc --ws`` and
``publish --ws`` write one after the other, whatever order the tasks complete in."""

from __future__ import annotations

import json
from collections import deque
from pathlib import Path
from typing import Any

import pytest

from pipelines.executor import NOTHING_READY, LocalExecutor, SourceStalledError
from pipelines.stage import Stage, StageTask, run_task
from tests.dataset.test_workspace import CSV_FPS, robot_csv
from tests.pipelines.test_label_publish import fresh, invoke, version_files

LABEL_ARGS = ("--profiles", "sonic,amo", "--no-gate")
#: (first frame line, frames) of the bundled sample for each human capture (different lengths: they finish apart).
HUMAN_SLICES = ((1, 120), (200, 90), (400, 150))


def _step(inputs: dict[str, Path], config: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    return {"i": config["i"], "step": config["step"]}


FIRST, SECOND = Stage("first", 1, _step), Stage("second", 1, _step)


def _task(tmp: Path, stage: Stage, i: int) -> StageTask:
    key = stage.artifact_key([str(i)], {"i": i})
    return StageTask(stage, key, {}, {"i": i, "step": stage.name}, tmp / stage.name / key, tmp / ".staging", root=tmp)


class Chained:
    """A source of ``count`` first-step tasks, each followed by its second step once its result is handed back."""

    def __init__(self, tmp: Path, count: int):
        self.tmp, self.count = tmp, count
        self.ready: deque[StageTask] = deque()
        self.waiting: set[int] = set()
        self.log: list[tuple[str, int]] = []

    def tasks(self):
        for i in range(self.count):
            while self.ready:
                yield self.ready.popleft()
            self.waiting.add(i)
            yield _task(self.tmp, FIRST, i)
        while self.waiting or self.ready:
            yield self.ready.popleft() if self.ready else NOTHING_READY

    def done(self, result) -> None:
        i, step = result.summary["i"], result.summary["step"]
        self.log.append((step, i))
        if step == "first":
            self.waiting.discard(i)
            self.ready.append(_task(self.tmp, SECOND, i))


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_source_with_nothing_ready_gets_its_tasks_run_as_results_come_back(tmp_path, jobs):
    source = Chained(tmp_path, 7)
    for result in LocalExecutor(jobs).map(source.tasks()):
        assert result.ok, result.error
        source.done(result)
    assert sorted(source.log) == sorted([("first", i) for i in range(7)] + [("second", i) for i in range(7)])
    for i in range(7):
        assert source.log.index(("first", i)) < source.log.index(("second", i))


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_source_waiting_on_nothing_in_flight_is_an_error(tmp_path, jobs):
    def stalled():
        yield _task(tmp_path, FIRST, 0)
        while True:
            yield NOTHING_READY

    with pytest.raises(SourceStalledError, match="would wait forever"):
        list(LocalExecutor(jobs).map(stalled()))


class LastInFirstOut:
    """Runs tasks in this process, three taken ahead; the latest taken completes first (completion out of order)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def map(self, tasks):
        source, window, exhausted = iter(tasks), [], False
        while True:
            while not exhausted and len(window) < 3:
                task = next(source, None)
                if task is None:
                    exhausted = True
                elif task is NOTHING_READY:
                    break
                else:
                    window.append(task)
            if not window:
                assert exhausted, "the stream's source waits on nothing in flight"
                return
            yield run_task(window.pop())


@pytest.fixture(scope="module")
def ingested(tmp_path_factory):
    """A workspace of three human captures (slices of the bundled sample) and two robot captures, ingested."""
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig
    from wbdata.sample_data import sample_capture_path
    from wbdata.workspace import Workspace

    tmp = tmp_path_factory.mktemp("ingested")
    ws = Workspace.init(tmp / "ws")
    lines = sample_capture_path().read_text().splitlines()
    paths = [robot_csv(tmp / "r0.csv", 60, 0.4)]
    for n, (start, frames) in enumerate(HUMAN_SLICES):
        path = tmp / f"h{n}.txt"
        path.write_text("\n".join([lines[0], *lines[start : start + frames]]) + "\n")
        paths.append(path)
    paths.insert(2, robot_csv(tmp / "r1.csv", 75, 0.2))
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)
    assert [r.status for r in ingest_paths(ws, paths, config, jobs=1)] == ["accepted"] * 5
    return ws.root


def _serial(pristine: Path, ws_path: Path, root: Path) -> dict[str, bytes]:
    """retarget --ws, label-uwbc --ws, publish --ws, one after the other."""
    from wbdata.commands.dataset import publish
    from wbdata.commands.retarget import retarget
    from wbdata.commands.uwbc import label_uwbc

    ws = fresh(pristine, ws_path)
    out = invoke(retarget, "--ws", ws, "-j", 1)
    assert out.exit_code == 0, out.output
    out = invoke(label_uwbc, "--ws", ws, *LABEL_ARGS, "-j", 1)
    assert out.exit_code == 0, out.output
    out = invoke(publish, "--ws", ws, "--name", "walks", "--version", "1.0.0", "--root", root, "--json")
    assert out.exit_code == 0, out.output
    return version_files(root / "walks" / "1.0.0")


@pytest.fixture(scope="module")
def expected(ingested, tmp_path_factory):
    """The serial version's files, each segment's current artifacts after it, and the workspace path every run
    uses (the lineage names it)."""
    tmp = tmp_path_factory.mktemp("serial")
    files = _serial(ingested, tmp / "ws", tmp / "registry")
    return files, _current(tmp / "ws"), tmp / "ws"


def _current(ws_path: Path) -> list[tuple]:
    """Each segment's current retarget and label artifact keys, in catalog order."""
    from wbdata.workspace import Workspace

    with Workspace.open(ws_path).catalog() as catalog:
        rows = [(c.capture_id, s.segment_index) for c in catalog.captures() for s in catalog.segments(c.capture_id)]
        return [
            (
                cid,
                i,
                *(getattr(catalog.segment_artifact(cid, i, st), "artifact_key", None) for st in ("retarget", "label")),
            )
            for cid, i in rows
        ]


def test_retarget_label_publish_in_one_stream_equals_the_three_commands(ingested, expected, tmp_path):
    from pipelines.label_publish import label_and_publish
    from wbdata.workspace import Workspace

    files, current, ws_path = expected
    ws = Workspace.open(fresh(ingested, ws_path))
    retargets, reports = [], []
    published, skipped = label_and_publish(
        ws,
        ["sonic", "amo"],
        name="walks",
        version="1.0.0",
        root=tmp_path / "streamed",
        selection={"workspace": str(ws_path.absolute()), "select": []},
        executor=LastInFirstOut(),
        on_report=reports.append,
        retarget=True,
        on_retarget=retargets.append,
    )
    assert sorted(r.status for r in retargets) == ["done"] * len(HUMAN_SLICES)
    assert sorted(r.status for r in reports) == ["labelled"] * 5 and not skipped
    with ws.catalog() as catalog:
        order = [c.capture_id for c in catalog.captures()]
    assert [r.capture_id for r in reports] != order  # the labels completed out of catalog order
    assert _current(ws_path) == current
    assert version_files(published.path) == files


def test_label_uwbc_retarget_publish_cli_equals_the_three_commands(ingested, expected, tmp_path):
    from wbdata.commands.uwbc import label_uwbc

    files, _, ws_path = expected
    ws = fresh(ingested, ws_path)
    root = tmp_path / "streamed"
    args = ["--ws", ws, *LABEL_ARGS, "-j", 2, "--retarget", "--publish", "walks@1.0.0"]
    out = invoke(label_uwbc, *args, "--root", root, "--json")
    assert out.exit_code == 0, out.output
    lines = [json.loads(line) for line in out.output.splitlines()]
    assert [line["status"] for line in lines if line.get("stage") == "retarget"] == ["done"] * len(HUMAN_SLICES)
    assert lines[-1]["episodes"] == 5 and lines[-1]["skipped"] == []
    assert version_files(root / "walks" / "1.0.0") == files
    again = invoke(label_uwbc, "--ws", ws, *LABEL_ARGS, "-j", 2, "--retarget", "--json")
    assert again.exit_code == 0, again.output
    statuses = [json.loads(line)["status"] for line in again.output.splitlines()]
    assert statuses == ["cached"] * (len(HUMAN_SLICES) + 5)  # rerun: every retarget and label from the cache


def test_a_failure_mid_stream_leaves_no_version_and_a_rerun_resumes_from_the_caches(
    ingested, expected, tmp_path, monkeypatch
):
    from pipelines.label_publish import label_and_publish
    from wbdata.dataset.errors import VersionNotFoundError
    from wbdata.dataset.registry import open_version
    from wbdata.dataset.workspace import EpisodeSource
    from wbdata.workspace import Workspace

    files, _, ws_path = expected
    ws = Workspace.open(fresh(ingested, ws_path))
    root = tmp_path / "streamed"
    load, calls = EpisodeSource.load, []

    def fail_third(self):
        calls.append(self.episode_id)
        if len(calls) == 3:
            raise OSError(5, "Input/output error", str(self.robot_path))
        return load(self)

    monkeypatch.setattr(EpisodeSource, "load", fail_third)
    kwargs: dict[str, Any] = dict(
        name="walks", version="1.0.0", root=root, selection={"workspace": str(ws_path.absolute()), "select": []}
    )
    kwargs.update(jobs=1, retarget=True)
    with pytest.raises(OSError, match="Input/output error"):
        label_and_publish(ws, ["sonic", "amo"], **kwargs)
    with pytest.raises(VersionNotFoundError):
        open_version("walks@1.0.0", root)
    assert not list((root / ".staging").iterdir())
    with ws.catalog() as catalog:
        retargeted = len(catalog.artifacts("retarget"))
    assert 1 <= retargeted < len(HUMAN_SLICES)  # stopped mid-way, what was retargeted is recorded

    monkeypatch.setattr(EpisodeSource, "load", load)
    retargets: list[Any] = []
    published, _ = label_and_publish(ws, ["sonic", "amo"], on_retarget=retargets.append, **kwargs)
    assert [r.status for r in retargets].count("cached") == retargeted
    assert version_files(published.path) == files


def test_retarget_options_need_ws_and_retarget(tmp_path):
    from click.testing import CliRunner

    from wbdata.commands.uwbc import label_uwbc

    out = CliRunner().invoke(label_uwbc, [str(tmp_path / "a.npz"), "-o", "b.npz", "--retarget"])
    assert out.exit_code == 2 and "--retarget is for --ws" in out.output
    out = CliRunner().invoke(label_uwbc, ["--ws", str(tmp_path), "--retarget-config", "smpl24_pico"])
    assert out.exit_code == 2 and "applies with --retarget" in out.output


def test_a_segment_that_fails_to_retarget_is_skipped_alike(ingested, expected, tmp_path):
    """A human segment whose retarget fails (its file damaged after ingest): its capture is skipped by the label run
    and left out of the version, by the stream as by the three commands."""
    from pipelines.label_publish import label_and_publish
    from wbdata.commands.dataset import publish
    from wbdata.commands.retarget import retarget
    from wbdata.commands.uwbc import label_uwbc
    from wbdata.workspace import Workspace

    _, _, ws_path = expected

    def damaged() -> Workspace:
        ws = Workspace.open(fresh(ingested, ws_path))
        with ws.catalog() as catalog:
            human = next(c for c in catalog.captures() if c.kind == "human")
            path = ws.resolve(catalog.segments(human.capture_id)[0].relpath)
        path.write_bytes(path.read_bytes()[:-7])
        return ws

    ws = damaged()
    assert invoke(retarget, "--ws", ws.root, "-j", 1).exit_code == 1
    assert invoke(label_uwbc, "--ws", ws.root, *LABEL_ARGS, "-j", 1).exit_code == 0  # the capture is skipped
    out = invoke(publish, "--ws", ws.root, "--name", "walks", "--version", "1.0.0", "--root", tmp_path / "plain")
    assert out.exit_code == 0, out.output
    serial = version_files(tmp_path / "plain" / "walks" / "1.0.0")

    ws = damaged()
    retargets, reports = [], []
    published, skipped = label_and_publish(
        ws,
        ["sonic", "amo"],
        name="walks",
        version="1.0.0",
        root=tmp_path / "streamed",
        selection={"workspace": str(ws_path.absolute()), "select": []},
        executor=LastInFirstOut(),
        on_report=reports.append,
        retarget=True,
        on_retarget=retargets.append,
    )
    assert sorted(r.status for r in retargets) == ["done"] * (len(HUMAN_SLICES) - 1) + ["failed"]
    assert sorted(r.status for r in reports) == ["labelled"] * 4 + ["skipped"]
    assert [s["reason"] for s in skipped] == ["not retargeted (run `wbdata retarget --ws WS`)"]
    assert published.record["episodes"] == 4 and version_files(published.path) == serial
