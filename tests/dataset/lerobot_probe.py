"""Runs INSIDE the lerobot 0.6.1 venv (Python 3.12; no wbdata there): loads a dataset with the real LeRobotDataset and
writes what it reads as JSON, for tests/dataset/test_lerobot_conformance.py to compare with our own data.

Usage: python lerobot_probe.py ROOT QUERY.json OUT.json
QUERY: {"repo_id", "delta_timestamps": {key: [s, ...]}, "indices": [...], "episodes": [...], "hub_tag", "write_root",
        "video": {"root", "repo_id", "key", "indices"} (optional: a dataset with a video feature, decoded with pyav),
        "cameras": {"root", "repo_id", "indices"} (optional: every camera of a dataset, e.g. rendered views)}

It also records a small dataset with lerobot's own writer (create / add_frame / save_episode / finalize) at
``write_root``, with the values in OUT["written"], for the test to read back with our reader.
"""

import json
import sys

import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import is_valid_version
from lerobot.utils.feature_utils import dataset_to_policy_features


def plain(value):
    if isinstance(value, torch.Tensor):
        return {"dtype": str(value.dtype).replace("torch.", ""), "shape": list(value.shape), "data": value.tolist()}
    return value


def main(root, query_path, out_path):
    query = json.load(open(query_path))
    ds = LeRobotDataset(query["repo_id"], root=root, delta_timestamps=query["delta_timestamps"])
    out = {
        "len": len(ds),
        "num_episodes": ds.num_episodes,
        "fps": ds.fps,
        "codebase_version": ds.meta.info.codebase_version,
        "robot_type": ds.meta.robot_type,
        "features": {
            k: {"dtype": v["dtype"], "shape": list(v["shape"]), "names": v["names"]}
            for k, v in ds.meta.features.items()
        },
        "tasks": [str(t) for t in ds.meta.tasks.index],
        "episodes": [
            {
                k: ep[k]
                for k in (
                    "episode_index",
                    "length",
                    "dataset_from_index",
                    "dataset_to_index",
                    "data/chunk_index",
                    "data/file_index",
                    "tasks",
                )
            }
            for ep in ds.meta.episodes
        ],
        "stats": {k: {s: v.tolist() for s, v in st.items()} for k, st in ds.meta.stats.items()},
        "items": {str(i): {k: plain(v) for k, v in ds[i].items()} for i in query["indices"]},
        "policy_features": {k: str(v.type) for k, v in dataset_to_policy_features(ds.meta.features).items()},
        "tag_is_codebase_version": {t: is_valid_version(t) for t in (query["hub_tag"], "v3.0")},
    }
    sub = LeRobotDataset(query["repo_id"], root=root, episodes=query["episodes"])
    out["subset"] = {"len": len(sub), "first": {k: plain(v) for k, v in sub[0].items()}}
    loader = torch.utils.data.DataLoader(ds, batch_size=16, shuffle=True, num_workers=0)
    batch = next(iter(loader))
    out["batch_shapes"] = {k: list(v.shape) for k, v in batch.items() if isinstance(v, torch.Tensor)}
    out["written"] = write_with_lerobot(query["write_root"])
    if query.get("video"):
        out["video"] = probe_video(query["video"])
    if query.get("cameras"):
        out["cameras"] = probe_cameras(query["cameras"])
    json.dump(out, open(out_path, "w"))


def probe_video(query):
    """Per queried index: the decoded camera frame's shape and per-channel mean (in [0, 1]), and the item's
    timestamp / episode, as LeRobotDataset(video_backend="pyav") returns them; and the stats lerobot loaded."""
    ds = LeRobotDataset(query["repo_id"], root=query["root"], video_backend="pyav")
    key, items = query["key"], {}
    for i in query["indices"]:
        item = ds[i]
        frame = item[key]
        items[str(i)] = {
            "shape": list(frame.shape),
            "dtype": str(frame.dtype).replace("torch.", ""),
            "mean_rgb": frame.mean(dim=(1, 2)).tolist(),
            "timestamp": float(item["timestamp"]),
            "episode_index": int(item["episode_index"]),
        }
    return {
        "len": len(ds),
        "video_keys": list(ds.meta.video_keys),
        "camera_keys": list(ds.meta.camera_keys),
        "items": items,
        "stats_shape": list(ds.meta.stats[key]["mean"].shape),
        "policy_features": {k: str(v.type) for k, v in dataset_to_policy_features(ds.meta.features).items()},
    }


def probe_cameras(query):
    """Every camera feature of a dataset as LeRobotDataset(video_backend="pyav") decodes it: per queried index and
    camera key, the frame's shape, dtype and per-channel mean and std (in [0, 1]); the camera keys and their typing."""
    ds = LeRobotDataset(query["repo_id"], root=query["root"], video_backend="pyav")
    items = {}
    for i in query["indices"]:
        item = ds[i]
        items[str(i)] = {
            key: {
                "shape": list(item[key].shape),
                "dtype": str(item[key].dtype).replace("torch.", ""),
                "mean_rgb": item[key].mean(dim=(1, 2)).tolist(),
                "std": float(item[key].std()),
            }
            for key in ds.meta.camera_keys
        }
        items[str(i)]["frame_index"] = int(item["frame_index"])
        items[str(i)]["episode_index"] = int(item["episode_index"])
    return {
        "len": len(ds),
        "fps": ds.fps,
        "camera_keys": list(ds.meta.camera_keys),
        "items": items,
        "policy_features": {k: str(v.type) for k, v in dataset_to_policy_features(ds.meta.features).items()},
    }


def write_with_lerobot(root):
    """Two episodes written by lerobot itself; returns the frames given to it."""
    features = {
        "observation.state": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
        "action": {"dtype": "float32", "shape": (2,), "names": ["x", "y"]},
        "label.flag": {"dtype": "bool", "shape": (1,), "names": None},
    }
    ds = LeRobotDataset.create(
        "probe/written", fps=30, features=features, root=root, robot_type="probe", use_videos=False
    )
    frames = []
    for ep in range(2):
        for i in range(5 + ep):
            frame = {
                "observation.state": torch.arange(3, dtype=torch.float32).numpy() + 0.25 * i + 10 * ep,
                "action": torch.tensor([i, -i], dtype=torch.float32).numpy() / 8,
                "label.flag": torch.tensor([i % 2 == 0]).numpy(),
                "task": f"written task {ep}",
            }
            ds.add_frame(frame)
            frames.append({k: v.tolist() if hasattr(v, "tolist") else v for k, v in frame.items()})
        ds.save_episode()
    ds.finalize()
    return frames


if __name__ == "__main__":
    main(*sys.argv[1:4])
