"""The writer/publisher lock: never inherited by forked children, names its holder, a stale lock (holder gone,
descriptor kept by an orphan) is taken over, a live or unknown holder never is; init under the lock."""

import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from wbdata.dataset.errors import RegistryError
from wbdata.dataset.registry import publisher_lock
from wbdata.errors import WorkspaceError
from wbdata.workspace import Workspace
from wbdata.workspace.lock import holder_gone, holder_record, process_start_ticks

REPO = Path(__file__).resolve().parents[2]


def _fds_on(path: Path, pid: int | str = "self") -> list[str]:
    """Descriptors of process ``pid`` open on ``path`` (a /proc scan)."""
    out = []
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            if os.readlink(fd) == os.path.realpath(path):
                out.append(fd.name)
        except OSError:
            pass
    return out


def _python(script: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script)], cwd=REPO, stdout=subprocess.PIPE, text=True
    )


def test_forked_child_does_not_hold_the_lock(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    with ws.writer_lock():
        assert len(_fds_on(ws.lock_path)) == 1
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child reports its descriptors on the lock file
            os.write(w, json.dumps(_fds_on(ws.lock_path)).encode())
            os._exit(0)
        os.close(w)
        child_fds = json.loads(os.read(r, 4096))
        os.waitpid(pid, 0)
        os.close(r)
        assert child_fds == []
        with pytest.raises(WorkspaceError, match="in use"):  # the parent still holds it
            with Workspace(ws.root).writer_lock():
                pass


def test_holder_gone_known_answers(tmp_path):
    me = holder_record()
    assert me["pid"] == os.getpid() and me["start_ticks"] == process_start_ticks(os.getpid()) is not None
    assert not holder_gone(me)
    assert holder_gone({**me, "start_ticks": me["start_ticks"] + 1})  # same pid, another process: reused
    assert not holder_gone({**me, "host": socket.gethostname() + "-elsewhere", "start_ticks": 1})  # cannot tell
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    assert holder_gone({**me, "pid": int(done.stdout)})  # exited and reaped
    assert not holder_gone({"host": me["host"]})  # no pid: unknown, never 'gone'


def test_busy_lock_names_its_live_holder_and_is_not_taken_over(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    holder = _python(f"""
        import sys, time
        from wbdata.workspace import Workspace
        with Workspace({str(ws.root)!r}).writer_lock():
            print("held", flush=True)
            time.sleep(60)
        """)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(WorkspaceError, match=rf"in use by another wbdata process \(pid {holder.pid}"):
            with ws.writer_lock():
                pass
    finally:
        holder.kill()
        holder.wait()
    with ws.writer_lock():  # SIGKILL released it: no takeover needed
        assert json.loads(ws.lock_path.read_text())["pid"] == os.getpid()
    assert ws.lock_path.read_text() == ""  # a released lock names no holder


def test_stale_lock_kept_by_an_orphan_of_a_dead_holder_is_taken_over(tmp_path):
    """An older wbdata's orphaned worker keeps the lock's descriptor after its parent was killed."""
    ws = Workspace.init(tmp_path / "ws")
    legacy = _python(f"""
        import fcntl, json, os, sys, time
        from wbdata.workspace.lock import holder_record
        fd = os.open({str(ws.lock_path)!r}, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.pwrite(fd, json.dumps(holder_record()).encode(), 0)
        orphan = os.fork()  # a raw fork child that keeps the descriptor (as pool workers of old did)
        if orphan == 0:
            time.sleep(60)
            os._exit(0)
        print(orphan, flush=True)
        os._exit(0)  # the holder dies; the orphan keeps the flock
        """)
    orphan = int(legacy.stdout.readline())
    legacy.wait()
    try:
        assert _fds_on(ws.lock_path, orphan), "the orphan holds the old lock file"
        with ws.writer_lock():
            assert json.loads(ws.lock_path.read_text())["pid"] == os.getpid()
            with pytest.raises(WorkspaceError, match="in use"):  # and it is a real lock again
                with Workspace(ws.root).writer_lock():
                    pass
    finally:
        os.kill(orphan, signal.SIGKILL)


def test_busy_lock_without_a_holder_record_is_never_taken_over(tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    with open(ws.lock_path, "w") as fh:  # a holder that wrote nothing (e.g. another tool)
        fcntl.flock(fh, fcntl.LOCK_EX)
        with pytest.raises(WorkspaceError, match="in use by another wbdata process$"):
            with ws.writer_lock():
                pass


def test_init_of_a_directory_being_created_says_in_use(tmp_path):
    root = tmp_path / "new-ws"
    ws = Workspace(root)
    with ws.writer_lock():  # another creator holds the lock; init's files are half there
        (root / "artifacts").mkdir()
        (root / "catalog.sqlite").write_bytes(b"")
        thread_error = []
        t = threading.Thread(target=lambda: thread_error.append(_init_error(root)))
        t.start()
        t.join()
        assert "in use by another wbdata process" in thread_error[0]
    (root / "catalog.sqlite").unlink()
    assert Workspace.init(root).marker_path.is_file()  # an unfinished init is finished by the next one


def _init_error(root: Path) -> str:
    try:
        Workspace.init(root)
    except WorkspaceError as exc:
        return str(exc)
    return "no error"


def test_two_concurrent_ingests_into_a_new_workspace_never_say_non_empty(tmp_path):
    from wbdata.sample_data import sample_capture_path

    lines = sample_capture_path().read_text().splitlines(True)[:120]
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "clip.txt").write_text("".join(lines))
    cmd = [sys.executable, "-m", "wbdata.cli", "ingest", str(tmp_path / "in"), "--ws", str(tmp_path / "ws"), "-j", "1"]
    procs = [
        subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for _ in range(3)
    ]
    errors = [p.communicate()[1] for p in procs]
    for proc, err in zip(procs, errors):
        assert "non-empty" not in err
        assert proc.returncode == 0 or "in use by another wbdata process" in err, err
    assert any(p.returncode == 0 for p in procs)
    assert Workspace.open(tmp_path / "ws").catalog().captures()


def test_publisher_lock_is_reentrant_in_its_thread_only(tmp_path):
    root = tmp_path / "reg"
    with publisher_lock(root):
        with publisher_lock(root):  # publish() inside the command's lock
            pass
        errors = []

        def other():
            try:
                with publisher_lock(root):
                    pass
            except RegistryError as exc:
                errors.append(str(exc))

        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert errors and "in use by another publisher" in errors[0]
        assert json.loads((root / ".lock").read_text())["pid"] == os.getpid()  # still held after the inner exit


def test_second_publisher_fails_before_planning(tmp_path):
    """With the lock taken first, a locked registry is reported even for a --ws that is not a workspace."""
    root = tmp_path / "reg"
    holder = _python(f"""
        import time
        from wbdata.dataset.registry import publisher_lock
        with publisher_lock({str(root)!r}):
            print("held", flush=True)
            time.sleep(60)
        """)
    try:
        assert holder.stdout.readline().strip() == "held"
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "wbdata.cli",
                "publish",
                "--ws",
                str(tmp_path / "not-a-ws"),
                "--name",
                "g1",
                "--version",
                "1.0.0",
                "--root",
                str(root),
            ],
            cwd=REPO,
            capture_output=True,
            text=True,
        )
        assert done.returncode == 1
        assert "in use by another publisher" in done.stderr and f"pid {holder.pid}" in done.stderr, done.stderr
    finally:
        holder.kill()
        holder.wait()
