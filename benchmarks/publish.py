"""Publish benchmark: frames/s of ``wbdata.dataset.publish`` (no video), where its time goes, and its peak memory.

Run: python benchmarks/publish.py [--frames 300] [--counts 10 1000] [--repo CHECKOUT ...]

Each case runs in a fresh subprocess: it builds 10 distinct synthetic episodes (tests/dataset/helpers.py: a G1 motion
with Dex3 hands, 56-D labels, gate parts) and publishes COUNT episodes cycling through them under new episode ids, so
one episode at a time reaches the writer, as when streaming from a workspace. Reported per case:
- frames/s of the whole publish (write, stats, metadata, hashing every file, card, fsync, rename), by wall time and
  by the process's CPU time (the CPU figure is the one to compare on a shared machine: load barely moves it);
- the CPU ms per episode of its parts: the statistics (``DatasetStats.add_episode``), the parquet appends (data and
  episodes files, ``RollingParquetWriter.append``), the Arrow columns (``DatasetSchema.columns`` + ``arrow_column``)
  and the rest (lineage, summary, metadata, card, hashing, fsync);
- peak RSS (``ru_maxrss``) before and after publishing, and its growth during the publish;
- the tracemalloc peak of Python allocations during a second publish (tracemalloc slows it; not timed).
Memory must not grow with the episode count: the 1000-episode case should peak like the 10-episode one.
``--repo`` runs the same cases on other checkouts (e.g. ``git archive <commit> | tar -x -C /tmp/base``), one after the
other on the same machine, for a before/after comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from timing import run_worker  # benchmarks/timing.py (this script's directory is on sys.path)

REPO = Path(__file__).resolve().parents[1]
PARTS = ("stats", "parquet", "columns")


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


def _timed_parts() -> dict[str, float]:
    """Wrap the publish's main parts with CPU timers (this benchmark process only); returns part -> seconds."""
    import wbdata.dataset.arrow as arrow
    import wbdata.dataset.columns as columns
    import wbdata.dataset.stats as stats
    import wbdata.dataset.writer as writer

    spent = dict.fromkeys(PARTS, 0.0)

    def timed(owner, name, part):
        fn = getattr(owner, name)

        def wrapper(*args, **kwargs):
            start = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[part] += time.process_time() - start

        setattr(owner, name, wrapper)

    timed(stats.DatasetStats, "add_episode", "stats")
    timed(arrow.RollingParquetWriter, "append", "parquet")
    timed(columns.DatasetSchema, "columns", "columns")
    timed(writer, "arrow_column", "columns")
    return spent


def worker(count: int, frames: int, repo: Path) -> dict:
    import dataclasses
    import tracemalloc

    sys.path.insert(0, str(repo))
    from tests.dataset.helpers import episode  # noqa: E402
    from wbdata.dataset.publishing import publish  # noqa: E402

    if not Path(sys.modules["wbdata"].__file__).is_relative_to(repo):
        raise SystemExit(f"wbdata was imported from {sys.modules['wbdata'].__file__}, not from {repo}")
    base = [episode(i, frames + 3 * i) for i in range(10)]
    spent = _timed_parts()

    def stream():
        for i in range(count):
            yield dataclasses.replace(base[i % len(base)], episode_id=f"bench/{i:06d}")

    with tempfile.TemporaryDirectory() as tmp:
        rss_before = _rss_mb()
        start, cpu_start = time.perf_counter(), time.process_time()
        version = publish("bench", "1.0.0", stream(), Path(tmp) / "reg")
        seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu_start
        parts = {k: v / count * 1e3 for k, v in spent.items()}
        rss_after = _rss_mb()
        tracemalloc.start()
        publish("bench", "1.0.1", stream(), Path(tmp) / "reg")
        _, traced_peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        data_bytes = sum(f["bytes"] for f in version.record["files"].values())
        return {
            "repo": str(repo),
            "episodes": count,
            "frames": version.record["frames"],
            "seconds": seconds,
            "cpu_seconds": cpu_seconds,
            "frames_per_s": version.record["frames"] / seconds,
            "frames_per_cpu_s": version.record["frames"] / cpu_seconds,
            "cpu_ms_per_episode": {**parts, "rest": cpu_seconds / count * 1e3 - sum(parts.values())},
            "rss_before_mb": rss_before,
            "rss_peak_mb": rss_after,
            "rss_growth_mb": rss_after - rss_before,
            "tracemalloc_peak_mb": traced_peak / 2**20,
            "dataset_mb": data_bytes / 2**20,
            "data_files": sum(k.startswith("data/") for k in version.record["files"]),
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frames per episode (at 50 fps)")
    parser.add_argument("--counts", type=int, nargs="+", default=[10, 1000])
    parser.add_argument(
        "--repo", type=Path, nargs="+", default=[REPO], help="checkouts whose wbdata to measure [this one]"
    )
    parser.add_argument("--json", type=Path, help="also write every figure to this file")
    parser.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.frames, args.repo[0].resolve())))
        return
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} CPUs")
    results = []
    for count in args.counts:
        for repo in args.repo:
            argv = ["--worker", str(count), "--frames", str(args.frames), "--repo", str(repo.resolve())]
            r = run_worker(__file__, argv, cwd=REPO)
            results.append(r)
            parts = ", ".join(f"{k} {v:.1f}" for k, v in r["cpu_ms_per_episode"].items())
            print(
                f"{r['episodes']:>5} episodes, {r['frames']:>7} frames ({r['dataset_mb']:.0f} MB, {r['data_files']} "
                f"data files), {repo}: {r['seconds']:6.2f} s, {r['frames_per_s']:>7.0f} frames/s wall, "
                f"{r['frames_per_cpu_s']:>7.0f} frames/CPU-s (CPU ms per episode: {parts}); peak RSS "
                f"{r['rss_peak_mb']:.0f} MB (+{r['rss_growth_mb']:.0f} MB while publishing), tracemalloc peak "
                f"{r['tracemalloc_peak_mb']:.1f} MB"
            )
    for repo in args.repo:
        mine = [r for r in results if r["repo"] == str(repo.resolve())]
        if len(mine) > 1:
            a, b = mine[0], mine[-1]
            print(
                f"memory, {b['episodes']} vs {a['episodes']} episodes ({repo}): RSS growth {b['rss_growth_mb']:.0f} "
                f"vs {a['rss_growth_mb']:.0f} MB, tracemalloc peak {b['tracemalloc_peak_mb']:.1f} vs "
                f"{a['tracemalloc_peak_mb']:.1f} MB"
            )
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
