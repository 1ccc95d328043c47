"""A Ray cluster that fails is one ``error:`` line naming its address, exit status 3, never a traceback: an address
where nothing listens (refused before Ray is asked), and a real head node (``ray start --head``) killed mid-run,
after which what finished stays recorded and a rerun resumes from it."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipelines.ingest import ingest_paths
from tests.pipelines.test_ray_executor import _free_ports, _node_ports, _start, _stop
from wbdata.capture.config import IngestConfig
from wbdata.errors import ClusterError
from wbdata.sample_data import sample_capture_path
from wbdata.workspace import Workspace

REPO = Path(__file__).resolve().parents[2]
WBDATA = [sys.executable, "-m", "wbdata.cli"]
CAPTURES = 6
#: The workspace's gcs_lost_after_s in the test (s): the run stops this long after the head is gone.
LOST_AFTER_S = 3


def _workspace(root: Path) -> Workspace:
    """CAPTURES PICO captures (the sample, each a few frames shorter) ingested locally, and a short GCS timeout."""
    lines = sample_capture_path().read_text().splitlines(keepends=True)
    paths = []
    for i in range(CAPTURES):
        paths.append(root / f"pico-{i}.txt")
        paths[-1].write_text("".join(lines[: len(lines) - 5 * (i + 1)]))
    ws = Workspace.init(root / "ws")
    assert {r.status for r in ingest_paths(ws, paths, IngestConfig.defaults(), jobs=1)} == {"accepted"}
    (ws.root / "executor.yaml").write_text(f"gcs_lost_after_s: {LOST_AFTER_S}\n")
    return ws


def _unused_port() -> int:
    (port,) = _free_ports(1)
    return port


def _retarget(ws: Workspace, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [*WBDATA, "retarget", "--ws", str(ws.root), "--json", *args],
        env=env or {**os.environ, "PYTHONPATH": str(REPO)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _retargets_recorded(ws: Workspace) -> int:
    with ws.catalog() as catalog:
        return len(catalog.artifacts("retarget"))


def test_an_address_where_nothing_listens_is_one_line_exit_3(tmp_path):
    ws = _workspace(tmp_path)
    address = f"127.0.0.1:{_unused_port()}"
    proc = _retarget(ws, "--ray-address", address)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == ClusterError.exit_code == 3, err
    (line,) = err.strip().splitlines()
    assert line.startswith(f"error: cannot reach the Ray cluster at {address}") and "ray start --head" in line
    assert out == "" and _retargets_recorded(ws) == 0


def test_a_head_node_killed_mid_run_is_one_line_exit_3_and_a_rerun_resumes(tmp_path):
    ws = _workspace(tmp_path)
    temp = Path(tempfile.mkdtemp(prefix="wblost-", dir="/tmp"))  # short: Ray's socket paths must fit AF_UNIX
    token = temp.parent / f"{temp.name}-token"
    token.write_text(secrets.token_hex(32))
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO),
        "RAY_AUTH_MODE": "token",
        "RAY_AUTH_TOKEN_PATH": str(token),
        "RAY_USAGE_STATS_ENABLED": "0",
    }
    ports = _free_ports(8)
    address = f"127.0.0.1:{ports[0]}"
    head = _start(
        ["--head", f"--port={ports[0]}", "--include-dashboard=false",
         f"--temp-dir={temp}", "--node-ip-address=127.0.0.1", *_node_ports(ports[1:8])],
        env,
        temp.parent / f"{temp.name}-head.log",
    )  # fmt: skip
    proc = None
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", ports[0])) == 0:
                    break
            time.sleep(0.2)
        proc = _retarget(ws, "--executor", "ray", "--ray-address", address, env=env)
        deadline = time.monotonic() + 120
        while _retargets_recorded(ws) == 0 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        os.killpg(head.pid, signal.SIGKILL)  # the head node (GCS, raylet, its workers) gone at once, mid-run
        killed = time.monotonic()
        out, err = proc.communicate(timeout=60)
        stopped_after_s = time.monotonic() - killed
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
        _stop(head)
        shutil.rmtree(temp, ignore_errors=True)
        for leftover in temp.parent.glob(f"{temp.name}-*"):
            leftover.unlink()
    assert proc.returncode == 3, (out, err)
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in err, err
    assert errors[0].startswith(f"error: lost the Ray cluster at {address} mid-run"), err
    assert stopped_after_s < 45, stopped_after_s  # before Ray's own 60 s timeout ends the driver without an error
    recorded = _retargets_recorded(ws)
    done = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert recorded >= 1 and len(done) == recorded and {d["status"] for d in done} == {"done"}
    # the rerun (here on local processes) keeps what finished and does the rest
    rerun = _retarget(ws, "--executor", "local", "--jobs", "1")
    out, err = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, err
    statuses = sorted(json.loads(line)["status"] for line in out.splitlines() if line.strip())
    assert statuses == sorted(["cached"] * recorded + ["done"] * (CAPTURES - recorded))
