"""Data loader benchmark: samples/s of model/data's BatchStream (0 and 2 workers) and its peak memory.

Run: python benchmarks/data_loader.py [--episodes 200] [--frames 500] [--horizon 96] [--batch 32] [--batches 100]
     python benchmarks/data_loader.py --dataset NAME@X.Y.Z --root DIR     (an existing published version)

Without --dataset it publishes a synthetic version first (tests/dataset/helpers.py episodes: a G1 motion with Dex3
hands, 56-D labels; 10 distinct episodes cycled under new ids, as benchmarks/publish.py does) into a temporary
registry. Each worker count is measured in a fresh subprocess, so its peak RSS is the loader's alone:
- ``open``: open_pinned(..., verify=True) (every file hashed, as before a training run);
- ``samples/s``: shuffled batches of the batch contract (normalised, profile amo; BatchStream's default order,
  frames shuffled within groups of 16 episodes; ``--uniform`` for a uniform permutation), after 5 warm-up batches;
- peak RSS (``ru_maxrss``) of the main process after loading, and of the largest worker; the main process's
  growth of RssAnon / RssFile from before opening the version (the memory-mapped parquet pages it touched are
  RssFile, page cache); compare with
  the size of the data files: the loader reads per episode row group and caches a few episodes, never the whole
  dataset.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _rss_mb(who: int = resource.RUSAGE_SELF) -> float:
    return resource.getrusage(who).ru_maxrss / 1024  # Linux: KiB


def _rss_parts_mb() -> dict[str, float]:
    """Current RssAnon / RssFile of this process (Linux /proc; memory-mapped parquet pages count as RssFile:
    page cache the kernel can drop, not memory the loader holds)."""
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in ("RssAnon", "RssFile"):
                out[key] = int(value.split()[0]) / 1024
    except OSError:
        pass
    return out


def publish_synthetic(root: Path, episodes: int, frames: int) -> str:
    sys.path.insert(0, str(REPO))
    from tests.dataset.helpers import episode  # noqa: E402
    from wbdata.dataset.publishing import publish  # noqa: E402

    base = [episode(i, frames + 3 * i) for i in range(10)]

    def stream():
        for i in range(episodes):
            yield dataclasses.replace(base[i % len(base)], episode_id=f"bench/{i:06d}", task=f"task {i % 7}")

    version = publish("loader_bench", "1.0.0", stream(), root, parent=None)
    return str(version.ref)


def measure(
    ref: str, root: str, workers: int, horizon: int, batch: int, batches: int, profile: str, uniform: bool
) -> dict:
    sys.path.insert(0, str(REPO))
    from model.data import BatchStream, WamDataset, open_pinned  # noqa: E402

    rss_start = _rss_mb()
    parts_start = _rss_parts_mb()
    start = time.perf_counter()
    source = open_pinned(ref, root, verify=True)
    open_s = time.perf_counter() - start
    ds = WamDataset(source, profile, horizon)
    kwargs = {"episodes_per_group": None} if uniform else {}
    stream = BatchStream(ds, batch, seed=0, num_workers=workers, **kwargs)
    it = iter(stream)
    for _ in range(5):
        next(it)
    start = time.perf_counter()
    for _ in range(batches):
        next(it)
    seconds = time.perf_counter() - start
    del it
    data_mb = sum(Path(e["data_file"]).stat().st_size for e in {e["data_file"]: e for e in source.episodes}.values())
    return {
        "workers": workers,
        "samples": len(ds),
        "episodes": len(source.episodes),
        "open_verify_s": open_s,
        "samples_per_s": batches * batch / seconds,
        "rss_start_mb": rss_start,
        "rss_peak_mb": _rss_mb(),
        **{f"{k}_growth_mb": v - parts_start.get(k, 0.0) for k, v in _rss_parts_mb().items()},
        "worker_rss_peak_mb": _rss_mb(resource.RUSAGE_CHILDREN) if workers else 0.0,
        "data_files_mb": data_mb / 2**20,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", help="NAME@X.Y.Z of an existing published version (with --root)")
    parser.add_argument("--root", help="registry root of --dataset")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--horizon", type=int, default=96)
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--batches", type=int, default=100)
    parser.add_argument("--profile", default="amo")
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 2])
    parser.add_argument("--uniform", action="store_true", help="a uniform permutation of all frames")
    parser.add_argument("--_measure", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._measure is not None:
        out = measure(
            args.dataset, args.root, args._measure, args.horizon, args.batch, args.batches, args.profile, args.uniform
        )
        print(json.dumps(out))
        return
    with tempfile.TemporaryDirectory() as tmp:
        ref, root = args.dataset, args.root
        if ref is None:
            root = str(Path(tmp) / "reg")
            start = time.perf_counter()
            ref = publish_synthetic(Path(root), args.episodes, args.frames)
            print(f"published {ref}: {args.episodes} episodes in {time.perf_counter() - start:.1f} s")
        for workers in args.workers:
            cmd = [sys.executable, __file__, "--dataset", ref, "--root", root, "--_measure", str(workers)]
            cmd += ["--horizon", str(args.horizon), "--batch", str(args.batch), "--batches", str(args.batches)]
            cmd += ["--profile", args.profile] + (["--uniform"] if args.uniform else [])
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                sys.exit(f"measuring {workers} workers failed:\n{proc.stderr[-3000:]}")
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            print(
                f"workers={r['workers']}  {r['samples']} samples / {r['episodes']} episodes  H={args.horizon}  "
                f"batch={args.batch}  {r['samples_per_s']:,.0f} samples/s  open+verify {r['open_verify_s']:.2f} s  "
                f"peak RSS {r['rss_peak_mb']:.0f} MB (start {r['rss_start_mb']:.0f} MB, worker "
                f"{r['worker_rss_peak_mb']:.0f} MB; growth: anon {r.get('RssAnon_growth_mb', 0):.0f} MB, mapped files "
                f"{r.get('RssFile_growth_mb', 0):.0f} MB)  data files {r['data_files_mb']:.1f} MB"
            )


if __name__ == "__main__":
    main()
