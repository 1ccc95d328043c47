"""Executors: run stage tasks and yield results as they complete.

An executor has one method, ``map(tasks) -> results`` in completion order (:class:`Executor`); it is a context
manager that releases what it started. ``LocalExecutor`` uses a process pool (``jobs`` > 1) or the current process
(``jobs`` == 1); ``pipelines/ray_executor.py`` runs the same ``run_task`` as Ray tasks over shared storage. Which one
a command uses comes from ``pipelines/executor_config.py``. Both keep a bounded number of tasks in flight and take
``tasks`` lazily, so memory does not grow with the number of tasks. A task source may yield :data:`NOTHING_READY`
while its next tasks depend on results still in flight (e.g. a label task once its retarget is recorded): the
executor then stops taking tasks until the next result has been handed back, and asks the source again.

Workers die with the process that started them: on Linux the kernel sends them SIGKILL when it exits
(``PR_SET_PDEATHSIG``), and a watchdog thread in each worker exits when its parent pid changes (the portable
fallback). Workers hold no lock: forked children close the descriptors of held locks (wbdata/workspace/lock.py),
so a parent killed with SIGKILL releases the workspace at once. Call ``map`` from the thread that consumes it (the
death signal is tied to the thread that forked the workers).
"""

from __future__ import annotations

import ctypes
import itertools
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Final, Protocol

from pipelines.stage import StageResult, StageTask, run_task


def default_jobs() -> int:
    """One worker per available core."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


#: prctl(2) option: signal this process when its parent exits (linux/prctl.h).
PR_SET_PDEATHSIG = 1
#: How often a worker's watchdog checks that its parent still runs (s).
WATCHDOG_PERIOD_S = 0.5


def set_parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent exits (Linux); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, period_s: float) -> None:
    while True:
        time.sleep(period_s)
        if os.getppid() != parent_pid:
            os._exit(1)


def die_with_parent(parent_pid: int, period_s: float = WATCHDOG_PERIOD_S) -> None:
    """Worker initializer: exit when ``parent_pid`` exits (death signal, then a watchdog thread as fallback)."""
    set_parent_death_signal()
    if os.getppid() != parent_pid:  # the parent died before the death signal was armed
        os._exit(1)
    threading.Thread(
        target=_watch_parent, args=(parent_pid, period_s), name="wbdata-parent-watchdog", daemon=True
    ).start()


def _mp_context() -> multiprocessing.context.BaseContext:
    """fork where available (workers are children of this process, start fast), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


class NothingReady:
    """The type of :data:`NOTHING_READY`."""

    def __repr__(self) -> str:
        return "NOTHING_READY"


#: Yielded by a task source that has no task ready now but will have after a result in flight comes back.
NOTHING_READY: Final = NothingReady()
#: What an executor's ``map`` takes: tasks, with :data:`NOTHING_READY` where the source must wait for a result.
TaskSource = Iterable[StageTask | NothingReady]


class SourceStalledError(RuntimeError):
    """A task source said nothing is ready while no task of it is in flight (it would wait forever)."""

    def __init__(self) -> None:
        super().__init__("the task source has nothing ready and no task in flight: it would wait forever")


class Executor(Protocol):
    """What the pipelines need of an executor."""

    def map(self, tasks: TaskSource) -> Iterator[StageResult]:
        """Yield one result per task, in completion order; a :data:`NOTHING_READY` from ``tasks`` waits for the
        next result to be handed back before ``tasks`` is asked again."""
        ...

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...


#: Tasks a LocalExecutor keeps submitted per worker process.
IN_FLIGHT_PER_WORKER = 2


class LocalExecutor:
    """Run tasks on this machine with ``jobs`` worker processes."""

    def __init__(self, jobs: int | None = None):
        self.jobs = max(1, jobs or default_jobs())

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def map(self, tasks: TaskSource) -> Iterator[StageResult]:
        """Yield one result per task, in completion order (``tasks`` consumed lazily, a bounded window ahead; a
        :data:`NOTHING_READY` stops taking tasks until a result has been handed back)."""
        source = iter(tasks)
        first = list(itertools.islice(source, 2))
        if self.jobs == 1 or (len(first) <= 1 and not any(isinstance(t, NothingReady) for t in first)):
            yield from _run_here(itertools.chain(first, source))
            return
        source = itertools.chain(first, source)
        with ProcessPoolExecutor(
            max_workers=self.jobs,
            mp_context=_mp_context(),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        ) as pool:
            pending: dict[Future[StageResult], StageTask] = {}
            broken: list[StageTask] = []
            window = self.jobs * IN_FLIGHT_PER_WORKER
            exhausted = False

            def fill() -> None:
                """Take tasks until the window is full, the source is exhausted or has nothing ready."""
                nonlocal exhausted
                while not exhausted and len(pending) + len(broken) < window:
                    task = next(source, None)
                    if task is None:
                        exhausted = True
                    elif isinstance(task, NothingReady):
                        return
                    else:
                        try:
                            pending[pool.submit(run_task, task)] = task
                        except BrokenProcessPool:  # a worker died: the pool takes no more tasks
                            broken.append(task)

            while True:
                fill()
                if not pending and not broken:
                    if exhausted:
                        return
                    raise SourceStalledError()
                if broken:
                    task = broken.pop()
                    fill()
                    yield _worker_failed(task, BrokenProcessPool("a worker process of the pool died"))
                    continue
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    task = pending.pop(future)
                    fill()
                    try:
                        result = future.result()
                    except Exception as exc:  # noqa: BLE001 - a worker that died (e.g. killed, out of memory)
                        result = _worker_failed(task, exc)
                    yield result


def _run_here(source: Iterator[StageTask | NothingReady]) -> Iterator[StageResult]:
    """Run each task in this process as the source gives it; the last result is handed back before the source is
    asked again, so a :data:`NOTHING_READY` twice in a row means the source waits on nothing."""
    waited = False
    for task in source:
        if isinstance(task, NothingReady):
            if waited:
                raise SourceStalledError()
            waited = True
            continue
        waited = False
        yield run_task(task)


def _worker_failed(task: StageTask, exc: BaseException) -> StageResult:
    msg = f"worker process failed ({type(exc).__name__}: {exc})"
    err = {"type": "WorkerError", "message": msg, "reason": msg, "frame": None, "field": None}
    return StageResult(task, False, {}, err)
