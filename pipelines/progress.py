"""One progress bar per stage, fed by the driver with every outcome (wherever on the cluster the task ran).

The bar counts tasks and shows done / failed / cached and the frames/s of the frames processed (cached ones are
counted apart: they cost nothing). A pipeline function calls ``progress(outcome, frames)`` once per task, with
outcome ``done``, ``failed`` or ``cached``; :func:`frames_of` reads the frame count of a stage's summary.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from typing import Any, TextIO

OUTCOMES = ("done", "failed", "cached")


def frames_of(summary: dict[str, Any]) -> int:
    """Frames a stage summary describes: its ``frames``, or the sum over its ``segments`` (ingest)."""
    if isinstance(summary.get("frames"), int):
        return int(summary["frames"])
    return sum(int(s.get("frames", 0)) for s in summary.get("segments", []) or [])


class StageProgress:
    """A tqdm bar for one stage (stderr; off when stderr is not a terminal, as tqdm's ``disable=None``)."""

    def __init__(self, stage: str, *, unit: str = "task", file: TextIO | None = None, disable: bool | None = None):
        from tqdm import tqdm

        self.stage = stage
        self.counts: Counter[str] = Counter()
        self.frames = 0
        self._start = time.perf_counter()
        self.bar = tqdm(desc=stage, unit=unit, file=file or sys.stderr, disable=disable, leave=False)

    def __enter__(self) -> StageProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.close()

    def set_total(self, total: int) -> None:
        self.bar.reset(total=total)

    def __call__(self, outcome: str = "done", frames: int = 0) -> None:
        """One task finished with ``outcome`` (done | failed | cached) after processing ``frames`` frames."""
        self.counts[outcome] += 1
        if outcome == "done":
            self.frames += frames
        self.bar.set_postfix_str(self.postfix(), refresh=False)
        self.bar.update(1)

    def frames_per_second(self) -> float:
        return self.frames / max(time.perf_counter() - self._start, 1e-9)

    def postfix(self) -> str:
        names = [*OUTCOMES, *sorted(set(self.counts) - set(OUTCOMES))]
        counts = " ".join(f"{name} {self.counts[name]}" for name in names)
        return f"{counts}, {self.frames_per_second():,.0f} frames/s"

    def write(self, line: str, file: TextIO | None = None) -> None:
        """Print ``line`` above the bar."""
        self.bar.write(line, file=file or sys.stdout)
