"""The training loop: AdamW with warmup + cosine, gradient clipping, bf16 autocast on GPU, atomic checkpoints every
N steps and exact resume, metrics as JSON lines.

Exact resume: everything random in a step comes from a generator seeded by (seed, step) (flow times and noise,
through ``model.loss(batch, generator)``), the data order is the loader's resumable state, the learning rate is a
function of the step, and the weights and AdamW moments are saved bit for bit; so a run resumed from a checkpoint
at step k computes the same steps k+1, ... as the uninterrupted run (same device and thread count). On resume the
metrics file is cut back to the checkpoint's step, so it holds one record per step either way.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import closing, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from model.lora import apply_lora, load_partial_state_dict, trainable_state_dict
from model.trainer import checkpoint as ckpt
from model.trainer import distributed as dd
from model.trainer.optim import build_optimizer, lr_factor, set_lr

METRICS_FILE = "metrics.jsonl"


@dataclass(frozen=True)
class TrainResult:
    """What a run produced: the last checkpoint, the step reached, the first and last logged loss of this run's
    whole history (resumed runs read the earlier records from the metrics file)."""

    checkpoint: Path
    steps: int
    loss_first: float
    loss_last: float
    dataset_content_hash: str | None
    metrics: Path


def step_generator(seed: int, step: int, device: torch.device | str = "cpu") -> torch.Generator:
    """The generator of optimizer step ``step`` (1-based): seeded by (seed, step), independent of history."""
    g = torch.Generator(device=device)
    g.manual_seed((int(seed) * 1_000_003 + int(step)) % (2**63 - 1))
    return g


def _has_lora(model: nn.Module) -> bool:
    return any(".lora_A." in name for name, _ in model.named_parameters())


def _model_state(model: nn.Module, lora: bool) -> dict[str, Tensor]:
    """LoRA runs: the trained parameters only (adapters + new heads); full runs: every parameter."""
    if lora:
        return trainable_state_dict(model)
    return {name: p.detach() for name, p in model.named_parameters()}


def _read_metrics(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        if line.strip():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a kill
                break
    return records


def _rewrite_metrics(path: Path, records: list[dict[str, Any]]) -> None:
    tmp = path.with_name(path.name + f".tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        for r in records:
            f.write(json.dumps(r) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class _Batches:
    """The run's batch source: model-data's :class:`~model.data.loader.BatchStream` over a map-style dataset of
    batch-contract samples, resumable at the batch (its ``state_dict`` is saved in every checkpoint)."""

    def __init__(
        self, dataset, batch_size: int, seed: int, num_workers: int, state: Mapping[str, int] | None,
        rank: int = 0, world_size: int = 1,
    ):  # fmt: skip
        from model.data.loader import BatchStream

        self.stream = BatchStream(
            dataset, batch_size, seed, num_workers=num_workers, state=state, rank=rank, world_size=world_size
        )
        self._it: Iterator[dict[str, Any]] | None = None

    def next(self) -> dict[str, Any]:
        if self._it is None:
            self._it = iter(self.stream)
        return next(self._it)

    def state_dict(self) -> dict[str, int]:
        return self.stream.state_dict()


def train(
    config,
    dataset,
    model: nn.Module,
    out_dir: str | Path,
    steps: int,
    *,
    num_workers: int = 0,
    dataset_content_hash: str | None = None,
    extras: Mapping[str, Tensor] | None = None,
    resume: bool = True,
    progress: bool = False,
    on_step: Callable[[dict[str, Any]], None] | None = None,
    dist: dd.DistContext | None = None,
) -> TrainResult:
    """Train ``model`` (a WholeBodyWAM: ``model.loss(batch, generator) -> LossOutput``) for ``steps`` optimizer
    steps in total on ``dataset``, writing checkpoints and ``metrics.jsonl`` under ``out_dir``.

    Args:
        config: the model's ``WamConfig``; its ``train`` section gives lr, warmup, schedule, weight decay, betas,
            clipping, batch size, checkpoint/log cadence, seed and whether to train LoRA adapters (applied here
            when the model has none yet: r, alpha from the config) or every weight.
        dataset: a map-style dataset of batch-contract samples (model.data.loader.WamDataset, or any dataset
            whose items collate with model.data.loader.collate).
        out_dir: the run directory; when it holds a checkpoint and ``resume``, the run continues from the latest.
        steps: total optimizer steps of the run (the lr schedule spans them); a resumed run at or past ``steps``
            does nothing but report.
        dataset_content_hash: recorded in every checkpoint; a resume on another content is refused. For a
            WamDataset it is the version's own, and its ``data_record`` (checked on resume with
            ``check_data_record``) and normaliser tensors (``normalizer.*`` in extras.safetensors) are stored too.
        extras: further tensors stored beside every checkpoint.
        on_step: called with each step's metrics record after the step (tests use it to interrupt a run).
        dist: the process group (model/trainer/distributed.py ``init_distributed`` under torchrun): the model is
            wrapped per ``train.parallel``, each rank reads its share of every global batch, rank 0 alone writes
            checkpoints and metrics. None: one process.
    """
    tc = config.train
    ctx = dist if dist is not None else dd.DistContext()
    sharded = ctx.enabled and tc.parallel == "fsdp"
    data_rec = None
    if hasattr(dataset, "source"):  # a model.data WamDataset: record what it is, keep its normaliser beside
        from model.data.loader import data_record

        data_rec = data_record(dataset)
        dataset_content_hash = dataset_content_hash or data_rec["dataset_content_hash"]
        if dataset_content_hash != data_rec["dataset_content_hash"]:
            raise ValueError("dataset_content_hash differs from the dataset's own content hash")
        norm = {f"normalizer.{k}": v for k, v in dataset.normalizer.state_dict().items()}
        extras = {**norm, **(extras or {})}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if ctx.is_main:
        ckpt.remove_partial(out)
    ctx.barrier()
    metrics_path = out / METRICS_FILE
    device = next(model.parameters()).device
    if tc.lora and not _has_lora(model):
        apply_lora(model, rank=tc.lora_rank, alpha=tc.lora_alpha)
    model.train()

    start, data_state, history = 0, None, []
    latest = ckpt.latest_checkpoint(out)
    ctx.agree(None if latest is None else latest.step, f"{out}: latest checkpoint step")
    if latest is not None and not resume:
        raise ValueError(f"{out}: holds checkpoints up to step {latest.step}; resume it or use a new directory")
    if latest is not None:
        state = latest.model_state()
        if tc.lora:
            load_partial_state_dict(model, state)
        else:
            missing = sorted(set(dict(model.named_parameters())) - set(state))
            if missing:
                raise ValueError(f"{latest.path}: checkpoint lacks parameters {missing[:3]}...")
            load_partial_state_dict(model, state)
        start, data_state = latest.step, latest.record["data"]
        old_hash = latest.record.get("dataset_content_hash")
        if dataset_content_hash is not None and old_hash is not None and old_hash != dataset_content_hash:
            raise ValueError(
                f"{latest.path}: the run trained on dataset content {old_hash[:12]}, this one is "
                f"{dataset_content_hash[:12]} (another version or changed files)"
            )
        if data_rec is not None and latest.record.get("data_record") is not None:
            from model.data.loader import check_data_record

            check_data_record(latest.record["data_record"], dataset)
        history = [r for r in _read_metrics(metrics_path) if r.get("step", 0) <= start]
        if ctx.is_main:
            _rewrite_metrics(metrics_path, history)
    elif metrics_path.exists() and ctx.is_main:
        _rewrite_metrics(metrics_path, [])
    ctx.barrier()
    # Weights are loaded whole before the model is wrapped (FSDP shards them), the optimizer built after.
    runner = dd.wrap_model(model, ctx, tc.parallel)
    optimizer = build_optimizer(model, tc)
    trained = [p for g in optimizer.param_groups for p in g["params"]]
    if latest is not None:
        ckpt.restore_optimizer_and_rng(latest, optimizer)
        if sharded:
            dd.shard_optimizer_state(optimizer)

    accum = tc.grad_accum_steps
    batches = _Batches(dataset, tc.batch_size * accum, tc.seed, num_workers, data_state, ctx.rank, ctx.world_size)
    autocast = torch.autocast(device_type="cuda", dtype=torch.bfloat16) if device.type == "cuda" else nullcontext()
    bar = None
    if progress and start < steps and ctx.is_main:
        from tqdm import tqdm

        bar = tqdm(total=steps, initial=start, unit="step", dynamic_ncols=True)

    last_ckpt = latest.path if latest is not None else None
    losses = [r["loss"] for r in history]
    t0 = time.perf_counter()
    metrics_file = open(metrics_path, "a") if ctx.is_main else nullcontext()
    with metrics_file as metrics, closing(bar) if bar is not None else nullcontext():
        for step in range(start + 1, steps + 1):
            lr = set_lr(optimizer, tc.lr, lr_factor(step - 1, steps, tc.warmup_ratio, tc.lr_schedule))
            batch = batches.next()
            optimizer.zero_grad(set_to_none=True)
            # accum micro-batches; shard rank + world * j draws from (seed, step, shard); shard 0 = step_generator
            out_loss = dd.step_loss_and_backward(
                runner, batch, ctx, seed=tc.seed, step=step, accum=accum, autocast=autocast
            )
            loss = out_loss.loss
            grad_norm = dd.grad_norm_(trained, tc.grad_clip_norm)
            optimizer.step()
            record = {
                "step": step,
                "loss": float(loss.detach()),
                **{f"loss_{k}": float(v) for k, v in out_loss.terms.items()},
                "lr": lr,
                "grad_norm": grad_norm,
                "samples": step * tc.batch_size * accum * ctx.world_size,
                "time_s": round(time.perf_counter() - t0, 4),
            }
            losses.append(record["loss"])
            if (step % tc.log_every == 0 or step == steps) and metrics is not None:
                metrics.write(json.dumps(record) + "\n")
                metrics.flush()
            if step % tc.checkpoint_every == 0 or step == steps:
                model_state = _model_state(model, tc.lora)
                # FSDP: every rank joins the gathers of the shards; rank 0 alone writes.
                model_state = dd.full_tensors(model_state) if sharded else model_state
                opt_view = dd.FullStateOptimizer(optimizer) if sharded else optimizer
                last_ckpt = out / ckpt.CHECKPOINTS / ckpt.step_dir_name(step)
                if ctx.is_main:
                    last_ckpt = ckpt.save_checkpoint(
                        out,
                        step,
                        model_state=model_state,
                        optimizer=opt_view,  # type: ignore[arg-type]
                        lora=tc.lora,
                        extras=extras,
                        record={
                            "total_steps": steps,
                            "data": batches.state_dict(),
                            "dataset_content_hash": dataset_content_hash,
                            "data_record": data_rec,
                            "loss": record["loss"],
                            "config": config.model_dump(mode="json"),
                        },
                    )
                ctx.barrier()  # the checkpoint is complete before any rank goes on
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{record['loss']:.4f}")
            if on_step is not None:
                on_step(record)
    if last_ckpt is None:
        raise ValueError(f"{out}: nothing trained (steps={steps}) and no checkpoint to report")
    if not losses:
        losses = [math.nan]
    return TrainResult(
        checkpoint=last_ckpt,
        steps=max(start, steps),
        loss_first=losses[0],
        loss_last=losses[-1],
        dataset_content_hash=dataset_content_hash,
        metrics=metrics_path,
    )
