"""Runs INSIDE the lerobot 0.6.1 venv (no wbdata there): loads a checkpoint that ``lerobot-train`` saved with
``from_pretrained`` (policy, pre- and post-processor) and predicts one action for a frame of the dataset it was
trained on; writes what it found as JSON for tests/dataset/test_lerobot_train.py.

Usage: python lerobot_train_probe.py CHECKPOINT_DIR REPO_ID DATASET_ROOT OUT.json
"""

import json
import sys

import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import get_policy_class, make_pre_post_processors


def main(checkpoint, repo_id, root, out_path):
    cfg = PreTrainedConfig.from_pretrained(checkpoint)
    policy = get_policy_class(cfg.type).from_pretrained(checkpoint)
    policy.eval()
    pre, post = make_pre_post_processors(cfg, pretrained_path=checkpoint)
    ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    item = ds[len(ds) // 2]
    obs = {k: v for k, v in item.items() if k.startswith("observation.")}
    obs["task"] = item["task"]
    with torch.no_grad():
        action = post(policy.select_action(pre(obs)))
    json.dump(
        {
            "type": cfg.type,
            "input_features": {k: str(v.type) for k, v in cfg.input_features.items()},
            "output_features": {k: [str(v.type), list(v.shape)] for k, v in cfg.output_features.items()},
            "action_names": ds.meta.features["action"]["names"],
            "action_shape": list(action.shape),
            "action_finite": bool(torch.isfinite(action).all()),
            "parameters": sum(p.numel() for p in policy.parameters()),
        },
        open(out_path, "w"),
    )


if __name__ == "__main__":
    main(*sys.argv[1:5])
