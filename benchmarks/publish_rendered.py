"""Publish with rendered camera views: what ``--render-cameras head,left_wrist,right_wrist`` costs, and that memory
stays flat in the number of episodes.

Run: python benchmarks/publish_rendered.py [--frames 60] [--counts 2 6] [--sizes 224x224 320x176]

Each case runs in a fresh subprocess (pin it to one core with ``taskset -c 0`` for per-core figures): COUNT distinct
synthetic episodes (tests/dataset/helpers.py, 50 fps, no recorded video) published three ways:
- without cameras (the data and metadata alone);
- with the three rig cameras rendered at SIZE (software GL here: the backend is printed), timing the calls of
  ``wbdata.api.render`` inside it (render + first encode) to split the publish into rendering and the rest (the
  dataset's re-encode of the views, data, metadata).
Reported: episode frames/s and camera frames/s, the share of rendering in the rendered publish, and the peak RSS
growth during the rendered publish (must not grow with COUNT: frames stream renderer -> file -> encoder).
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
CAMERAS = ("head", "left_wrist", "right_wrist")


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


def worker(count: int, frames: int, size: tuple[int, int]) -> dict:
    sys.path.insert(0, str(REPO))
    from tests.dataset.helpers import episode  # noqa: E402
    from wbdata import api  # noqa: E402
    from wbdata.dataset import rendered  # noqa: E402

    render_seconds = []
    inner = rendered.render_files

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            render_seconds.append(time.perf_counter() - start)

    rendered.render_files = timed

    def stream():
        return (episode(i, frames) for i in range(count))

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "reg"
        start = time.perf_counter()
        api.publish(stream(), name="plain", version="1.0.0", root=root)
        plain_s = time.perf_counter() - start

        first = api.render(episode(0, 2).motion, Path(tmp) / "warm", cameras=CAMERAS, size=size)  # GL + model once
        rss_before = _rss_mb()
        start = time.perf_counter()
        version = api.publish(
            stream(), name="views", version="1.0.0", root=root, render_cameras=CAMERAS, render_size=size
        )
        views_s = time.perf_counter() - start
        render_s = sum(render_seconds)
        total = version.record["frames"]
        return {
            "episodes": count,
            "frames": total,
            "size": f"{size[0]}x{size[1]}",
            "backend": first.backend,
            "plain_frames_per_s": total / plain_s,
            "render_frames_per_s": total / render_s,
            "views_frames_per_s": total / views_s,
            "views_camera_frames_per_s": total * len(CAMERAS) / views_s,
            "render_share": render_s / views_s,
            "rest_share": (views_s - render_s) / views_s,
            "rss_growth_mb": _rss_mb() - rss_before,
            "rss_peak_mb": _rss_mb(),
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per episode (at 50 fps)")
    parser.add_argument("--counts", type=int, nargs="+", default=[2, 6])
    parser.add_argument("--sizes", nargs="+", default=["224x224", "320x176"])
    parser.add_argument("--worker", nargs=2, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        width, height = (int(v) for v in args.worker[1].split("x"))
        print(json.dumps(worker(int(args.worker[0]), args.frames, (width, height))))
        return
    for size in args.sizes:
        results = []
        for count in args.counts:
            r = run_worker(__file__, ["--worker", str(count), size, "--frames", str(args.frames)], cwd=REPO)
            results.append(r)
            print(
                f"{r['size']}, {r['episodes']} episodes x {args.frames} frames, 3 cameras ({r['backend']}): publish "
                f"{r['views_frames_per_s']:.1f} frames/s ({r['views_camera_frames_per_s']:.1f} camera frames/s) vs "
                f"{r['plain_frames_per_s']:.0f} frames/s without cameras; rendering ({r['render_frames_per_s']:.1f}"
                f" frames/s) is {100 * r['render_share']:.0f}% of it, the rest (re-encode, data, metadata) "
                f"{100 * r['rest_share']:.0f}%; peak RSS {r['rss_peak_mb']:.0f} MB (+{r['rss_growth_mb']:.0f} MB "
                "while publishing with cameras)"
            )
        if len(results) > 1:
            a, b = results[0], results[-1]
            print(
                f"  memory, {b['episodes']} vs {a['episodes']} episodes: RSS growth {b['rss_growth_mb']:.0f} vs "
                f"{a['rss_growth_mb']:.0f} MB"
            )


if __name__ == "__main__":
    main()
