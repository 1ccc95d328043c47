"""Scale benchmark: N synthetic captures through ingest -> retarget -> label -> publish on each executor, and a
publish of many episodes (flat memory) with ``datasets diff`` between two such versions.

Run: python benchmarks/scale.py [--captures 16] [--executors local ray] [--workers 1 2] [--quick]

What it does:
- generates N varied PICO recordings (deterministic by ``--seed``): SMPL-24 subjects of 1.5-1.9 m (the bundled
  sample's skeleton, tools/make_sample_capture.py, scaled), 20-60 s of walking, turning, bending and reaching
  (gait from hip/knee/ankle rotations with flat feet, pelvis pitch + spine flexion + squat for bends, arms down,
  swinging or reaching forward, small seeded wobble on every joint), feet kept on the ground, written at 60 Hz by
  tools/human_to_pico.py (ingest resamples to 50 Hz);
- for every executor and worker count, in a fresh process and workspace: ingest, retarget, label-uwbc (gate on, as
  the command's default; the gate map is built once beforehand and copied in, like the user cache) and publish,
  each timed on its own; prints frames/s per stage and end to end, per core, peak RSS of the driver and of the
  largest worker (VmHWM of every descendant process, sampled), and the scaling efficiency from 1 to 2 workers;
- the streamed variants beside it: label+publish overlapped (``label-uwbc --publish``, pipelines/label_publish.py) on
  a copy of the same retargeted workspace, timed against label then publish; and retarget+label+publish in one stream
  (``label-uwbc --retarget --publish``) in a fresh process and workspace, timed against the three stages;
- the projection for 15K demonstrations (13.5M frames at 50 Hz) on 16 cores from the measured per-core rates: the
  stages one after the other, label+publish streamed, and retarget+label+publish streamed (each overlapped part the
  slower of its parallel work and the one publishing process), the stage that limits each, and by how much the
  limiting stage must speed up to reach 1,400 frames/s per core for all stages together;
- publish at scale (synthetic episodes, tests/dataset/helpers.py): ``--publish-counts`` episodes, RSS growth of each
  (must not grow with the count), and ``diff_versions`` between two versions of the largest count.

Timings share the machine with whatever else runs: the load average is printed beside them. Ray runs start a local
Ray instance of ``workers`` CPUs (its start-up is timed apart, not in the stages).

Figures (04:29-04:33 UTC 2026-12-22, commit 924b410, shared 2-core VM, load 1.0-1.3 during local x1; ``--captures 8
--executors local ray --workers 1 2``: 13,668 frames of synthetic PICO captures at 50 Hz):

  local x1 per core (frames/s): ingest 6,185, retarget 2,063, label 40,862, publish at scale (1,000 episodes)
  33,992-39,668; all stages together 1,428 frames/s per core with publish at its at-scale rate (1,388 with the
  8-episode publish of the pipeline run, whose fixed costs dominate) -> 15K demonstrations: ingest 2.3 min + max(
  retarget+label on 15 cores 7.6, publish 6.6) = 9.9 min with ``label-uwbc --retarget --publish``; retarget is 69 %
  of the core time. A run at 04:28 gave 1,406 per core; two runs at 04:27, when the whole VM was ~40 % slower (the
  capture generation, untouched code, took 8.5 s instead of 6.0-6.2 s), gave 986 and 1,050.
  Driver peak RSS 169 MB for 300 and 3,000 tasks on both executors; publish RSS growth 55 / 63 MB at 100 / 1,000
  episodes; ``datasets diff`` 0.06 s between two 1,000-episode versions. Scaling 1 -> 2 workers is not measurable
  on this VM (its two cores are shared with the driver and the OS).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from timing import run_worker  # benchmarks/timing.py (this script's directory is on sys.path)

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # tools/ (the sample skeleton, the PICO writer), tests/dataset/helpers.py

#: The paper's dataset: 15K demonstrations, about 13.5M frames at 50 Hz.
DEMOS = 15_000
DEMO_FRAMES = 13_500_000
CORES = 16
TARGET_PER_CORE = 1_400
STAGES = ("ingest", "retarget", "label", "publish")
WRITE_HZ = 60.0
SAMPLE_HEIGHT_M = 1.70


def _skeleton() -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    from tools import make_sample_capture as sample

    return sample.rest_positions(), sample.PARENTS, dict(sample.J)


def _ramp_window(t: np.ndarray, t0: float, t1: float, ramp_s: float = 0.6) -> np.ndarray:
    """0 outside [t0, t1], 1 inside, smooth (smoothstep) ramps of ``ramp_s`` at both ends."""
    up = np.clip((t - t0) / ramp_s, 0.0, 1.0)
    down = np.clip((t1 - t) / ramp_s, 0.0, 1.0)
    w = np.minimum(up, down)
    return w * w * (3.0 - 2.0 * w)


def synthetic_motion(seed: int, index: int, duration_range_s: tuple[float, float]) -> tuple[Any, dict[str, Any]]:
    """One synthetic SMPL-24 capture (positions (T, 24, 3) m, orientations (T, 24, 4) wxyz, times s) and its plan."""
    from wbdata.rotations import axis_angle_to_matrix, matrix_to_quat_wxyz

    rest, parents, joints = _skeleton()
    rng = np.random.default_rng([seed, index])
    height = float(rng.uniform(1.5, 1.9))
    scale = height / SAMPLE_HEIGHT_M
    duration = float(rng.uniform(*duration_range_s))
    t = np.arange(0.0, duration, 1.0 / WRITE_HZ)
    n = t.size
    plan, start = [], 0.0
    while start < duration:
        kind = str(rng.choice(["walk", "walk", "turn", "bend", "reach", "stand"]))
        length = float(rng.uniform(3.0, 8.0))
        plan.append(
            {"kind": kind, "t0": start, "t1": min(start + length, duration), "sign": float(rng.choice([-1, 1]))}
        )
        start += length
    env = {k: np.zeros(n) for k in ("walk", "turn", "bend", "reach_l", "reach_r")}
    turn_rate = np.zeros(n)
    for seg in plan:
        w = _ramp_window(t, seg["t0"], seg["t1"])
        if seg["kind"] == "turn":
            env["turn"] += w
            turn_rate += w * seg["sign"] * rng.uniform(np.pi / 2, np.pi) / max(seg["t1"] - seg["t0"] - 0.6, 1.0)
        elif seg["kind"] == "reach":
            side = rng.integers(0, 3)  # left, right, both
            env["reach_l"] += w * (side != 1)
            env["reach_r"] += w * (side != 0)
        elif seg["kind"] in env:
            env[seg["kind"]] += w
    speed = rng.uniform(0.8, 1.3)
    gait_hz = rng.uniform(0.8, 1.0)
    phase = 2 * np.pi * gait_hz * t
    gait = np.maximum(env["walk"], 0.5 * env["turn"])
    bend, squat = env["bend"], env["bend"] * rng.uniform(0.3, 1.0)
    rotvec = np.zeros((n, 24, 3))
    for j in range(24):  # postural sway / tracking wobble on every joint (3 seeded sines per axis)
        freq, ph = rng.uniform(0.2, 1.3, (3, 3)), rng.uniform(0, 2 * np.pi, (3, 3))
        rotvec[:, j] = 0.02 / 3 * np.sin(2 * np.pi * freq[None] * t[:, None, None] + ph[None]).sum(axis=1)
    swing = np.sin(phase)
    pitch = 0.6 * bend
    for side, s in (("Left", -1.0), ("Right", 1.0)):
        hip_y = s * 0.45 * gait * swing - 0.6 * bend - 0.5 * squat
        knee_y = 0.6 * gait * np.maximum(0.0, s * np.cos(phase)) + 1.0 * squat
        rotvec[:, joints[f"{side}_Hip"], 1] += hip_y
        rotvec[:, joints[f"{side}_Knee"], 1] += knee_y
        rotvec[:, joints[f"{side}_Ankle"], 1] += -(pitch + hip_y + knee_y)  # foot flat on the ground
        reach = env["reach_l" if side == "Left" else "reach_r"]
        rotvec[:, joints[f"{side}_Shoulder"], 0] += s * 1.25 * (1.0 - reach)  # arms down: left about -x, right +x
        rotvec[:, joints[f"{side}_Shoulder"], 2] += s * 1.4 * reach  # reaching forward
        rotvec[:, joints[f"{side}_Shoulder"], 1] += -s * 0.3 * env["walk"] * swing
        rotvec[:, joints[f"{side}_Elbow"], 2] += s * 0.35 * (1.0 - reach)
    for name in ("Spine1", "Spine2", "Spine3"):
        rotvec[:, joints[name], 1] += 0.25 * bend
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(turn_rate) / WRITE_HZ
    rotvec[:, 0] += np.stack([np.zeros(n), pitch, np.zeros(n)], axis=-1)
    local = axis_angle_to_matrix(rotvec)  # (T, 24, 3, 3)
    yaw = axis_angle_to_matrix(np.stack([np.zeros(n), np.zeros(n), heading], axis=-1))
    glob = np.empty_like(local)
    pos = np.empty((n, 24, 3))
    offsets = (rest - rest[np.maximum(parents, 0)]) * scale
    glob[:, 0] = yaw @ local[:, 0]
    xy = np.cumsum(speed * env["walk"][:, None] * np.stack([np.cos(heading), np.sin(heading)], -1), axis=0) / WRITE_HZ
    pos[:, 0] = np.concatenate([xy, np.full((n, 1), rest[0, 2] * scale)], axis=-1)
    for j in range(1, 24):
        p = parents[j]
        glob[:, j] = glob[:, p] @ local[:, j]
        pos[:, j] = pos[:, p] + np.einsum("tij,j->ti", glob[:, p], offsets[j])
    feet = [joints[k] for k in ("Left_Ankle", "Right_Ankle", "Left_Foot", "Right_Foot")]
    ground = rest[feet, 2].min() * scale
    pos[:, :, 2] -= (pos[:, feet, 2].min(axis=1) - ground)[:, None]  # the lowest foot point on the ground
    motion = SimpleNamespace(
        joint_pos_world_m=pos,
        joint_quat_world_wxyz=matrix_to_quat_wxyz(glob),
        timestamps_s=t,
        num_frames=n,
        fps=WRITE_HZ,
    )
    return motion, {"height_m": height, "duration_s": duration, "plan": [p["kind"] for p in plan]}


def write_captures(out: Path, count: int, seed: int, duration_range_s: tuple[float, float]) -> list[dict[str, Any]]:
    """``count`` PICO recordings under ``out``; returns their plans."""
    from tools.human_to_pico import write_pico

    infos = []
    for i in range(count):
        motion, info = synthetic_motion(seed, i, duration_range_s)
        path = write_pico(motion, out / f"synthetic_{i:05d}.txt", decimate=1, raw=True)
        infos.append({**info, "path": str(path)})
    return infos


class RssSampler:
    """Peak RSS (VmHWM: the kernel's own high-water mark, so short peaks between samples are not missed) of every
    descendant process of this one, read every ``period_s``, by pid."""

    def __init__(self, period_s: float = 0.5):
        self.period_s = period_s
        self.peaks: dict[int, tuple[float, str]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> RssSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _descendants(self) -> list[int]:
        """This process's descendants, from ``/proc/<pid>/task/<tid>/children`` (only our own tree is read)."""
        out, todo = [], [os.getpid()]
        while todo:
            pid = todo.pop()
            try:
                tasks = os.listdir(f"/proc/{pid}/task")
            except OSError:
                continue
            for tid in tasks:
                try:
                    kids = [int(k) for k in Path(f"/proc/{pid}/task/{tid}/children").read_text().split()]
                except OSError:
                    continue
                out.extend(kids)
                todo.extend(kids)
        return out

    def _run(self) -> None:
        while not self._stop.is_set():
            for pid in self._descendants():
                try:
                    status = Path(f"/proc/{pid}/status").read_text()
                    name = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode(errors="replace")
                except OSError:
                    continue
                hwm = next((ln.split()[1] for ln in status.splitlines() if ln.startswith("VmHWM:")), None)
                if hwm is not None:
                    mb = int(hwm) / 1024
                    if mb > self.peaks.get(pid, (0.0, ""))[0]:
                        self.peaks[pid] = (mb, name)
            self._stop.wait(self.period_s)

    def worker_peak_mb(self, ray_workers: bool) -> float:
        """The largest peak of a stage worker (a Ray ``ray::`` worker, else a python pool process), MB."""
        if ray_workers:
            workers = [mb for mb, name in self.peaks.values() if name.startswith("ray::")]
        else:
            workers = [mb for mb, name in self.peaks.values() if "python" in name.split("/")[-1]]
        return max(workers, default=0.0)


def _spin(seconds: float) -> float:
    """Burn ``seconds`` of this process's CPU time; returns it."""
    start = time.process_time()
    while time.process_time() - start < seconds:
        pass
    return time.process_time() - start


def effective_cores(processes: int, cpu_s: float = 1.0) -> float:
    """How many cores ``processes`` CPU-bound processes actually get now: their CPU seconds / the wall time (the
    machine's other load shows here: on an idle machine it equals ``processes`` up to the core count)."""
    import multiprocessing

    start = time.perf_counter()
    with multiprocessing.get_context("fork").Pool(processes) as pool:
        used = sum(pool.map(_spin, [cpu_s] * processes))
    return used / (time.perf_counter() - start)


def _count(reports: list[Any]) -> dict[str, int]:
    statuses: dict[str, int] = {}
    for r in reports:
        statuses[r.status] = statuses.get(r.status, 0) + 1
    return statuses


def _frames(reports: list[Any], stage: str) -> int:
    if stage == "label":
        return sum(s.get("frames", 0) for r in reports for s in r.segments)
    return sum(r.frames or 0 for r in reports)


def run_case(executor_kind: str, workers: int, capture_dir: Path, gate_cache: Path, tmp: Path) -> dict[str, Any]:
    """ingest -> retarget -> label -> publish of every capture in ``capture_dir`` on one executor (this process is
    the driver). Returns per-stage seconds, frames, statuses and peak RSS figures."""
    import wbdata.dataset.publishing  # noqa: F401 - the writer's imports before any clock starts (both publishes)
    from pipelines.executor_config import executor_settings, make_executor
    from pipelines.ingest import ingest_paths
    from pipelines.label import GATE_CACHE_SUBDIR, label_workspace
    from pipelines.label_publish import label_and_publish
    from pipelines.retarget import retarget_workspace
    from wbdata import api
    from wbdata.capture.config import IngestConfig
    from wbdata.dataset.workspace import plan_workspace_episodes
    from wbdata.uwbc.profiles import DEFAULT_PROFILES
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp / "ws")
    shutil.copytree(gate_cache, ws.root / GATE_CACHE_SUBDIR)
    out: dict[str, Any] = {"executor": executor_kind, "workers": workers, "stages": {}}
    executor = make_executor(executor_settings(ws.root, executor=executor_kind, environ={}), jobs=workers)
    with RssSampler() as rss, executor:
        start = time.perf_counter()
        if executor_kind == "ray":
            executor._connect()  # the Ray instance's start-up, timed apart from the stages
        out["startup_s"] = time.perf_counter() - start
        runs = {
            "ingest": lambda: ingest_paths(ws, [capture_dir], IngestConfig.defaults(), executor=executor),
            "retarget": lambda: retarget_workspace(ws, executor=executor),
            "label": lambda: label_workspace(ws, list(DEFAULT_PROFILES), gate=True, executor=executor),
        }
        for stage, run in runs.items():
            if stage == "label":  # the streamed variant labels a copy of the retargeted workspace (below)
                shutil.copytree(ws.root, tmp / "ws-streamed", symlinks=True)
            start = time.perf_counter()
            reports = list(run())
            seconds = time.perf_counter() - start
            out["stages"][stage] = {"seconds": seconds, "frames": _frames(reports, stage), "statuses": _count(reports)}
        start = time.perf_counter()
        sources, skipped = plan_workspace_episodes(ws)
        version = api.publish((s.load() for s in sources), name="scale", version="1.0.0", root=tmp / "registry")
        out["stages"]["publish"] = {
            "seconds": time.perf_counter() - start,
            "frames": version.record["frames"],
            "statuses": {"published": len(sources), "skipped": len(skipped)},
        }
        # label-uwbc --publish: the same label run with the version written as labels complete, in the driver
        streamed_ws = Workspace.open(tmp / "ws-streamed")
        reports = []
        start = time.perf_counter()
        streamed, skipped = label_and_publish(
            streamed_ws,
            list(DEFAULT_PROFILES),
            name="scale",
            version="1.0.0",
            root=tmp / "registry-streamed",
            gate=True,
            executor=executor,
            on_report=reports.append,
        )
        out["streamed"] = {
            "seconds": time.perf_counter() - start,
            "frames": streamed.record["frames"],
            "label_frames": _frames(reports, "label"),
            "statuses": {**_count(reports), "published": streamed.record["episodes"], "skipped": len(skipped)},
            "same_episodes_as_serial": streamed.record["episodes"] == version.record["episodes"]
            and streamed.record["frames"] == version.record["frames"],
        }
    out["driver_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ray_workers = executor_kind == "ray"
    out["worker_peak_rss_mb"] = rss.worker_peak_mb(ray_workers) if workers > 1 or ray_workers else None
    return out


def chained_case(executor_kind: str, workers: int, capture_dir: Path, gate_cache: Path, tmp: Path) -> dict[str, Any]:
    """label-uwbc --retarget --publish (retarget, label and publish in one stream) of every capture in
    ``capture_dir`` after ingest, on one executor, in a process of its own (no stage ran before in it, as for
    :func:`run_case`'s retarget). Returns its seconds (the stream alone), frames and statuses."""
    import wbdata.dataset.publishing  # noqa: F401 - the writer's imports before the clock starts, as in run_case
    from pipelines.executor_config import executor_settings, make_executor
    from pipelines.ingest import ingest_paths
    from pipelines.label import GATE_CACHE_SUBDIR
    from pipelines.label_publish import label_and_publish
    from wbdata.capture.config import IngestConfig
    from wbdata.uwbc.profiles import DEFAULT_PROFILES
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp / "ws")
    shutil.copytree(gate_cache, ws.root / GATE_CACHE_SUBDIR)
    executor = make_executor(executor_settings(ws.root, executor=executor_kind, environ={}), jobs=workers)
    with executor:
        if executor_kind == "ray":
            executor._connect()
        assert {r.status for r in ingest_paths(ws, [capture_dir], IngestConfig.defaults(), executor=executor)} == {
            "accepted"
        }
        reports: list[Any] = []
        retargets: list[Any] = []
        start = time.perf_counter()
        version, skipped = label_and_publish(
            ws,
            list(DEFAULT_PROFILES),
            name="scale",
            version="1.0.0",
            root=tmp / "registry",
            gate=True,
            executor=executor,
            on_report=reports.append,
            retarget=True,
            on_retarget=retargets.append,
        )
        seconds = time.perf_counter() - start
    return {
        "seconds": seconds,
        "frames": version.record["frames"],
        "retarget_frames": _frames(retargets, "retarget"),
        "statuses": {
            **_count(reports),
            "retargeted": _count(retargets),
            "published": version.record["episodes"],
            "skipped": len(skipped),
        },
    }


def _tiny_stage(inputs: dict[str, Path], config: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    return {"i": config["i"]}


def driver_memory_case(kind: str, count: int, tmp: Path) -> dict[str, Any]:
    """``count`` tiny tasks, generated lazily, through one executor: the driver's peak RSS must not grow with the
    count (bounded in flight, results streamed), and the per-task overhead of the executor."""
    from pipelines.executor_config import executor_settings, make_executor
    from pipelines.stage import Stage, StageTask

    stage = Stage("tiny", 1, _tiny_stage)

    def tasks():
        for i in range(count):
            config = {"i": i}
            key = stage.artifact_key([], config)
            yield StageTask(stage, key, {}, config, tmp / "a" / key[:2] / key, tmp / "staging", root=tmp)

    with make_executor(executor_settings(executor=kind, environ={}), jobs=2) as executor:
        if kind == "ray":
            executor._connect()
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        start = time.perf_counter()
        ok = sum(1 for r in executor.map(tasks()) if r.ok)
        seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"executor": kind, "tasks": count, "ok": ok, "seconds": seconds, "rss_before_mb": before, "rss_mb": after}


def publish_case(count: int, frames: int, changed: int, tmp: Path) -> dict[str, Any]:
    """Publish ``count`` synthetic episodes (10 distinct ones cycled under new ids: one in memory at a time), then a
    second version with ``changed`` of them replaced, and time ``diff_versions`` between the two."""
    import dataclasses

    from tests.dataset.helpers import episode
    from wbdata.dataset.diff import diff_versions
    from wbdata.dataset.publishing import publish

    base = [episode(i, frames + 3 * i) for i in range(10)]
    other = [episode(100 + i, frames + 3 * i) for i in range(10)]

    def stream(replace: int):
        for i in range(count):
            src = other if i < replace else base
            yield dataclasses.replace(src[i % len(src)], episode_id=f"bench/{i:06d}")

    def rss_mb() -> float:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    before = rss_mb()
    start = time.perf_counter()
    first = publish("scale", "1.0.0", stream(0), tmp / "reg")
    seconds = time.perf_counter() - start
    after = rss_mb()
    publish("scale", "1.0.1", stream(changed), tmp / "reg")
    start = time.perf_counter()
    diff = diff_versions("scale@1.0.0", "scale@1.0.1", tmp / "reg")
    diff_s = time.perf_counter() - start
    changed_found = len(diff.get("episodes", {}).get("changed", []))
    return {
        "episodes": count,
        "frames": first.record["frames"],
        "seconds": seconds,
        "rss_growth_mb": after - before,
        "rss_peak_mb": after,
        "diff_s": diff_s,
        "diff_changed_episodes": changed_found,
        "changed": changed,
    }


def publish_cases(counts: list[int], frames: int) -> list[dict[str, Any]]:
    """Run and print the publish-at-scale cases (each in a fresh process): time, peak RSS growth per episode count,
    and how much that growth changes per 1,000 more episodes (0 when memory is flat in the number of episodes)."""
    print(f"\npublish at scale ({frames} frames per episode, no video; load {_load()}):")
    cases = []
    for count in counts:
        changed = max(1, count // 100)
        c = _subprocess(["--publish-case", str(count), str(frames), str(changed)])
        cases.append(c)
        print(
            f"  {c['episodes']:>6} episodes, {c['frames']:>10,} frames: {c['seconds']:7.1f} s "
            f"({c['frames'] / c['seconds']:,.0f} frames/s), RSS growth {c['rss_growth_mb']:.0f} MB "
            f"(peak {c['rss_peak_mb']:.0f} MB); datasets diff vs a version with {c['changed']} episodes "
            f"changed: {c['diff_s']:.2f} s, {c['diff_changed_episodes']} changed found"
        )
    if len(cases) > 1:
        a, b = cases[0], cases[-1]
        slope = (b["rss_growth_mb"] - a["rss_growth_mb"]) / (b["episodes"] - a["episodes"]) * 1000
        print(
            f"  memory {b['episodes']} vs {a['episodes']} episodes: RSS growth {b['rss_growth_mb']:.0f} vs "
            f"{a['rss_growth_mb']:.0f} MB ({slope:+.1f} MB per 1,000 more episodes; growth by count: "
            + ", ".join(f"{c['episodes']} -> {c['rss_growth_mb']:.0f} MB" for c in cases)
            + f"); diff {b['diff_s']:.2f} vs {a['diff_s']:.2f} s; "
            f"15K-episode publish projected at {DEMO_FRAMES / (b['frames'] / b['seconds']) / 60:.1f} min on one core"
        )
    return cases


def _subprocess(args: list[str], env: dict[str, str] | None = None) -> dict[str, Any]:
    return run_worker(__file__, args, cwd=REPO, env=env)


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _cores(stage: str, workers: int) -> int:
    """Cores a stage used: the executor's workers, one for publish (it runs in the driver)."""
    return 1 if stage == "publish" else workers


def summarise(results: list[dict[str, Any]]) -> None:
    print(f"\n{'executor':<8} {'workers':>7} " + " ".join(f"{s + ' f/s':>14}" for s in STAGES) + f" {'end-to-end':>11}")
    for r in results:
        stages, w = r["stages"], r["workers"]
        r["rates"] = {s: v["frames"] / v["seconds"] for s, v in stages.items()}
        r["per_core"] = {s: r["rates"][s] / _cores(s, w) for s in stages}
        frames = stages["ingest"]["frames"]
        r["end_to_end"] = frames / sum(v["seconds"] for v in stages.values())
        r["end_to_end_per_core"] = frames / sum(v["seconds"] * _cores(s, w) for s, v in stages.items())
        rates = " ".join(f"{r['rates'][s]:>14,.0f}" for s in STAGES)
        print(f"{r['executor']:<8} {w:>7} {rates} {r['end_to_end']:>11,.0f}")
    print("\nper core (frames/s per core used: the workers, 1 for publish; end to end = frames / core-seconds):")
    for r in results:
        worker = f"{r['worker_peak_rss_mb']:.0f} MB" if r["worker_peak_rss_mb"] else "(in the driver)"
        print(
            f"  {r['executor']:<6} x{r['workers']}: "
            + ", ".join(f"{s} {v:,.0f}" for s, v in r["per_core"].items())
            + f"; end to end {r['end_to_end_per_core']:,.0f}"
            + f"  | peak RSS: driver {r['driver_peak_rss_mb']:.0f} MB, largest worker {worker}"
            + (f"; Ray start-up {r['startup_s']:.1f} s (not in the stages)" if r["executor"] == "ray" else "")
        )
    print("\nscaling efficiency 1 -> 2 workers (rate with 2 / rate with 1 / 2; publish is not distributed):")
    for kind in sorted({r["executor"] for r in results}):
        by = {r["workers"]: r for r in results if r["executor"] == kind}
        if 1 in by and 2 in by:
            par = [s for s in STAGES if s != "publish"]
            f1 = sum(by[1]["stages"][s]["seconds"] for s in par)
            f2 = sum(by[2]["stages"][s]["seconds"] for s in par)
            stages = ", ".join(f"{s} {by[2]['rates'][s] / by[1]['rates'][s] / 2:.0%}" for s in par)
            print(f"  {kind}: executor stages together {f1 / f2 / 2:.0%} ({stages})")
    print("\nlabel+publish streamed (label-uwbc --publish: the version written in the driver as labels complete) vs")
    print("label, then publish (both from the same retargeted workspace; streamed cores = workers + the driver):")
    for r in results:
        st, serial = r["streamed"], r["stages"]["label"]["seconds"] + r["stages"]["publish"]["seconds"]
        r["streamed_rate"] = st["frames"] / st["seconds"]
        print(
            f"  {r['executor']:<6} x{r['workers']}: streamed {st['seconds']:.1f} s ({r['streamed_rate']:,.0f} frames/s, "
            f"{r['streamed_rate'] / (r['workers'] + 1):,.0f} per core) vs serial {serial:.1f} s "
            f"(label {r['stages']['label']['seconds']:.1f} + publish {r['stages']['publish']['seconds']:.1f}): "
            f"{serial / st['seconds']:.2f}x; {st['statuses']}"
            + ("" if st["same_episodes_as_serial"] else "  MISMATCH: not the serial run's episodes/frames")
        )
    print("\nretarget+label+publish in one stream (label-uwbc --retarget --publish) vs retarget, label, then publish")
    print("(each in a fresh process from the same captures, the stream timed after its ingest; streamed cores =")
    print("workers + the driver; with 1 worker the local executor runs every task in the driver: nothing overlaps):")
    for r in results:
        ch = r["chained"]
        same = ch["frames"] == r["stages"]["publish"]["frames"]
        same = same and ch["statuses"]["published"] == r["stages"]["publish"]["statuses"]["published"]
        serial = sum(r["stages"][s]["seconds"] for s in ("retarget", "label", "publish"))
        rate = ch["frames"] / ch["seconds"]
        print(
            f"  {r['executor']:<6} x{r['workers']}: streamed {ch['seconds']:.1f} s ({rate:,.0f} frames/s, "
            f"{rate / (r['workers'] + 1):,.0f} per core) vs serial {serial:.1f} s: {serial / ch['seconds']:.2f}x; "
            f"{ch['statuses']}" + ("" if same else "  MISMATCH: not the serial run's episodes")
        )
    best = _projection_case(results)
    print(f"\nprojection from {best['executor']} x{best['workers']} (15K demos = {DEMO_FRAMES:,} frames at 50 Hz):")
    project(best["per_core"], best["end_to_end_per_core"])


def _projection_case(results: list[dict[str, Any]]) -> dict[str, Any]:
    """The run the projection scales: the best end-to-end per core among the 1-worker runs (no scaling loss)."""
    one = [r for r in results if r["workers"] == 1] or results
    return max(one, key=lambda r: r["end_to_end_per_core"])


def project(per_stage: dict[str, float], per_core: float, frames: int = DEMO_FRAMES, cores: int = CORES) -> dict:
    """Print (and return, minutes) the wall time of ``frames`` on ``cores`` from per-core stage rates (frames/s;
    publish: of its one process), linear in the cores, four ways: the stages one after the other (label-uwbc, then
    publish); label+publish streamed (label-uwbc --publish: label on cores - 1 workers while the driver writes, so
    that phase takes the slower of the two); retarget+label+publish streamed (label-uwbc --retarget --publish, the
    projection's answer: ingest on every core, then the slower of retarget+label on cores - 1 and publish). Says
    which stage limits each and whether the < 10 min target is met."""
    par = [s for s in STAGES if s != "publish"]
    on_all = {s: frames / (per_stage[s] * cores) / 60 for s in par}
    pub = frames / per_stage["publish"] / 60
    serial = sum(on_all.values()) + pub
    label_phase = {"label": frames / (per_stage["label"] * (cores - 1)) / 60, "publish": pub}
    label_limit = max(label_phase, key=lambda s: label_phase[s])
    streamed = on_all["ingest"] + on_all["retarget"] + label_phase[label_limit]
    chain = {"retarget+label": sum(frames / (per_stage[s] * (cores - 1)) for s in ("retarget", "label")) / 60}
    chain["publish"] = pub
    chain_limit = max(chain, key=lambda s: chain[s])
    chained = on_all["ingest"] + chain[chain_limit]
    budget = frames / (TARGET_PER_CORE * cores) / 60
    minutes = frames / (per_core * cores) / 60
    print(f"  all stages together: {per_core:,.0f} frames/s per core -> {minutes:,.1f} min of {cores} cores' time")
    print(
        "  per stage on "
        + f"{cores} cores: "
        + ", ".join(f"{s} {m:,.1f} min" for s, m in on_all.items())
        + f"; publish in one process {pub:,.1f} min"
    )

    def verdict(m: float) -> str:
        return f"{'MET' if m < budget else 'NOT met'} (target < {budget:.1f} min)"

    print(f"  serial (label-uwbc, then publish): {serial:,.1f} min {verdict(serial)}")
    steps = max([("ingest", on_all["ingest"]), ("retarget", on_all["retarget"]), (label_limit, label_phase[label_limit])],
                key=lambda x: x[1])  # fmt: skip
    print(
        f"  streamed (label-uwbc --publish): ingest {on_all['ingest']:,.1f} + retarget {on_all['retarget']:,.1f} + "
        f"label/publish overlapped {label_phase[label_limit]:,.1f} min (label on {cores - 1} cores "
        f"{label_phase['label']:,.1f}, publish {pub:,.1f}: {label_limit} limits it) = {streamed:,.1f} min "
        f"{verdict(streamed)}; the largest part: {steps[0]}"
    )
    print(
        f"  streamed from retarget on (label-uwbc --retarget --publish): ingest {on_all['ingest']:,.1f} + "
        f"max(retarget+label on {cores - 1} cores {chain['retarget+label']:,.1f}, publish {pub:,.1f}) = "
        f"{chained:,.1f} min {verdict(chained)}; {chain_limit} limits the stream"
    )
    limit = min(per_stage, key=lambda s: per_stage[s])
    share = {s: (1 / v) / (1 / per_core) for s, v in per_stage.items()}
    print("  core-time share per stage: " + ", ".join(f"{s} {share[s]:.0%}" for s in STAGES))
    verdict_core = "MET" if per_core >= TARGET_PER_CORE else "NOT met"
    print(f"  target {TARGET_PER_CORE:,} frames/s per core for all stages together: {verdict_core}")
    rest = sum(1 / v for s, v in per_stage.items() if s != limit)
    if per_core >= TARGET_PER_CORE:
        print(f"  slowest stage: {limit} ({per_stage[limit]:,.0f} frames/s per core, {share[limit]:.0%} of the time)")
    elif rest < 1 / TARGET_PER_CORE:
        need = 1 / (1 / TARGET_PER_CORE - rest)
        print(
            f"  limiting stage: {limit} ({per_stage[limit]:,.0f} frames/s per core, {share[limit]:.0%} of the time); "
            f"alone it must reach {need:,.0f} frames/s per core ({need / per_stage[limit]:.1f}x) for the target"
        )
    else:
        print(
            f"  limiting stage: {limit} ({per_stage[limit]:,.0f} frames/s per core); the other stages alone take "
            f"{rest * TARGET_PER_CORE:.1f}x the target's time budget, so every stage must speed up"
        )
    return {
        "serial_min": serial,
        "streamed_min": streamed,
        "chained_min": chained,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--captures", type=int, default=16, help="synthetic captures [default: 16]")
    parser.add_argument("--seed", type=int, default=12)
    parser.add_argument("--duration-s", type=float, nargs=2, default=(20.0, 60.0), metavar=("MIN", "MAX"))
    parser.add_argument("--executors", nargs="+", default=["local", "ray"], choices=["local", "ray"])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument(
        "--publish-counts", type=int, nargs="*", default=None, help="episodes per publish case [100 1000]; none: skip"
    )
    parser.add_argument("--publish-frames", type=int, default=900, help="frames per synthetic episode (18 s)")
    parser.add_argument("--json", type=Path, default=None, help="also write every measured figure to this file")
    parser.add_argument("--quick", action="store_true", help="4 captures of 20-25 s, publish 50 and 500 episodes")
    parser.add_argument(
        "--publish-only", action="store_true", help="only the publish-at-scale cases (no pipeline, no driver memory)"
    )
    parser.add_argument("--case", nargs=4, metavar=("EXECUTOR", "WORKERS", "CAPTURES", "GATE"), help=argparse.SUPPRESS)
    parser.add_argument("--chained-case", nargs=4, help=argparse.SUPPRESS)
    parser.add_argument("--publish-case", nargs=3, type=int, help=argparse.SUPPRESS)
    parser.add_argument("--memory-case", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument(
        "--task-counts", type=int, nargs="*", default=[300, 3000], help="tiny tasks per driver-memory case; none: skip"
    )
    args = parser.parse_args()
    if args.case:
        kind, workers, captures, gate = args.case
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(run_case(kind, int(workers), Path(captures), Path(gate), Path(tmp))))
        return
    if args.chained_case:
        kind, workers, captures, gate = args.chained_case
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(chained_case(kind, int(workers), Path(captures), Path(gate), Path(tmp))))
        return
    if args.memory_case:
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(driver_memory_case(args.memory_case[0], int(args.memory_case[1]), Path(tmp))))
        return
    if args.publish_case:
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(publish_case(*args.publish_case, Path(tmp))))
        return
    if args.quick:
        args.captures, args.duration_s = 4, (20.0, 25.0)
    if args.publish_counts is None:
        args.publish_counts = [50, 500] if args.quick else [100, 1000]
    if args.publish_only:
        cases = publish_cases(args.publish_counts, args.publish_frames)
        if args.json is not None:
            args.json.write_text(json.dumps({"load": _load(), "publish": cases}, indent=1))
        return
    print(f"machine: {os.cpu_count()} CPUs, load {_load()}; captures {args.captures}, seed {args.seed}")
    cores = ", ".join(f"{n} -> {effective_cores(n):.2f}" for n in sorted(set(args.workers)))
    print(f"effective cores CPU-bound processes get now (processes -> cores; scaling is bounded by this): {cores}")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        start = time.perf_counter()
        infos = write_captures(tmp / "captures", args.captures, args.seed, tuple(args.duration_s))
        heights = [i["height_m"] for i in infos]
        kinds = sorted({k for i in infos for k in i["plan"]})
        print(
            f"generated {len(infos)} captures in {time.perf_counter() - start:.1f} s: "
            f"{sum(i['duration_s'] for i in infos):.0f} s of motion, subjects {min(heights):.2f}-{max(heights):.2f} m, "
            f"{', '.join(kinds)}"
        )
        gate = tmp / "gate-cache"
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-c", "from wbdata.uwbc.gate_map import GateParams, load_or_build_gate_map; "
             f"load_or_build_gate_map(GateParams.defaults(), {str(gate)!r})"],
            check=True, cwd=REPO,
        )  # fmt: skip
        print(f"gate map built once in {time.perf_counter() - start:.1f} s (copied into each workspace)")
        results = []
        for kind in args.executors:
            for workers in args.workers:
                r = _subprocess(["--case", kind, str(workers), str(tmp / "captures"), str(gate)])
                r["chained"] = _subprocess(["--chained-case", kind, str(workers), str(tmp / "captures"), str(gate)])
                results.append(r)
                print(
                    f"  {kind} x{workers} (load {_load()}): "
                    + ", ".join(f"{s} {v['frames']} frames {v['seconds']:.1f} s {v['statuses']}" for s, v in r["stages"].items())
                )  # fmt: skip
        summarise(results)
    memory = []
    if args.task_counts:
        print(f"\ndriver memory vs number of tasks (tiny tasks generated lazily, 2 workers; load {_load()}):")
        for kind in args.executors:
            for count in args.task_counts:
                m = _subprocess(["--memory-case", kind, str(count)])
                memory.append(m)
                print(
                    f"  {kind:<5} {m['tasks']:>6} tasks ({m['ok']} ok): {m['seconds']:6.1f} s, "
                    f"{m['tasks'] / m['seconds']:,.0f} tasks/s; driver peak RSS {m['rss_before_mb']:.0f} MB before, "
                    f"{m['rss_mb']:.0f} MB after"
                )
    cases = publish_cases(args.publish_counts, args.publish_frames) if args.publish_counts else []
    if cases and results:
        big = max(cases, key=lambda c: c["episodes"])
        best = _projection_case(results)
        per_stage = {**best["per_core"], "publish": big["frames"] / big["seconds"]}
        print(
            f"\nprojection with publish at its at-scale rate ({big['episodes']} episodes: {per_stage['publish']:,.0f} "
            f"frames/s in one process), the other stages from {best['executor']} x{best['workers']}:"
        )
        project(per_stage, 1 / sum(1 / v for v in per_stage.values()))
    if args.json is not None:
        figures = {"load": _load(), "pipeline": results, "driver_memory": memory, "publish": cases}
        args.json.write_text(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
