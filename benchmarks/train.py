"""Benchmark of the tiny-cpu WholeBodyWAM trainer on the demo dataset, and an overfit check.

Measures (printed, and written as JSON with --json-out):

- trainer: tiny-cpu optimizer steps/s and samples/s of ``model.run.train_run`` on the demo version (first step,
  which builds the caches, excluded);
- data loader: samples/s of model/data's BatchStream over the same version (same batch size, 0 workers), and its
  ratio to what the trainer consumes (must be >= 10);
- peak memory: the process's peak RSS;
- overfit: ``--steps`` steps on a few frames of the demo episode; the fixed-noise flow-matching loss on those
  frames must fall >= 10x, and the UWBC sampled (UniPC, 16 steps) at those training frames must beat the per-field
  mean predictor (the mean of every active field over the whole version, physical units) by >= 2x in MAE.

The demo version is published the way ``wbdata demo`` publishes it (the bundled sample, into a temporary
workspace), unless --dataset/--root name another. Default run: about 4-5 min on one (shared) core.

    .venv/bin/python benchmarks/train.py [--steps 1000] [--lr LR] [--frames 4] [--threads 1] [--dataset NAME@X.Y.Z --root DIR]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def publish_demo(work: Path) -> tuple[str, Path]:
    """The demo version (``wbdata demo``'s pipeline on the bundled sample) under ``work``: (ref, registry root)."""
    from pipelines.demo import SAMPLE_DATASET, run_demo

    summary = run_demo(work / "demo-ws", echo=lambda _line: None)
    if not summary["ok"]:
        raise SystemExit(f"the demo pipeline failed: {summary}")
    return f"{SAMPLE_DATASET}@0.1.0", work / "demo-ws" / "datasets"


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


class FrameSubset:
    """Some samples of a WamDataset (the overfit set), with the attributes BatchStream's grouped order reads."""

    def __init__(self, dataset, indices):
        self.samples = [dataset[int(i)] for i in indices]
        self.episode_starts = np.arange(len(self.samples) + 1, dtype=np.int64)
        self.cache_episodes = 0

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.samples[i]


def loader_throughput(dataset, batch_size: int, batches: int) -> float:
    """Samples/s of BatchStream over ``dataset`` (0 workers), after one warm-up batch."""
    from model.data.loader import BatchStream

    it = iter(BatchStream(dataset, batch_size, seed=1))
    next(it)
    t0 = time.perf_counter()
    for _ in range(batches):
        next(it)
    return batches * batch_size / (time.perf_counter() - t0)


def trainer_throughput(ref: str, root: Path, profile: str, steps: int, out: Path) -> dict[str, float]:
    """tiny-cpu steps/s and samples/s of train_run (the time between the first and the last step's record)."""
    from model.run import train_run

    stamps: list[tuple[int, float, int]] = []
    train_run(ref, root, profile=profile, steps=steps, out=out,
              on_log=lambda r: stamps.append((r["step"], time.perf_counter(), r["samples"])))  # fmt: skip
    (s0, t0, n0), (s1, t1, n1) = stamps[0], stamps[-1]
    return {"steps_per_s": (s1 - s0) / (t1 - t0), "samples_per_s": (n1 - n0) / (t1 - t0), "steps": steps}


def fixed_noise_loss(model, batch, draws: int = 16) -> float:
    """Mean flow-matching loss of ``batch`` over ``draws`` fixed generators (the same flow times and noise before
    and after training)."""
    import torch

    with torch.no_grad():
        return float(np.mean([model.loss(batch, generator=torch.Generator().manual_seed(10_000 + k)).loss.item()
                              for k in range(draws)]))  # fmt: skip


def overfit(ref: str, root: Path, profile: str, steps: int, frames: int, out: Path, lr: float | None) -> dict[str, Any]:
    """Train tiny-cpu on ``frames`` frames of the version for ``steps`` steps; loss ratio and UWBC vs the mean."""

    from model.config import load_preset
    from model.data.loader import WamDataset, collate
    from model.predict import inference_batch, sample_physical
    from model.run import build_model, open_dataset
    from model.trainer import train

    train_overrides = {"batch_size": frames, "checkpoint_every": steps, "lr_schedule": "constant"}
    if lr is not None:
        train_overrides["lr"] = lr
    config = load_preset("tiny-cpu", train=train_overrides)
    source, data = open_dataset(ref, root, profile, config, verify=True)
    indices = np.linspace(0, len(data) - 1, frames + 2)[1:-1].round().astype(int)  # interior frames, spread out
    subset = FrameSubset(data, indices)
    batch = collate(subset.samples)
    model = build_model(config, config.train.seed)
    before = fixed_noise_loss(model, batch)
    t0 = time.perf_counter()
    result = train(config, subset, model, out, steps, dataset_content_hash=source.content_hash)
    train_s = time.perf_counter() - t0
    model.eval()
    after = fixed_noise_loss(model, batch)
    records = [json.loads(line) for line in Path(result.metrics).read_text().splitlines()]
    losses = np.array([r["loss"] for r in records])
    k = max(1, min(20, len(losses) // 10))

    class _Loaded:  # sample_physical needs the model and the normaliser
        pass

    loaded = _Loaded()
    loaded.model, loaded.normalizer = model, data.normalizer
    pred, _ = sample_physical(loaded, data, inference_batch(subset.samples, data.profile_mask), seed=0)
    raw = WamDataset(source, profile, config.horizon, normalize=False)
    target = np.stack([raw[int(i)]["uwbc"] for i in indices])
    valid = np.stack([raw[int(i)]["uwbc_mask"] for i in indices])
    mean = _field_means(raw)
    model_mae = _mae_per_field(pred, target, valid)
    mean_mae = _mae_per_field(np.broadcast_to(mean, target.shape), target, valid)
    names = source.uwbc_meta["slot_names"]
    fields = {names[i]: {"model_mae": float(model_mae[i]), "mean_predictor_mae": float(mean_mae[i])}
              for i in np.flatnonzero(np.isfinite(model_mae))}  # fmt: skip
    model_total = float(np.abs(pred - target)[valid].mean())
    mean_total = float(np.abs(np.broadcast_to(mean, target.shape) - target)[valid].mean())
    return {
        "frames": [int(i) for i in indices],
        "steps": steps,
        "train_s": train_s,
        "fixed_noise_loss_before": before,
        "fixed_noise_loss_after": after,
        "fixed_noise_loss_ratio": before / after,
        "train_loss_first_mean": float(losses[:k].mean()),
        "train_loss_last_mean": float(losses[-k:].mean()),
        "train_loss_ratio": float(losses[:k].mean() / losses[-k:].mean()),
        "stream_loss_first_last": {
            key[5:]: [float(np.mean([r[key] for r in records[:k]])), float(np.mean([r[key] for r in records[-k:]]))]
            for key in records[0]
            if key.startswith("loss_")
        },
        "lr": config.train.lr,
        "uwbc_mae_model": model_total,
        "uwbc_mae_mean_predictor": mean_total,
        "uwbc_mean_predictor_over_model": mean_total / model_total,
        "active_fields": int(valid.any(axis=(0, 1)).sum()),
        "fields": fields,
    }


def _field_means(raw) -> np.ndarray:
    """(56,) mean of every field over the valid steps of every frame of the version (physical units)."""
    total, count = np.zeros(56), np.zeros(56)
    for k in range(len(raw.episodes)):
        arrays = raw.episode_arrays(k)
        v = arrays.uwbc_valid & np.asarray(raw.profile_mask, bool)[None, :]
        total += np.where(v, arrays.uwbc, 0.0).sum(axis=0)
        count += v.sum(axis=0)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


def _mae_per_field(pred: np.ndarray, target: np.ndarray, valid: np.ndarray) -> np.ndarray:
    err = np.where(valid, np.abs(pred - target), 0.0).reshape(-1, pred.shape[-1]).sum(axis=0)
    n = valid.reshape(-1, pred.shape[-1]).sum(axis=0)
    return np.where(n > 0, err / np.maximum(n, 1), np.nan)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000, help="overfit optimizer steps")
    parser.add_argument("--lr", type=float, default=None, help="overfit learning rate [default: the preset's]")
    parser.add_argument("--frames", type=int, default=4, help="frames of the overfit set (one batch)")
    parser.add_argument("--throughput-steps", type=int, default=30, help="trainer steps timed")
    parser.add_argument("--loader-batches", type=int, default=100, help="loader batches timed")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--profile", default="amo")
    parser.add_argument("--dataset", default=None, help="NAME@X.Y.Z (default: publish the demo version)")
    parser.add_argument("--root", type=Path, default=None)
    parser.add_argument("--json-out", type=Path, default=None)
    args = parser.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    from model.config import load_preset
    from model.run import open_dataset

    with tempfile.TemporaryDirectory(prefix="wbdata-train-bench-") as tmp:
        work = Path(tmp)
        t0 = time.perf_counter()
        if args.dataset is None:
            ref, root = publish_demo(work)
        else:
            ref, root = args.dataset, args.root
        setup_s = time.perf_counter() - t0
        config = load_preset("tiny-cpu")
        _, data = open_dataset(ref, root, args.profile, config, verify=False)
        loader = loader_throughput(data, config.train.batch_size, args.loader_batches)
        trainer = trainer_throughput(ref, root, args.profile, args.throughput_steps, work / "throughput")
        fit = overfit(ref, root, args.profile, args.steps, args.frames, work / "overfit", args.lr)
    report = {
        "dataset": ref,
        "setup_s": setup_s,
        "threads": args.threads,
        "batch_size": config.train.batch_size,
        "trainer": trainer,
        "loader_samples_per_s": loader,
        "loader_over_trainer": loader / trainer["samples_per_s"],
        "peak_rss_mb": peak_rss_mb(),
        "overfit": fit,
    }
    checks = {
        "loader >= 10x trainer": report["loader_over_trainer"] >= 10,
        "overfit loss falls >= 10x": fit["fixed_noise_loss_ratio"] >= 10,
        "UWBC beats the mean predictor >= 2x": fit["uwbc_mean_predictor_over_model"] >= 2,
    }
    print(f"dataset            {ref} ({len(data)} frames; setup {setup_s:.1f} s), torch threads {args.threads}")
    print(f"trainer (tiny-cpu) {trainer['steps_per_s']:.2f} steps/s, {trainer['samples_per_s']:.1f} samples/s "
          f"(batch {config.train.batch_size}, {trainer['steps']} steps)")  # fmt: skip
    print(f"data loader        {loader:.0f} samples/s = {report['loader_over_trainer']:.0f}x what the trainer consumes")
    print(f"peak RSS           {report['peak_rss_mb']:.0f} MB")
    print(f"overfit            {fit['steps']} steps on frames {fit['frames']} in {fit['train_s']:.0f} s")
    print(f"  fixed-noise loss {fit['fixed_noise_loss_before']:.4f} -> {fit['fixed_noise_loss_after']:.5f} "
          f"({fit['fixed_noise_loss_ratio']:.1f}x); training loss first/last {fit['train_loss_first_mean']:.4f} -> "
          f"{fit['train_loss_last_mean']:.5f} ({fit['train_loss_ratio']:.1f}x), lr {fit['lr']:g}")  # fmt: skip
    streams = ", ".join(f"{k} {a:.3f} -> {b:.3f}" for k, (a, b) in fit["stream_loss_first_last"].items())
    print(f"  per-stream training loss (first/last {min(20, max(1, fit['steps'] // 10))} steps): {streams}")
    print(f"  UWBC MAE on the training frames ({fit['active_fields']} active fields, physical units): model "
          f"{fit['uwbc_mae_model']:.5f}, per-field mean predictor {fit['uwbc_mae_mean_predictor']:.5f} "
          f"({fit['uwbc_mean_predictor_over_model']:.1f}x better)")  # fmt: skip
    for name, ok in checks.items():
        print(f"check              {'PASS' if ok else 'FAIL'}  {name}")
    if args.json_out is not None:
        args.json_out.write_text(json.dumps({**report, "checks": checks}, indent=1))
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
