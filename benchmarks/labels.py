"""Labeller throughput: frames/s of ``label_motion`` without and with the coordination gate; the gate map's build
time, size and load time, for position voxels and pose-aware voxels. Prints figures; asserts nothing.

    python benchmarks/labels.py [--frames 100000] [--repeats 5] [--no-gate] [--orientation-bins 8]

Single process (one core's worth: set OMP/MKL/OPENBLAS_NUM_THREADS=1 to pin numpy's BLAS to one thread).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from wbdata.motion import RobotMotion
from wbdata.rotations import euler_to_matrix, matrix_to_quat_wxyz
from wbdata.uwbc.labels import label_motion
from wbdata.uwbc.profiles import load_profiles


def synthetic_motion(num_frames: int, fps: float = 50.0, seed: int = 0) -> RobotMotion:
    """A smooth whole-body motion (walking path, turning, tilting, joint sinusoids within the G1 limits)."""
    from wbdata.robot import g1

    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    limits = np.array([j.position_limits_rad for j in g1().actuated_joints])
    mid, half = limits.mean(axis=1), 0.3 * (limits[:, 1] - limits[:, 0]) / 2
    q = mid + half * np.sin(2 * np.pi * rng.uniform(0.1, 1.0, 29) * t[:, None] + rng.uniform(0, 6.3, 29))
    pos = np.stack([0.4 * t, 0.5 * np.sin(0.1 * t), 0.76 + 0.02 * np.sin(1.7 * t)], axis=1)
    rot = euler_to_matrix("ZYX", np.stack([0.3 * np.sin(0.05 * t), 0.05 * np.sin(t), 0.03 * np.cos(1.3 * t)], 1))
    return RobotMotion(pos, matrix_to_quat_wxyz(rot), q, fps)


def best_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def benchmark_gate(motion: RobotMotion, gate_map, params, repeats: int) -> dict[str, float]:
    """Time :func:`wbdata.uwbc.gate.compute_gate` on ``motion``; best of ``repeats``.

    Per-core figures need a single-threaded BLAS (``OPENBLAS_NUM_THREADS=1`` set before numpy is imported).
    """
    from wbdata.uwbc.gate import compute_gate

    best = best_seconds(lambda: compute_gate(motion, gate_map, params), repeats)
    return {"best_s": best, "frames_per_s": motion.num_frames / best}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-gate", action="store_true", help="Skip the gate figures.")
    parser.add_argument(
        "--orientation-bins",
        type=int,
        default=8,
        help="Also time a pose-aware map with this many orientation bins (1: skip).",
    )
    parser.add_argument("--pose-samples", type=int, default=3_200_000, help="num_samples of the pose-aware map.")
    args = parser.parse_args()

    profiles = load_profiles("sonic,amo,gear_wbc,homie")
    motion = synthetic_motion(args.frames)
    label_motion(motion, profiles)  # warm caches (schemas, robot model)
    print(
        f"frames per call: {args.frames}; profiles: {', '.join(p.name for p in profiles)}; "
        f"threads: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}"
    )
    for frames in (1_000, 10_000, args.frames):
        sub = motion if frames == args.frames else synthetic_motion(frames)
        seconds = best_seconds(lambda: label_motion(sub, profiles), args.repeats)
        print(
            f"labels without gate, {frames:>7} frames: {seconds * 1e3:8.2f} ms  -> {frames / seconds:12,.0f} frames/s"
        )
    if args.no_gate:
        return
    from wbdata.uwbc.gate_map import GateParams, build_gate_map, load_or_build_gate_map

    for label, params in (
        ("position voxels", GateParams.defaults()),
        (
            f"pose-aware, {args.orientation_bins} bins",
            GateParams.defaults().with_overrides(orientation_bins=args.orientation_bins, num_samples=args.pose_samples),
        ),
    ):
        if params.pose_aware and args.orientation_bins <= 1:
            continue
        start = time.perf_counter()
        build_gate_map(params)
        print(
            f"gate map ({label}; num_samples {params.num_samples}, voxel {params.voxel_size_m} m, "
            f"samples_per_voxel {params.samples_per_voxel}) build: {time.perf_counter() - start:.2f} s"
        )
        with tempfile.TemporaryDirectory() as cache:
            load_or_build_gate_map(params, cache)  # builds and writes
            start = time.perf_counter()
            gate_map = load_or_build_gate_map(params, cache)
            seconds = time.perf_counter() - start
            size = sum(f.stat().st_size for f in Path(cache).rglob("*.npz"))
        print(
            f"gate map load from cache: {seconds * 1e3:.1f} ms; file {size / 1e6:.1f} MB, arrays "
            f"{gate_map.nbytes() / 1e6:.1f} MB"
        )
        gate_only = benchmark_gate(motion, gate_map, params, repeats=max(1, args.repeats // 2))
        print(
            f"gate alone, {args.frames:>7} frames: {gate_only['best_s'] * 1e3:8.2f} ms  -> "
            f"{gate_only['frames_per_s']:12,.0f} frames/s"
        )
        seconds = best_seconds(
            lambda: label_motion(motion, profiles, gate_map=gate_map, gate_params=params), max(1, args.repeats // 2)
        )
        print(
            f"labels with gate, {args.frames:>7} frames: {seconds * 1e3:8.2f} ms  -> "
            f"{args.frames / seconds:12,.0f} frames/s"
        )


if __name__ == "__main__":
    main()
