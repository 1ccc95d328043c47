"""Runs INSIDE the lerobot 0.6.1 venv (Python 3.12; no wbdata, no model/ there): loads a published version with the
real ``LeRobotDataset(repo_id, root, delta_timestamps=...)`` and saves the items at the queried indices as an npz,
for tests/model/data/test_lerobot_samples.py to compare with our loader's samples.

Usage: python lerobot_samples_probe.py ROOT QUERY.json OUT.npz
QUERY: {"repo_id", "delta_timestamps": {key: [s, ...]}, "indices": [...], "keys": [feature keys without deltas]}
OUT: per key ``<key>`` (n, ...) stacked values, per delta key ``<key>_is_pad`` (n, H); ``task`` (n,) str;
``episode_index``, ``frame_index``, ``index`` (n,) int64.
"""

import json
import sys

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset


def main(root, query_path, out_path):
    query = json.load(open(query_path))
    ds = LeRobotDataset(query["repo_id"], root=root, delta_timestamps=query["delta_timestamps"])
    keys = list(query["delta_timestamps"]) + list(query["keys"]) + ["episode_index", "frame_index", "index"]
    pads = [f"{k}_is_pad" for k in query["delta_timestamps"]]
    out = {k: [] for k in keys + pads}
    tasks = []
    for i in query["indices"]:
        item = ds[i]
        for k in keys + pads:
            out[k].append(item[k].numpy())
        tasks.append(item["task"])
    arrays = {k: np.stack(v) for k, v in out.items()}
    arrays["task"] = np.array(tasks, dtype=str)
    np.savez(out_path, **arrays)


if __name__ == "__main__":
    main(*sys.argv[1:4])
