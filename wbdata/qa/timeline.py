"""The two timelines of a QA recording: motion time (a duration, s) and frame index.

Rerun stores durations as int64 nanoseconds. ``rerun.TimeColumn(duration=<float array>)`` truncates
``seconds * 1e9`` (so 0.06 s becomes 59999999 ns); :func:`seconds_to_ns` rounds instead, so frame t of a
``fps`` motion lands exactly on ``round(t / fps * 1e9)`` ns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun as rr


def seconds_to_ns(times_s: np.ndarray) -> np.ndarray:
    """(N,) seconds -> (N,) int64 nanoseconds, rounded to the nearest."""
    return np.round(np.asarray(times_s, dtype=np.float64) * 1e9).astype(np.int64)


@dataclass(frozen=True, eq=False)
class TimeIndex:
    """Sample times of one motion on the recording's timelines.

    Attributes:
        timeline: name of the duration timeline; frame_timeline: name of the frame-index timeline.
        times_ns: (T,) int64 sample times, ns.
        frames: (T,) int64 frame indices.
    """

    timeline: str
    frame_timeline: str
    times_ns: np.ndarray
    frames: np.ndarray

    @classmethod
    def of_seconds(cls, timeline: str, frame_timeline: str, times_s: np.ndarray) -> TimeIndex:
        times = seconds_to_ns(times_s)
        return cls(timeline, frame_timeline, times, np.arange(len(times), dtype=np.int64))

    @classmethod
    def of_fps(cls, timeline: str, frame_timeline: str, num_frames: int, fps: float) -> TimeIndex:
        """Frame t at t / fps seconds."""
        return cls.of_seconds(timeline, frame_timeline, np.arange(num_frames) / float(fps))

    def __len__(self) -> int:
        return len(self.times_ns)

    def subset(self, rows: np.ndarray) -> TimeIndex:
        """The samples where the (T,) bool ``rows`` is True."""
        rows = np.asarray(rows, bool)
        return TimeIndex(self.timeline, self.frame_timeline, self.times_ns[rows], self.frames[rows])

    def columns(self) -> list[rr.TimeColumn]:
        """The index columns for ``send_columns``."""
        return [
            rr.TimeColumn(self.timeline, duration=self.times_ns.astype("timedelta64[ns]")),
            rr.TimeColumn(self.frame_timeline, sequence=self.frames),
        ]
