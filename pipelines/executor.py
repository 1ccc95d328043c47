"""Executors: run stage tasks and yield results as they complete.

``LocalExecutor`` uses a process pool (``jobs`` > 1) or the current process (``jobs`` == 1). A Ray executor can
implement the same ``map`` with ``ray.remote(run_task)`` over shared storage; stage functions do not change.

Workers die with the process that started them: on Linux the kernel sends them SIGKILL when it exits
(``PR_SET_PDEATHSIG``), and a watchdog thread in each worker exits when its parent pid changes (the portable
fallback). Workers hold no lock: forked children close the descriptors of held locks (wbdata/workspace/lock.py),
so a parent killed with SIGKILL releases the workspace at once. Call ``map`` from the thread that consumes it (the
death signal is tied to the thread that forked the workers).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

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


class LocalExecutor:
    """Run tasks on this machine with ``jobs`` worker processes."""

    def __init__(self, jobs: int | None = None):
        self.jobs = max(1, jobs or default_jobs())

    def map(self, tasks: Iterable[StageTask]) -> Iterator[StageResult]:
        """Yield one result per task, in completion order."""
        tasks = list(tasks)
        if self.jobs == 1 or len(tasks) <= 1:
            for task in tasks:
                yield run_task(task)
            return
        with ProcessPoolExecutor(
            max_workers=min(self.jobs, len(tasks)),
            mp_context=_mp_context(),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        ) as pool:
            futures = {pool.submit(run_task, task): task for task in tasks}
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 - a worker that died (e.g. killed, out of memory)
                    msg = f"worker process failed ({type(exc).__name__}: {exc})"
                    err = {"type": "WorkerError", "message": msg, "reason": msg, "frame": None, "field": None}
                    yield StageResult(futures[future], False, {}, err)
