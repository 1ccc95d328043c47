"""Retarget planning reads catalog rows only: no segment file is loaded or hashed in the driver, tasks are planned
lazily as the executor takes them, and an older workspace (rows without the recorded sha256 / source) plans the
same tasks, reading each segment once and recording what it read."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

import pipelines.retarget as retarget_stage
import wbdata.io
from pipelines.ingest import ingest_paths
from pipelines.retarget import retarget_workspace
from pipelines.stage import StageResult, StageTask
from tests.shared_data import cmu_bvh
from wbdata.capture.config import IngestConfig
from wbdata.motion import HumanMotion
from wbdata.sample_data import sample_capture_path
from wbdata.workspace import Workspace

#: PICO captures made from the sample (each a few frames shorter: distinct content) besides the CMU clip.
PICO_VARIANTS = 3


class PlanningExecutor:
    """An executor that runs nothing: it takes the tasks one at a time and notes how many segments the pipeline had
    planned when each was taken (a lazy plan hands the first over after planning one)."""

    def __init__(self, planned: list[int]):
        self.tasks: list[StageTask] = []
        self.planned_when_taken: list[int] = []
        self._planned = planned

    def __enter__(self) -> PlanningExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def map(self, tasks: Iterable[StageTask]) -> Iterator[StageResult]:
        for task in tasks:
            self.planned_when_taken.append(len(self._planned))
            self.tasks.append(task)
        return iter(())


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Workspace:
    root = tmp_path_factory.mktemp("planning")
    lines = sample_capture_path().read_text().splitlines(keepends=True)
    captures = [cmu_bvh()]
    for i in range(PICO_VARIANTS):
        path = root / f"pico-{i}.txt"
        path.write_text("".join(lines[: len(lines) - 5 * (i + 1)]))
        captures.append(path)
    ws = Workspace.init(root / "ws")
    reports = list(ingest_paths(ws, captures, IngestConfig.defaults(), jobs=1))
    assert {r.status for r in reports} == {"accepted"}
    return ws


@pytest.fixture
def reads(monkeypatch) -> dict[str, int]:
    """Counts of segment loads and file hashes in this process."""
    counts = {"load": 0, "sha256": 0}
    load, sha256_file = HumanMotion.load.__func__, wbdata.io.sha256_file

    def counted_load(cls, path, *args, **kwargs):
        counts["load"] += 1
        return load(cls, path, *args, **kwargs)

    def counted_sha256(path, *args, **kwargs):
        counts["sha256"] += 1
        return sha256_file(path, *args, **kwargs)

    monkeypatch.setattr(HumanMotion, "load", classmethod(counted_load))
    monkeypatch.setattr(wbdata.io, "sha256_file", counted_sha256)
    return counts


def _plan(ws: Workspace, monkeypatch) -> PlanningExecutor:
    planned: list[int] = []
    plan = retarget_stage._plan

    def counted_plan(*args, **kwargs):
        planned.append(1)
        return plan(*args, **kwargs)

    monkeypatch.setattr(retarget_stage, "_plan", counted_plan)
    executor = PlanningExecutor(planned)
    totals: list[int] = []
    assert list(retarget_workspace(ws, executor=executor, on_total=totals.append)) == []  # nothing settled
    assert totals == [len(executor.tasks)]
    monkeypatch.setattr(retarget_stage, "_plan", plan)
    return executor


def _identity(task: StageTask) -> tuple:
    return task.key, task.inputs, task.config, dict(task.input_sha256 or {}), task.tag["config_name"]


def test_planning_reads_no_segment_file_and_is_lazy(workspace, reads, monkeypatch):
    executor = _plan(workspace, monkeypatch)
    assert len(executor.tasks) == PICO_VARIANTS + 1
    assert reads == {"load": 0, "sha256": 0}
    assert executor.planned_when_taken == list(range(1, PICO_VARIANTS + 2))  # one planned per task taken
    # the recorded facts are the files' own: the sha256 the stage will check, the config their source chooses
    for task in executor.tasks:
        path = task.inputs["human"]
        assert task.input_sha256["human"] == wbdata.io.sha256_file(path)
        expected = "bvh_cmu_cgspeed" if "bvh" in HumanMotion.load(path).source["format"] else "smpl24_pico"
        assert task.tag["config_name"] == expected


def _drop_recorded_facts(ws: Workspace) -> None:
    """Make the catalog one written before segments had ``sha256`` / ``source_json`` (the columns removed)."""
    conn = sqlite3.connect(ws.root / "catalog.sqlite")
    with conn:
        conn.execute("ALTER TABLE segments DROP COLUMN sha256")
        conn.execute("ALTER TABLE segments DROP COLUMN source_json")
    conn.close()


def test_an_older_catalog_plans_the_same_tasks_reading_each_segment_once(workspace, reads, monkeypatch):
    before = [_identity(t) for t in _plan(workspace, monkeypatch).tasks]
    _drop_recorded_facts(workspace)
    with workspace.catalog() as catalog:  # opening it adds the columns back, empty
        rows = [s for c in catalog.captures() for s in catalog.segments(c.capture_id)]
    assert rows and all(s.sha256 is None and s.source is None for s in rows)
    reads.update(load=0, sha256=0)
    fallback = [_identity(t) for t in _plan(workspace, monkeypatch).tasks]
    assert fallback == before
    assert reads["load"] == len(before)
    reads.update(load=0, sha256=0)
    again = [_identity(t) for t in _plan(workspace, monkeypatch).tasks]  # what was read is in the catalog now
    assert again == before and reads == {"load": 0, "sha256": 0}


def test_a_segment_file_missing_is_reported_by_its_task_not_by_planning(tmp_path, monkeypatch):
    """Planning no longer opens the file: a segment deleted after ingest fails in its task, naming the file."""
    ws = Workspace.init(tmp_path / "ws")
    (report,) = ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), jobs=1)
    with ws.catalog() as catalog:
        (segment,) = catalog.segments(report.capture_id)
    Path(ws.resolve(segment.relpath)).unlink()
    (failed,) = retarget_workspace(ws, jobs=1)
    assert failed.status == "failed" and "segment-000.npz" in (failed.reason or "")
