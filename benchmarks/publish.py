"""Publish benchmark: frames/s of ``wbdata.dataset.publish`` (no video) and its peak memory, 10 vs 1000 episodes.

Run: python benchmarks/publish.py [--frames 300] [--counts 10 1000]

Each case runs in a fresh subprocess: it builds 10 distinct synthetic episodes (tests/dataset/helpers.py: a G1 motion
with Dex3 hands, 56-D labels, gate parts) and publishes COUNT episodes cycling through them under new episode ids, so
one episode at a time reaches the writer, as when streaming from a workspace. Reported per case:
- frames/s of the whole publish (write, stats, metadata, hashing every file, card, fsync, rename);
- peak RSS (``ru_maxrss``) before and after publishing, and its growth during the publish;
- the tracemalloc peak of Python allocations during a second publish (tracemalloc slows it; not timed).
Memory must not grow with the episode count: the 1000-episode case should peak like the 10-episode one.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

from timing import run_worker  # benchmarks/timing.py (this script's directory is on sys.path)

REPO = Path(__file__).resolve().parents[1]


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


def worker(count: int, frames: int) -> dict:
    import dataclasses
    import tracemalloc

    sys.path.insert(0, str(REPO))
    from tests.dataset.helpers import episode  # noqa: E402
    from wbdata.dataset.publishing import publish  # noqa: E402

    base = [episode(i, frames + 3 * i) for i in range(10)]

    def stream():
        for i in range(count):
            yield dataclasses.replace(base[i % len(base)], episode_id=f"bench/{i:06d}")

    with tempfile.TemporaryDirectory() as tmp:
        rss_before = _rss_mb()
        start = time.perf_counter()
        version = publish("bench", "1.0.0", stream(), Path(tmp) / "reg")
        seconds = time.perf_counter() - start
        rss_after = _rss_mb()
        tracemalloc.start()
        publish("bench", "1.0.1", stream(), Path(tmp) / "reg")
        _, traced_peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        data_bytes = sum(f["bytes"] for f in version.record["files"].values())
        return {
            "episodes": count,
            "frames": version.record["frames"],
            "seconds": seconds,
            "frames_per_s": version.record["frames"] / seconds,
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
    parser.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.frames)))
        return
    results = []
    for count in args.counts:
        r = run_worker(__file__, ["--worker", str(count), "--frames", str(args.frames)], cwd=REPO)
        results.append(r)
        print(
            f"{r['episodes']:>5} episodes, {r['frames']:>7} frames ({r['dataset_mb']:.0f} MB, {r['data_files']} data "
            f"files): {r['seconds']:6.2f} s, {r['frames_per_s']:>8.0f} frames/s; peak RSS {r['rss_peak_mb']:.0f} MB "
            f"(+{r['rss_growth_mb']:.0f} MB while publishing), tracemalloc peak {r['tracemalloc_peak_mb']:.1f} MB"
        )
    if len(results) > 1:
        a, b = results[0], results[-1]
        print(
            f"memory, {b['episodes']} vs {a['episodes']} episodes: RSS growth {b['rss_growth_mb']:.0f} vs "
            f"{a['rss_growth_mb']:.0f} MB, tracemalloc peak {b['tracemalloc_peak_mb']:.1f} vs "
            f"{a['tracemalloc_peak_mb']:.1f} MB"
        )


if __name__ == "__main__":
    main()
