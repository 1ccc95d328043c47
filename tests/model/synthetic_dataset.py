"""A small map-style dataset of batch-contract samples built from tests/model/batches.py, for trainer tests that do
not need a published version (model/data's loader reads real ones)."""

from __future__ import annotations

from typing import Any

import numpy as np
from torch.utils.data import Dataset

from model.config import WamConfig
from tests.model.batches import make_batch

TENSOR_KEYS = ("state", "manipulation", "manipulation_mask", "uwbc", "uwbc_mask", "is_pad", "gate",
               "episode_index", "frame_index")  # fmt: skip


class SyntheticSamples(Dataset):
    """``size`` fixed samples (numpy arrays, one sample per item) for ``config``'s horizon, from one seed. Like
    model.data.loader.WamDataset it has ``episode_starts`` (every sample its own episode) and ``cache_episodes``,
    which BatchStream's grouped shuffle reads."""

    def __init__(self, config: WamConfig, size: int = 8, seed: int = 0):
        self.episode_starts = np.arange(size + 1, dtype=np.int64)
        self.cache_episodes = 0
        batch = make_batch(config, batch_size=size, seed=seed)
        self.samples: list[dict[str, Any]] = []
        for i in range(size):
            sample: dict[str, Any] = {k: np.asarray(batch[k][i].numpy()) for k in TENSOR_KEYS}
            sample["instruction"] = batch["instruction"][i]
            self.samples.append(sample)

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.samples[i]
