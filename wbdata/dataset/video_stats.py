"""Video statistics of a LeRobot v3.0 dataset, as lerobot 0.6.1 computes them.

Statistics (lerobot 0.6.1 ``compute_episode_stats`` for ``video`` features): per channel over the pixels of sampled
frames (``sample_indices``: ``estimate_num_samples(T)`` frames evenly spread; frames larger than 300 px downsampled
by striding to about 150 px), divided by 255 (so in [0, 1]), shape (3, 1, 1); ``count`` = the number of sampled
frames. We accumulate a 256-bin histogram of the uint8 values per channel, which gives min, max, mean, std and the
quantiles exactly (numpy's linear interpolation) in constant memory.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

# lerobot 0.6.1 datasets/compute_stats.py constants of its image/video statistics (estimate_num_samples,
# auto_downsample_height_width): kept equal to lerobot's so our stats are the ones lerobot would compute.
LEROBOT_MIN_SAMPLES = 100
LEROBOT_MAX_SAMPLES = 10_000
LEROBOT_SAMPLES_POWER = 0.75
LEROBOT_DOWNSAMPLE_TARGET_PX = 150
LEROBOT_DOWNSAMPLE_ABOVE_PX = 300


def estimate_num_samples(num_frames: int) -> int:
    """lerobot 0.6.1 ``estimate_num_samples``: frames sampled per episode for image statistics."""
    low = min(LEROBOT_MIN_SAMPLES, num_frames)
    return max(low, min(int(num_frames**LEROBOT_SAMPLES_POWER), LEROBOT_MAX_SAMPLES))


def sample_indices(num_frames: int) -> np.ndarray:
    """lerobot 0.6.1 ``sample_indices``: the sampled frame indices, evenly spread over the episode."""
    return np.unique(np.round(np.linspace(0, num_frames - 1, estimate_num_samples(num_frames))).astype(int))


def downsample(rgb: np.ndarray) -> np.ndarray:
    """lerobot 0.6.1 ``auto_downsample_height_width`` on an (H, W, 3) frame."""
    height, width = rgb.shape[:2]
    if max(width, height) < LEROBOT_DOWNSAMPLE_ABOVE_PX:
        return rgb
    factor = int(width / LEROBOT_DOWNSAMPLE_TARGET_PX) if width > height else int(height / LEROBOT_DOWNSAMPLE_TARGET_PX)
    return rgb[::factor, ::factor]


class ChannelHistogram:
    """Per-channel 256-bin histogram of uint8 RGB frames -> lerobot's video statistics (values / 255)."""

    def __init__(self) -> None:
        self.hist = np.zeros((3, 256), dtype=np.int64)
        self.frames = 0

    def add(self, rgb: np.ndarray) -> None:
        small = downsample(rgb)
        for c in range(3):
            self.hist[c] += np.bincount(small[..., c].ravel(), minlength=256)
        self.frames += 1

    def stats(self, quantiles: Sequence[float], quantile_keys: Sequence[str]) -> dict[str, np.ndarray]:
        """stat -> (3,) float64 in [0, 1] (``count`` -> (1,) int64 = sampled frames), as RunningStats folds them."""
        values = np.arange(256, dtype=np.float64)
        n = self.hist.sum(axis=1).astype(np.float64)
        mean = (self.hist * values).sum(axis=1) / n
        var = (self.hist * (values[None, :] - mean[:, None]) ** 2).sum(axis=1) / n
        nonzero = self.hist > 0
        out = {
            "min": nonzero.argmax(axis=1).astype(np.float64) / 255,
            "max": (255 - nonzero[:, ::-1].argmax(axis=1)).astype(np.float64) / 255,
            "mean": mean / 255,
            "std": np.sqrt(var) / 255,
            "count": np.array([self.frames], dtype=np.int64),
        }
        cum = np.cumsum(self.hist, axis=1)
        for q, key in zip(quantiles, quantile_keys):
            vals = np.empty(3)
            for c in range(3):
                pos = q * (n[c] - 1)  # numpy 'linear': sorted[floor] + frac * (sorted[ceil] - sorted[floor])
                lo, hi = int(np.floor(pos)), int(np.ceil(pos))
                v_lo = np.searchsorted(cum[c], lo, side="right")
                v_hi = np.searchsorted(cum[c], hi, side="right")
                vals[c] = v_lo + (pos - lo) * (v_hi - v_lo)
            out[key] = vals / 255
        return out


def image_stats_shape(stats: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """(3,) stats as lerobot stores image/video stats: (3, 1, 1); ``count`` stays (1,)."""
    return {k: v if k == "count" else np.asarray(v).reshape(-1, 1, 1) for k, v in stats.items()}
