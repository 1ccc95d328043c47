"""Exclusive, fail-fast process locks on a lock file: the workspace writer lock and the registry publisher lock.

Mechanism: ``flock(2)`` on the lock file (``WS/.lock``, ``ROOT/.lock``). The kernel releases a flock when the last
descriptor of its open file description closes, so a holder killed with SIGKILL releases it by itself; the one way
a lock outlives its holder is another process holding a copy of the descriptor. Three rules keep that from
happening or from mattering:

1. No child inherits a held lock: the descriptor is close-on-exec, and every ``os.fork`` child (process-pool workers
   included) closes the descriptors of held locks first thing (``os.register_at_fork``). Closing a copy does not
   release the parent's lock.
2. The holder writes a record (pid, process start time, host, command) into the lock file; the record is cleared on
   a normal release.
3. A stale lock is taken over: when the flock is busy but the recorded holder is gone (no such pid, a zombie, or the
   pid now belongs to a process with another start time) on this host, the holders are processes that inherited the
   descriptor (e.g. orphaned workers of an older wbdata). The lock file is unlinked and a fresh one locked; the
   orphans keep the old inode, which nobody locks any more. A busy lock without a record, or with a live holder, or
   a holder on another host, is never taken over.

Acquisition and takeover both run under a short guard (a flock of the lock file's directory, held for
microseconds), so the record always describes the current holder when another process reads it, and two processes
cannot both take over the same stale lock.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: How long to wait for the acquisition guard (held for microseconds by a live process) before calling it busy.
GUARD_TIMEOUT_S = 5.0


@dataclass
class _Held:
    key: str  # absolute lock file path
    pid: int  # the process that acquired it (a forked child must not release it)
    thread: int  # threading.get_ident() of the acquirer (reentrant use is per thread)
    depth: int = 1


_HELD: dict[int, _Held] = {}  # fd -> holder
_HELD_LOCK = threading.Lock()


def _close_held_in_child() -> None:
    """After ``os.fork`` in the child: drop every held lock descriptor (the parent keeps its lock)."""
    global _HELD_LOCK
    _HELD_LOCK = threading.Lock()  # another thread may have held it at the fork
    for fd in list(_HELD):
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD.clear()


os.register_at_fork(after_in_child=_close_held_in_child)


# ---- the holder record ------------------------------------------------------------------------------------
def process_start_ticks(pid: int) -> int | None:
    """Start time of ``pid`` in clock ticks since boot (/proc/PID/stat field 22); None where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return int(stat[stat.rindex(")") + 2 :].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _is_zombie(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat[stat.rindex(")") + 2 :].split()[0] == "Z"
    except (OSError, ValueError, IndexError):
        return False


def holder_record() -> dict[str, Any]:
    """The record this process writes into a lock it holds."""
    pid = os.getpid()
    return {
        "pid": pid,
        "start_ticks": process_start_ticks(pid),
        "host": socket.gethostname(),
        "argv": " ".join(sys.argv)[:200],
        "acquired_unix_s": time.time(),
    }


def holder_gone(record: dict[str, Any]) -> bool:
    """True when the recorded holder certainly no longer runs (this host only; anything unsure is 'alive')."""
    if record.get("host") != socket.gethostname():
        return False
    pid = record.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # exists, another user's
    if _is_zombie(pid):
        return True
    start = record.get("start_ticks")
    now = process_start_ticks(pid)
    return start is not None and now is not None and start != now  # the pid was reused


def _read_record(fd: int) -> dict[str, Any] | None:
    try:
        data = os.pread(fd, 4096, 0)
        record = json.loads(data.decode()) if data.strip() else None
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def _write_record(fd: int) -> None:
    data = json.dumps(holder_record()).encode()
    os.ftruncate(fd, 0)
    os.pwrite(fd, data, 0)


def describe_holder(record: dict[str, Any] | None) -> str:
    """' (pid N: command)' for a busy message, '' when the holder is unknown."""
    if not record or not isinstance(record.get("pid"), int):
        return ""
    argv = str(record.get("argv", "")).strip()
    return f" (pid {record['pid']}" + (f": {argv}" if argv else "") + ")"


# ---- acquisition ------------------------------------------------------------------------------------------
@contextmanager
def _guard(directory: Path) -> Iterator[None]:
    """Short exclusive section over acquisitions and takeovers of the locks in ``directory``."""
    fd = os.open(directory, os.O_RDONLY | os.O_CLOEXEC)
    try:
        deadline = time.monotonic() + GUARD_TIMEOUT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{directory}: lock guard busy for {GUARD_TIMEOUT_S} s") from None
                time.sleep(0.005)
            except OSError:  # a filesystem without flock on directories: go on unguarded
                break
        yield
    finally:
        os.close(fd)


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _acquire(path: Path, busy: Callable[[str], Exception]) -> int:
    """Lock ``path`` (fail fast) and write this process's record; take over a stale lock. Returns the fd."""
    for _ in range(4):
        try:
            guard = _guard(path.parent)
            guard.__enter__()
        except TimeoutError:
            raise busy("") from None
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                record = _read_record(fd)
                os.close(fd)
                if record is None or not holder_gone(record):
                    raise busy(describe_holder(record)) from None
                path.unlink(missing_ok=True)  # stale: inheritors of a dead holder keep the old inode
                continue
            if not _same_file(fd, path):  # replaced while we opened it (a takeover by a guard-less process)
                os.close(fd)
                continue
            _write_record(fd)
            return fd
        finally:
            guard.__exit__(None, None, None)
    raise busy("")


@contextmanager
def exclusive_lock(path: str | Path, busy: Callable[[str], Exception], *, reentrant: bool = False) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created if missing; its directory must exist) for the block.

    Args:
        busy: builds the exception raised when another process holds it; called with a holder description
            (``describe_holder``: ' (pid N: command)' or '').
        reentrant: a thread that already holds this lock (by path) may enter again without a new acquisition;
            otherwise a second acquisition, even in the same process, is busy.
    """
    key = str(Path(path).absolute())
    me = (os.getpid(), threading.get_ident())
    if reentrant:
        with _HELD_LOCK:
            mine = next((h for h in _HELD.values() if h.key == key and (h.pid, h.thread) == me), None)
            if mine is not None:
                mine.depth += 1
        if mine is not None:
            try:
                yield
            finally:
                mine.depth -= 1
            return
    fd = _acquire(Path(key), busy)
    with _HELD_LOCK:
        _HELD[fd] = _Held(key, *me)
    try:
        yield
    finally:
        with _HELD_LOCK:
            held = _HELD.pop(fd, None)
        if held is not None and held.pid == os.getpid():
            try:
                os.ftruncate(fd, 0)  # a released lock names no holder
            except OSError:
                pass
            os.close(fd)
