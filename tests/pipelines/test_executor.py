"""The process-pool executor: workers hold no lock and die with their parent, even when it is killed with SIGKILL."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from pipelines.executor import LocalExecutor, set_parent_death_signal
from pipelines.stage import Stage, StageTask
from wbdata.workspace import Workspace

REPO = Path(__file__).resolve().parents[2]


def report_lock_fds(inputs, config, out_dir):
    """A real stage: the worker's descriptors open on the workspace lock file, and its pid."""
    lock = os.path.realpath(config["lock"])
    fds = [fd for fd in os.listdir("/proc/self/fd") if _link(f"/proc/self/fd/{fd}") == lock]
    return {"lock_fds": fds, "pid": os.getpid()}


def _link(path):
    try:
        return os.readlink(path)
    except OSError:
        return None


def test_workers_do_not_hold_the_writer_lock(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    stage = Stage("probe", 1, report_lock_fds)
    tasks = []
    for i in range(4):
        config = {"lock": str(ws.lock_path), "i": i}
        key = stage.artifact_key([], config)
        tasks.append(StageTask(stage, key, {}, config, ws.artifact_dir("probe", key), ws.staging_dir))
    with ws.writer_lock():
        results = list(LocalExecutor(jobs=2).map(tasks))
    assert all(r.ok for r in results), [r.error for r in results]
    assert {r.summary["pid"] for r in results} - {os.getpid()}, "ran in worker processes"
    assert all(r.summary["lock_fds"] == [] for r in results)


def test_parent_death_signal_is_available_on_linux():
    if sys.platform.startswith("linux"):  # checked in a child, not to arm it on the test runner
        code = "from pipelines.executor import set_parent_death_signal as s; raise SystemExit(0 if s() else 1)"
        assert subprocess.run([sys.executable, "-c", code], cwd=REPO).returncode == 0
    else:
        assert set_parent_death_signal() is False


def test_workers_die_with_a_killed_parent_and_the_lock_is_free(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    script = textwrap.dedent(
        f"""
        import os, time
        from pipelines.executor import LocalExecutor
        from pipelines.stage import Stage, StageTask
        from tests.pipelines.test_executor import sleep_stage
        from wbdata.workspace import Workspace

        ws = Workspace({str(ws.root)!r})
        stage = Stage("sleep", 1, sleep_stage)
        tasks = [StageTask(stage, stage.artifact_key([], {{"i": i}}), {{}}, {{"i": i}},
                           ws.artifact_dir("sleep", str(i) * 4), ws.staging_dir) for i in range(4)]
        with ws.writer_lock():
            for result in LocalExecutor(jobs=2).map(tasks):
                pass
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, start_new_session=True)
    workers = _wait_for_children(proc.pid, 2)
    assert len(workers) == 2, "the pool started"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 3.0
    while (alive := [w for w in workers if _alive(w)]) and time.monotonic() < deadline:
        time.sleep(0.05)
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert alive == [], "workers outlived their parent"
    with ws.writer_lock():  # free at once: nobody inherited it
        pass


def sleep_stage(inputs, config, out_dir):
    time.sleep(60)
    return {}


def _children(pid):
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _wait_for_children(pid, count, timeout_s=30.0):
    deadline = time.monotonic() + timeout_s
    while len(kids := _children(pid)) < count and time.monotonic() < deadline:
        time.sleep(0.05)
    return kids


def _alive(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2 :].split()[0] != "Z"


def exit_on_three(inputs, config, out_dir):
    """A stage whose worker process dies (as if killed) on task 3."""
    if config["i"] == 3:
        os._exit(1)
    return {"i": config["i"]}


def test_a_dead_pool_worker_fails_tasks_as_data_and_every_task_gets_a_result(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    stage = Stage("exit", 1, exit_on_three)
    tasks = []
    for i in range(12):  # more than the pool keeps in flight: some are submitted after the pool broke
        config = {"i": i}
        key = stage.artifact_key([], config)
        tasks.append(StageTask(stage, key, {}, config, ws.artifact_dir("exit", key), ws.staging_dir))
    results = list(LocalExecutor(jobs=2).map(iter(tasks)))
    assert sorted(r.task.config["i"] for r in results) == list(range(12))
    failed = {r.task.config["i"]: r.error for r in results if not r.ok}
    assert 3 in failed and all(e["type"] == "WorkerError" for e in failed.values())
    assert all(r.summary == {"i": r.task.config["i"]} for r in results if r.ok)
