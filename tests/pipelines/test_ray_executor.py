"""The Ray executor on a real two-node Ray cluster started as processes (``ray start --head`` plus one worker node
on this machine, other ports, a temporary directory), not ``local_mode``: the stages' outputs are those of the local
executor; a worker killed mid-task is retried (or, out of retries, is a rejection naming the node); a driver
killed mid-run resumes from the cache."""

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
import threading
import time
from pathlib import Path

import pytest

from pipelines.executor import LocalExecutor
from pipelines.executor_config import executor_settings
from pipelines.ingest import ingest_paths
from pipelines.label import label_workspace
from pipelines.ray_executor import RayExecutor
from pipelines.retarget import retarget_workspace
from wbdata.capture.config import IngestConfig
from wbdata.sample_data import sample_capture_path
from wbdata.workspace import Workspace

REPO = Path(__file__).resolve().parents[2]
RAY = Path(sys.executable).with_name("ray")
#: Keys of the stage summaries / quality reports that are wall-clock measurements (they differ run to run).
TIMING_KEYS = {"solve_seconds", "frames_per_second"}
PROFILES = ["sonic", "amo"]


def _free_ports(count: int) -> list[int]:
    sockets = [socket.socket() for _ in range(count)]
    for s in sockets:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in sockets]
    for s in sockets:
        s.close()
    return ports


def _node_ports(ports: list[int]) -> list[str]:
    node, objects, agent, agent_grpc, metrics, runtime_env, lo = ports
    return [
        f"--node-manager-port={node}",
        f"--object-manager-port={objects}",
        f"--dashboard-agent-listen-port={agent}",
        f"--dashboard-agent-grpc-port={agent_grpc}",
        f"--metrics-export-port={metrics}",
        f"--runtime-env-agent-port={runtime_env}",
        f"--min-worker-port={lo}",
        f"--max-worker-port={lo + 40}",
    ]


def _start(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    """``ray start --block ...`` in its own process group (torn down as a group: only what this test started)."""
    with log.open("w") as out:
        return subprocess.Popen(
            [str(RAY), "start", "--block", "--num-cpus=1", "--disable-usage-stats", *args],
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )


def _stop(proc: subprocess.Popen) -> None:
    """SIGTERM to the node's process group, SIGKILL to what is left of it after a grace period."""
    for sig, grace_s in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 0.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + grace_s
        while time.monotonic() < deadline and _group_alive(proc.pid):
            time.sleep(0.1)
    proc.wait(timeout=10)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _wait_for_nodes(address: str, count: int, env: dict[str, str], timeout_s: float = 90.0) -> None:
    code = (
        "import ray, sys, time\n"
        f"ray.init(address={address!r}, logging_level='ERROR')\n"
        f"end = time.monotonic() + {timeout_s}\n"
        f"while sum(n['Alive'] for n in ray.nodes()) < {count} and time.monotonic() < end:\n"
        "    time.sleep(0.2)\n"
        f"sys.exit(0 if sum(n['Alive'] for n in ray.nodes()) >= {count} else 1)\n"
    )
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=timeout_s + 30)


@pytest.fixture(scope="session")
def ray_cluster():
    """The address of a head node and one worker node (1 CPU each), both on this machine."""
    temp = Path(tempfile.mkdtemp(prefix="wbray-", dir="/tmp"))  # short: Ray's socket paths must fit AF_UNIX
    # Ray's token authentication with a token of this cluster's own, for the nodes, this driver and the CLI runs
    # (not whatever ~/.ray/auth_token an earlier local Ray instance left on this machine).
    token = temp.parent / f"{temp.name}-token"
    token.write_text(secrets.token_hex(32))
    auth = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(token), "RAY_USAGE_STATS_ENABLED": "0"}
    saved = {k: os.environ.get(k) for k in auth}
    os.environ.update(auth)
    if "ray" in sys.modules:  # imported already: its config read the environment then (Ray refreshes it so too)
        from ray._raylet import Config

        Config.initialize("")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    ports = _free_ports(16)
    gcs, head_ports, worker_ports = ports[0], ports[1:8], ports[8:15]
    address = f"127.0.0.1:{gcs}"
    head = _start(
        ["--head", f"--port={gcs}", "--include-dashboard=false",
         f"--temp-dir={temp}", "--node-ip-address=127.0.0.1", *_node_ports(head_ports)],
        env,
        temp.parent / f"{temp.name}-head.log",
    )  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", gcs)) == 0:
                    break
            assert head.poll() is None, (temp.parent / f"{temp.name}-head.log").read_text()
            time.sleep(0.2)
        worker = _start(
            [f"--address={address}", "--node-ip-address=127.0.0.1", *_node_ports(worker_ports)],
            env,
            temp.parent / f"{temp.name}-worker.log",
        )
        _wait_for_nodes(address, 2, env)
        yield address
    finally:
        if worker is not None:
            _stop(worker)
        _stop(head)
        shutil.rmtree(temp, ignore_errors=True)
        for leftover in temp.parent.glob(f"{temp.name}-*"):
            leftover.unlink()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _ray(address: str, **overrides) -> RayExecutor:
    return RayExecutor(executor_settings(executor="ray", ray_address=address).model_copy(update=overrides))


def _pipeline(ws: Workspace, executor, captures: list[Path]) -> None:
    """ingest -> retarget -> label on ``executor``; every outcome must be a success."""
    assert {r.status for r in ingest_paths(ws, captures, IngestConfig.defaults(), executor=executor)} == {"accepted"}
    assert {r.status for r in retarget_workspace(ws, hand_model="dex3", executor=executor)} == {"done"}
    assert {r.status for r in label_workspace(ws, PROFILES, hand_model="dex3", executor=executor)} == {"labelled"}


def _artifacts(ws: Workspace) -> dict[str, bytes]:
    """Every artifact file by workspace-relative path; JSON files with their timing measurements removed."""
    out = {}
    for path in sorted(ws.artifacts_dir.rglob("*")):
        if path.is_file() and ".staging" not in path.parts:
            data = path.read_bytes()
            if path.suffix == ".json":
                data = json.dumps(_without_timing(json.loads(data)), sort_keys=True).encode()
            out[ws.relpath(path)] = data
    return out


def _without_timing(value):
    if isinstance(value, dict):
        return {k: _without_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_without_timing(v) for v in value]
    return value


@pytest.fixture(scope="module")
def local_reference(tmp_path_factory):
    """The sample through the local executor (one process): the artifacts every Ray run must reproduce."""
    ws = Workspace.init(tmp_path_factory.mktemp("local") / "ws")
    _pipeline(ws, LocalExecutor(1), [sample_capture_path()])
    return _artifacts(ws)


def test_ray_cluster_outputs_are_byte_identical_to_the_local_executor(ray_cluster, local_reference, tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    with _ray(ray_cluster) as executor:
        _pipeline(ws, executor, [sample_capture_path()])
    got = _artifacts(ws)
    assert sorted(got) == sorted(local_reference)
    assert {k for k in got if got[k] != local_reference[k]} == set()
    assert {p.name for p in ws.artifacts_dir.glob("ingest/*/*")} and not list(ws.staging_dir.iterdir())


def test_retarget_then_label_in_one_stream_on_the_cluster_is_byte_identical(ray_cluster, local_reference, tmp_path):
    """``label-uwbc --retarget``'s stream on Ray (each label task submitted once its retarget is recorded, the source
    waiting meanwhile): the artifacts of retarget then label on the local executor."""
    ws = Workspace.init(tmp_path / "ws")
    retargets: list = []
    with _ray(ray_cluster) as executor:
        ingested = ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), executor=executor)
        assert {r.status for r in ingested} == {"accepted"}
        stream = label_workspace(
            ws, PROFILES, hand_model="dex3", executor=executor, retarget=True, on_retarget=retargets.append
        )
        assert {r.status for r in stream} == {"labelled"}
    assert retargets and {r.status for r in retargets} == {"done"}
    got = _artifacts(ws)
    assert sorted(got) == sorted(local_reference)
    assert {k for k in got if got[k] != local_reference[k]} == set()


def _kill_first_attempt(task_dir_of, stage: str, found: dict) -> threading.Thread:
    """A thread that waits for the first attempt of a ``stage`` task to note its pid, freezes that worker, checks
    the artifact is not there yet (so it really dies mid-task), and kills it with SIGKILL."""

    def watch() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:  # (the attempts directory appears with the first attempt)
                notes = list(task_dir_of().glob(f"{stage}-*/*.json"))
            except OSError:
                notes = []
            for note in notes:
                try:
                    attempt = json.loads(note.read_text())
                    pid = attempt["pid"]
                except (OSError, ValueError, KeyError):
                    continue
                os.kill(pid, signal.SIGSTOP)
                found.update(attempt, key=note.parent.name.split("-", 1)[1])
                found["final_before_kill"] = any(task_dir_of().parent.parent.glob(f"{stage}/*/{found['key']}"))
                os.kill(pid, signal.SIGKILL)
                return
            time.sleep(0.005)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


def test_a_worker_killed_mid_task_is_retried_and_the_outputs_are_identical(ray_cluster, local_reference, tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    found: dict = {}
    watcher = _kill_first_attempt(lambda: ws.staging_dir / ".attempts", "retarget", found)
    with _ray(ray_cluster, max_retries=2) as executor:
        _pipeline(ws, executor, [sample_capture_path()])
    watcher.join(5)
    assert found.get("pid"), "the retarget task's worker was found"
    assert found["final_before_kill"] is False, "killed before its artifact existed: mid-task"
    with pytest.raises(ProcessLookupError):
        os.kill(found["pid"], 0)
    assert _artifacts(ws) == local_reference
    assert not list(ws.staging_dir.iterdir()), "no partial artifact or attempt note left behind"


def test_a_worker_killed_on_its_last_attempt_is_a_rejection_naming_the_node(ray_cluster, tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    found: dict = {}
    watcher = _kill_first_attempt(lambda: ws.staging_dir / ".attempts", "ingest", found)
    with _ray(ray_cluster, max_retries=0) as executor:
        (report,) = ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), executor=executor)
    watcher.join(5)
    assert found.get("pid") and found["final_before_kill"] is False
    assert report.status == "rejected"
    assert report.reason.startswith("worker died on 1 attempt(s)")
    assert f"node {found['node_ip']} (id {found['node_id'][:12]}, pid {found['pid']})" in report.reason
    with ws.catalog() as catalog:
        assert catalog.captures() == []
    assert not list(ws.artifacts_dir.glob("ingest/*/*")) and not list(ws.staging_dir.iterdir())


def _variants(sample: Path, out: Path, count: int) -> list[Path]:
    """``count`` distinct capture files with the sample's motion (the header's camera placeholder differs)."""
    text = sample.read_text()
    header, rest = text.split("\n", 1)
    paths = []
    for i in range(count):
        path = out / f"take_{i:02d}.txt"
        path.write_text(header.replace("no camera", f"no camera (take {i})") + "\n" + rest)
        paths.append(path)
    return paths


def test_a_driver_killed_mid_run_resumes_from_the_cache(ray_cluster, tmp_path):
    ws = Workspace.init(tmp_path / "ws")
    captures = _variants(sample_capture_path(), tmp_path, 8)
    assert {r.status for r in ingest_paths(ws, captures, IngestConfig.defaults(), jobs=1)} == {"accepted"}
    cmd = [str(Path(sys.executable).with_name("wbdata")), "retarget", "--ws", str(ws.root), "--json"]
    cmd += ["--executor", "ray", "--ray-address", ray_cluster]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    driver = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    first = json.loads(driver.stdout.readline())  # one segment recorded, the others in flight or queued
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    assert first["status"] == "done"
    rerun = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert rerun.returncode in (0, 1), rerun.stderr  # 1: a quality verdict, not a failure
    reports = [json.loads(line) for line in rerun.stdout.splitlines()]
    assert len(reports) == 8 and {r["status"] for r in reports} <= {"done", "cached"}
    by_key = {r["artifact_dir"]: r["status"] for r in reports}
    assert by_key[first["artifact_dir"]] == "cached", "the work done before the kill is not redone"
    assert "done" in by_key.values(), "the kill came mid-run: some segments were still to do"
    with ws.catalog() as catalog:
        assert sum(1 for c in catalog.captures() for _ in catalog.segments(c.capture_id)) == 8
    assert len(list(ws.artifacts_dir.glob("retarget/*/*"))) == 8 and not list(ws.staging_dir.iterdir())
