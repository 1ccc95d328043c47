"""Stage tasks as Ray tasks: :func:`pipelines.stage.run_task`, unchanged, on a local Ray instance or a cluster.

Every node must see the workspace at the same path (a shared filesystem) and have wbdata installed: a task writes
its artifact into the workspace's staging directory and renames it into place (pipelines/stage.py), as in a local
worker process, so a retried or duplicated task can never leave a partial artifact. Workers never touch the
catalog: each result comes back to the driver, whose loop records it, so the SQLite catalog keeps one writer.

The driver keeps at most ``in_flight_per_cpu`` x the cluster's CPUs tasks submitted and streams results back with
``ray.wait`` as they complete (memory does not grow with the number of tasks); after a source's
:data:`pipelines.executor.NOTHING_READY` it is asked again once a result has been handed back. A worker process or
node that dies mid-task is re-run by Ray (``max_retries``); after the last retry the task's result is a
``WorkerError`` naming the node(s) and worker pid(s) it died on, which each attempt notes on the shared workspace
when it starts (Ray's error does not name the node). Stage errors are not retried (``retry_exceptions`` off):
``run_task`` returns them as data, and a bad input fails the same way every time.

The cluster itself failing is a :class:`wbdata.errors.ClusterError` naming the address (the CLI's one line, exit 3):
an address where nothing listens is refused before Ray is asked (Ray would retry for minutes), and a head (GCS) that
stops answering mid-run for ``gcs_lost_after_s`` (schemas/pipelines/executor.yaml) ends the run (Ray itself would
terminate the driver process after its own reconnect timeout, 60 s, with no error). What finished was recorded as it
came back, so a rerun resumes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import logging
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pipelines.executor import NothingReady, SourceStalledError, TaskSource, default_jobs
from pipelines.executor_config import ExecutorSettings, executor_settings
from pipelines.stage import StageResult, StageTask, run_task
from wbdata.errors import ClusterError
from wbdata.safefs import UnsafePathError, ensure_dir, safe_rmtree

#: Under a task's staging root: one directory per task in flight, one note per attempt (``<node ip>-<pid>.json``).
ATTEMPTS_DIR = ".attempts"
#: Environment variables the driver passes on to the workers (wbdata's own settings: models, caches, robots).
FORWARDED_ENV_PREFIX = "WBDATA_"
#: How often (s) the driver checks the head while it waits for results, and how long one connection try may take.
GCS_CHECK_PERIOD_S = 1.0
GCS_CONNECT_TIMEOUT_S = 1.0
#: What to do about a cluster error (the end of its one line).
CLUSTER_ADVICE = (
    "start the cluster (`ray start --head --port PORT` on the head node) or fix --ray-address / $WBDATA_RAY_ADDRESS, "
    "then run the command again: what finished is recorded and is not redone"
)


def host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a ``HOST:PORT`` address; None for what Ray resolves itself (``auto``, ``ray://...``)."""
    if "://" in address or ":" not in address:
        return None
    host, _, port = address.rpartition(":")
    try:
        return host.strip("[]") or "127.0.0.1", int(port)
    except ValueError:
        return None


def connect_problem(address: str, timeout_s: float = GCS_CONNECT_TIMEOUT_S) -> str | None:
    """Why nothing accepts a TCP connection at ``address`` (e.g. "connection refused"); None when something does
    (or the address is not ``HOST:PORT``)."""
    where = host_port(address)
    if where is None:
        return None
    try:
        with socket.create_connection(where, timeout=timeout_s):
            return None
    except OSError as exc:
        return exc.strerror or str(exc) or type(exc).__name__


class GcsWatch:
    """Notices a head (GCS) that stopped accepting connections: :meth:`check` raises ClusterError once it has not
    for ``lost_after_s`` (one try per ``period_s`` at most)."""

    def __init__(self, address: str, lost_after_s: float, period_s: float = GCS_CHECK_PERIOD_S):
        self.address = address
        self.lost_after_s = lost_after_s
        self.period_s = period_s
        self._last_try = -float("inf")
        self._down_since: float | None = None

    def check(self) -> None:
        now = time.monotonic()
        if now - self._last_try < self.period_s:
            return
        self._last_try = now
        problem = connect_problem(self.address)
        if problem is None:
            self._down_since = None
            return
        if self._down_since is None:
            self._down_since = now
        if now - self._down_since >= self.lost_after_s:
            raise ClusterError(
                f"lost the Ray cluster at {self.address} mid-run: its head (GCS) has not answered for "
                f"{now - self._down_since:.0f} s ({problem}); {CLUSTER_ADVICE}"
            )


def attempts_dir(task: StageTask) -> Path:
    """Where the attempts of ``task`` note their node and pid."""
    return task.staging_root / ATTEMPTS_DIR / f"{task.stage.name}-{task.key}"


def _root(task: StageTask) -> Path:
    return task.root if task.root is not None else task.staging_root.parent


def run_attempt(task: StageTask) -> StageResult:
    """The Ray task: note this attempt's node and pid beside the staging area, then ``run_task(task)``."""
    import ray

    with contextlib.suppress(OSError, UnsafePathError):
        where = attempts_dir(task)
        ensure_dir(where, _root(task))
        note = {
            "node_ip": ray.util.get_node_ip_address(),
            "node_id": ray.get_runtime_context().get_node_id(),
            "pid": os.getpid(),
            "started_unix_s": time.time(),
        }
        (where / f"{note['node_ip']}-{note['pid']}.json").write_text(json.dumps(note))
    return run_task(task)


def attempts_of(task: StageTask) -> list[dict[str, Any]]:
    """The attempts ``task`` noted so far (node_ip, node_id, pid, started_unix_s), oldest first."""
    notes = []
    with contextlib.suppress(OSError):
        for path in attempts_dir(task).glob("*.json"):
            with contextlib.suppress(OSError, ValueError):
                notes.append(json.loads(path.read_text()))
    return sorted(notes, key=lambda n: n.get("started_unix_s", 0.0))


def _discard_attempts(task: StageTask) -> None:
    """Remove the attempt notes of a finished task and the staging directories its dead attempts left."""
    root = _root(task)
    with contextlib.suppress(OSError, UnsafePathError):
        safe_rmtree(attempts_dir(task), root)
        with contextlib.suppress(OSError):
            attempts_dir(task).parent.rmdir()  # when no other task is in flight
        for leftover in task.staging_root.glob(f"{task.stage.name}-{task.key[:12]}-*"):
            safe_rmtree(leftover, root)


def worker_failure(task: StageTask, exc: BaseException, max_retries: int) -> StageResult:
    """The result of a task whose worker (or node) died on every attempt: a WorkerError naming where."""
    from ray.exceptions import NodeDiedError, OutOfMemoryError, WorkerCrashedError

    notes = attempts_of(task)
    where = ", ".join(f"node {n.get('node_ip')} (id {str(n.get('node_id'))[:12]}, pid {n.get('pid')})" for n in notes)
    detail = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, WorkerCrashedError | NodeDiedError | OutOfMemoryError):
        what = f"worker died on {len(notes)} attempt(s)" if notes else "worker died on every attempt"
    else:  # e.g. the task could not be deserialised on the worker (wbdata missing or another version there)
        what = f"Ray could not run the task ({len(notes)} attempt(s) started)"
    msg = f"{what} (Ray max_retries={max_retries}){': ' + where if where else ''}; {type(exc).__name__}: {detail}"
    err = {"type": "WorkerError", "message": msg, "reason": msg, "frame": None, "field": None, "attempts": notes}
    return StageResult(task, False, {}, err)


class RayExecutor:
    """Run stage tasks as Ray tasks with each stage's resources (``schemas/pipelines/executor.yaml``).

    Without ``settings.ray_address``, a local Ray instance with ``num_cpus`` CPUs (default: one per core) is started
    on first use; with one, the driver joins that cluster. :meth:`close` (or leaving a ``with`` block) shuts down
    the connection this executor opened (never one the caller opened itself).
    """

    def __init__(self, settings: ExecutorSettings | None = None, *, num_cpus: int | None = None):
        self.settings = settings or executor_settings(executor="ray")
        self.num_cpus = num_cpus
        self._opened = False
        self._lost = False

    def __enter__(self) -> RayExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _connect(self) -> None:
        import ray

        if ray.is_initialized():
            return
        env = {k: v for k, v in os.environ.items() if k.startswith(FORWARDED_ENV_PREFIX)}
        common: dict[str, Any] = {
            "logging_level": logging.WARNING,
            "log_to_driver": False,
            "runtime_env": {"env_vars": env} if env else None,
        }
        if self.settings.ray_address:
            address = self.settings.ray_address
            problem = connect_problem(address)
            if problem is not None:
                raise ClusterError(f"cannot reach the Ray cluster at {address} ({problem}); {CLUSTER_ADVICE}")
            try:
                ray.init(address=address, **common)
            except (ConnectionError, TimeoutError) as exc:
                detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise ClusterError(f"cannot join the Ray cluster at {address} ({detail}); {CLUSTER_ADVICE}") from None
        else:
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # a local instance reports nowhere
            ray.init(address="local", num_cpus=self.num_cpus or default_jobs(), include_dashboard=False, **common)
        self._opened = True

    def close(self) -> None:
        if self._opened:
            import ray

            self._opened = False
            if not self._lost:  # a driver whose head is gone has nothing to shut down (and Ray would wait on it)
                ray.shutdown()

    def max_in_flight(self) -> int:
        """Tasks kept submitted at once: ``in_flight_per_cpu`` x the cluster's CPUs."""
        import ray

        cpus = int(ray.cluster_resources().get("CPU", 1))
        return max(1, self.settings.in_flight_per_cpu * cpus)

    def map(self, tasks: TaskSource) -> Iterator[StageResult]:
        """Yield one result per task, in completion order (``tasks`` is consumed lazily, a bounded window ahead; a
        :data:`pipelines.executor.NOTHING_READY` stops taking tasks until a result has been handed back)."""
        source = iter(tasks)
        first = next(source, None)
        if first is None:  # nothing to run: no Ray instance started, no cluster joined
            return
        if isinstance(first, NothingReady):
            raise SourceStalledError()
        source = itertools.chain([first], source)
        import ray
        from ray.exceptions import RayError

        self._connect()
        remote = ray.remote(run_attempt)
        retries = self.settings.max_retries
        window = self.max_in_flight()
        pending: dict[Any, StageTask] = {}
        keys_in_flight: dict[str, int] = {}
        exhausted = False

        def fill() -> None:
            """Submit tasks until the window is full, the source is exhausted or has nothing ready."""
            nonlocal exhausted
            while not exhausted and len(pending) < window:
                task = next(source, None)
                if task is None:
                    exhausted = True
                    return
                if isinstance(task, NothingReady):
                    return
                options = self.settings.resources(task.stage.name).ray_options()
                ref = remote.options(
                    name=f"wbdata-{task.stage.name}", max_retries=retries, retry_exceptions=False, **options
                ).remote(dataclasses.replace(task, tag=None))  # the tag stays with the driver
                pending[ref] = task
                keys_in_flight[task.key] = keys_in_flight.get(task.key, 0) + 1

        watch = GcsWatch(
            self.settings.ray_address or ray.get_runtime_context().gcs_address, self.settings.gcs_lost_after_s
        )
        try:
            while True:
                fill()
                if not pending:
                    if exhausted:
                        return
                    raise SourceStalledError()
                watch.check()
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=watch.period_s)
                if not ready:
                    continue
                (ref,) = ready
                task = pending.pop(ref)
                try:
                    result = dataclasses.replace(ray.get(ref), task=task)
                except RayError as exc:
                    result = worker_failure(task, exc, retries)
                keys_in_flight[task.key] -= 1
                if not keys_in_flight[task.key]:
                    del keys_in_flight[task.key]
                    _discard_attempts(task)
                fill()
                yield result
        except ClusterError:
            self._lost = True
            raise
        finally:
            if not self._lost:
                for ref in pending:
                    with contextlib.suppress(Exception):
                        ray.cancel(ref)
