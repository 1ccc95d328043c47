"""AdamW as DreamZero configures it (HF Trainer): weight decay on weight matrices only (not on biases, norms or
other 1-D parameters), and a learning rate that is a pure function of the step (linear warmup over
``warmup_ratio`` of the run, then cosine to 0 or constant), so a resumed run needs no scheduler state."""

from __future__ import annotations

import math

import torch
from torch import nn


def param_groups(model: nn.Module, weight_decay: float) -> list[dict]:
    """The trainable parameters in two AdamW groups: ``decay`` (>= 2-D weights) and ``no_decay`` (biases, norm
    scales, 1-D / scalar parameters). Each group carries its parameter ``names`` (checked on resume)."""
    decay, no_decay = ([], []), ([], [])
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        group = no_decay if p.dim() < 2 or name.endswith(".bias") else decay
        group[0].append(name)
        group[1].append(p)
    groups = [
        {"params": decay[1], "names": decay[0], "weight_decay": weight_decay},
        {"params": no_decay[1], "names": no_decay[0], "weight_decay": 0.0},
    ]
    if not decay[1] and not no_decay[1]:
        raise ValueError("the model has no trainable parameter")
    return groups


def build_optimizer(model: nn.Module, train_config) -> torch.optim.AdamW:
    """AdamW over ``model``'s trainable parameters with a ``model.config.TrainConfig``'s lr, betas, eps and
    weight decay."""
    c = train_config
    return torch.optim.AdamW(
        param_groups(model, c.weight_decay), lr=c.lr, betas=(c.betas[0], c.betas[1]), eps=c.adam_eps
    )


def lr_factor(step: int, total_steps: int, warmup_ratio: float, schedule: str) -> float:
    """Multiplier of the base lr for optimizer step ``step`` (0-based) of ``total_steps``.

    Warmup: (step + 1) / warmup_steps for the first warmup_steps = ceil(warmup_ratio * total) steps (HF's
    ``get_cosine_schedule_with_warmup`` uses step / warmup, which makes the first step a no-op; we start at
    1 / warmup). Then ``cosine``: 0.5 (1 + cos(pi * progress)) with progress from 0 to 1 over the rest;
    ``constant``: 1."""
    if total_steps < 1:
        raise ValueError(f"total_steps must be >= 1, found {total_steps}")
    warmup = math.ceil(warmup_ratio * total_steps)
    if step < warmup:
        return (step + 1) / warmup
    if schedule == "constant":
        return 1.0
    if schedule != "cosine":
        raise ValueError(f"lr_schedule: unknown {schedule!r} (known: cosine, constant)")
    rest = max(1, total_steps - warmup)
    progress = min(1.0, (step - warmup) / rest)
    return 0.5 * (1.0 + math.cos(math.pi * progress))


def set_lr(optimizer: torch.optim.Optimizer, base_lr: float, factor: float) -> float:
    """Set every group's lr to base_lr * factor; returns it."""
    lr = base_lr * factor
    for group in optimizer.param_groups:
        group["lr"] = lr
    return lr
