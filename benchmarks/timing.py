"""Helpers shared by the benchmark scripts (run as ``python benchmarks/<name>.py``): timing, pinning, workers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def best_seconds(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``repeat`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def pin_to_one_core() -> str:
    """Pin this process to the lowest CPU it may run on, so a frames/s figure is per core; says where it ran."""
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError) as exc:  # pragma: no cover - non-Linux
        return f"not pinned ({exc})"


def run_worker(script: str | Path, args: list[str], *, cwd: Path, env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``script`` again in a fresh interpreter with ``args`` (so its peak RSS is its own) and return the JSON
    object its last stdout line prints; exit with its stderr's tail when it fails."""
    proc = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, cwd=cwd, env=env)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(args)} failed:\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])
