"""Joint flow matching (paper Eq. 3) as DreamZero trains it: time shift, per-block flow times, noising, the velocity
target, the time weight w(s) and the masked per-stream losses.

Conventions (WAM_NOTES section 1, DZ ``flow_match_scheduler.py`` and ``wan_flow_matching_action_tf.py``):

- Flow time ``s`` (DZ: sigma) in [0, 1]; s = 0 is data, s = 1 is noise:  x_s = (1 - s) x0 + s eps.
- The network predicts the velocity ``eps - x0`` (the target, independent of s).
- Training times: an index drawn uniformly on a grid of ``num_train_timesteps`` points,
  ``grid = shift(linspace(1, 0, N + 1)[:-1])`` (DZ: ``FlowMatchScheduler(shift=5, sigma_min=0,
  extra_one_step=True).set_timesteps(1000, training=True)``); one time per prediction block, shared by the
  video, manipulation and UWBC streams of that block. With shift 5 the median time is shift(1/2) = 0.833.
- Time weight ``dz_gaussian``: y = exp(-2 (s - 1/2)^2) on the grid, minus its minimum, scaled to mean 1 over the
  grid (so E[w] = 1 under the training distribution; w(1) = 0, w(1/2) ~ 2.08). ``uniform``: w = 1.
- Stream loss: per token, the squared error averaged over its active dims (UWBC: the capability mask AND validity
  AND not padding; manipulation: the real, valid dims), times w of the token's block; averaged over the tokens
  that have at least one active dim. Total: sum_k lambda_k L_k.

Everything here is a pure function of its tensors and an explicit ``torch.Generator``; nothing is global.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor

TimeWeighting = Literal["dz_gaussian", "uniform"]


def shift_sigma(sigma: Tensor | float, shift: float) -> Tensor | float:
    """The time shift s' = k s / (1 + (k - 1) s), i.e. lambda' = lambda - ln k with lambda = ln((1 - s) / s).

    ``shift`` > 1 moves times towards the noise end. Works elementwise on tensors and on floats."""
    return shift * sigma / (1 + (shift - 1) * sigma)


def training_grid(shift: float, num_train_timesteps: int = 1000) -> Tensor:
    """The descending training grid of flow times, (N,) float64: shift(linspace(1, 0, N + 1)[:-1])."""
    base = torch.linspace(1.0, 0.0, num_train_timesteps + 1, dtype=torch.float64)[:-1]
    return shift_sigma(base, shift)


def grid_time_weights(grid: Tensor, kind: TimeWeighting) -> Tensor:
    """w(s) on the grid points, (N,) float64, with mean 1 over the grid.

    ``dz_gaussian`` is DreamZero's (DiffSynth's) weighting: exp(-2 (s - 1/2)^2) minus its minimum over the grid,
    normalised to mean 1. ``uniform`` is 1 everywhere."""
    if kind == "uniform":
        return torch.ones_like(grid)
    if kind != "dz_gaussian":
        raise ValueError(f"time_weighting: unknown kind {kind!r} (known: dz_gaussian, uniform)")
    y = torch.exp(-2.0 * (grid - 0.5) ** 2)
    y = y - y.min()
    return y * (grid.numel() / y.sum())


@dataclass(frozen=True)
class FlowSchedule:
    """The training grid of flow times and their weights. Build with :meth:`from_config`."""

    grid: Tensor  # (N,) float64, descending flow times
    weights: Tensor  # (N,) float64, w at each grid point, mean 1

    @classmethod
    def create(
        cls, shift: float = 5.0, num_train_timesteps: int = 1000, time_weighting: TimeWeighting = "dz_gaussian"
    ) -> FlowSchedule:
        grid = training_grid(shift, num_train_timesteps)
        return cls(grid=grid, weights=grid_time_weights(grid, time_weighting))

    @classmethod
    def from_config(cls, flow_config) -> FlowSchedule:
        """From a ``model.config.FlowConfig`` (shift, num_train_timesteps, time_weighting)."""
        return cls.create(flow_config.shift, flow_config.num_train_timesteps, flow_config.time_weighting)

    def weight_at(self, sigma: Tensor) -> Tensor:
        """w at arbitrary flow times: the weight of the nearest grid point (as DZ's ``training_weight``)."""
        index = torch.argmin((self.grid.to(sigma.device).unsqueeze(0) - sigma.reshape(-1, 1).double()).abs(), dim=1)
        return self.weights.to(sigma.device)[index].reshape(sigma.shape).to(sigma.dtype)


@dataclass(frozen=True)
class BlockTimes:
    """Flow times of the prediction blocks of a batch: all (B, K)."""

    index: Tensor  # int64 grid index
    sigma: Tensor  # float32 flow time s
    weight: Tensor  # float32 w(s)


def sample_block_times(
    schedule: FlowSchedule,
    batch_size: int,
    num_blocks: int,
    *,
    generator: torch.Generator | None = None,
    device: torch.device | str | None = None,
) -> BlockTimes:
    """One flow time per (sample, block), uniform over the grid indices. Drawn on the generator's device (CPU when
    no generator) and moved to ``device``, so a seed gives the same times on every device."""
    gen_device = generator.device if generator is not None else torch.device("cpu")
    index = torch.randint(
        0, schedule.grid.numel(), (batch_size, num_blocks), generator=generator, device=gen_device
    ).cpu()
    sigma = schedule.grid[index].to(torch.float32)
    weight = schedule.weights[index].to(torch.float32)
    return BlockTimes(index=index.to(device), sigma=sigma.to(device), weight=weight.to(device))


def per_step(block_values: Tensor, steps_per_block: int) -> Tensor:
    """Expand per-block values (B, K) to per-step values (B, K * A): step j belongs to block j // A."""
    return block_values.repeat_interleave(steps_per_block, dim=1)


def randn_like(x: Tensor, generator: torch.Generator | None = None) -> Tensor:
    """Standard normal noise shaped like ``x``, drawn on the generator's device and moved to ``x``'s."""
    if generator is None:
        return torch.randn_like(x)
    return torch.randn(x.shape, generator=generator, device=generator.device, dtype=x.dtype).to(x.device)


def _broadcast_time(sigma: Tensor, x: Tensor) -> Tensor:
    """Times shaped (B,) or (B, T) broadcast over the trailing dims of ``x`` (B, T, ...)."""
    if sigma.shape != x.shape[: sigma.dim()]:
        raise ValueError(f"flow times of shape {tuple(sigma.shape)} do not lead the data shape {tuple(x.shape)}")
    return sigma.reshape(*sigma.shape, *([1] * (x.dim() - sigma.dim()))).to(x.dtype)


def add_noise(x0: Tensor, eps: Tensor, sigma: Tensor) -> Tensor:
    """x_s = (1 - s) x0 + s eps; ``sigma`` (B,) or (B, T) leads ``x0``'s shape (B, T, ...)."""
    s = _broadcast_time(sigma, x0)
    return (1 - s) * x0 + s * eps


def velocity_target(x0: Tensor, eps: Tensor) -> Tensor:
    """The flow-matching target d x_s / d s = eps - x0."""
    return eps - x0


def stream_loss(pred: Tensor, target: Tensor, weight: Tensor, mask: Tensor | None = None) -> Tensor:
    """Weighted, masked velocity MSE of one stream, a scalar.

    Args:
        pred, target: (B, T, D) velocities (T tokens, D dims per token; video: flatten a frame's latent to D).
        weight: (B, T) time weight w(s) of each token's block.
        mask: (B, T, D) bool, True where a dim is active (UWBC: capability & valid & not pad; manipulation: real
            and valid dims), or None for all active.

    Per token the squared error is averaged over its active dims (divided by the active count, not D); tokens
    with no active dim contribute nothing and are not counted; the result is the mean over the counted tokens of
    w * that average. Masked dims get an exactly zero gradient. With no active token at all the loss is 0 (and
    still differentiable)."""
    if pred.shape != target.shape:
        raise ValueError(f"prediction shape {tuple(pred.shape)} != target shape {tuple(target.shape)}")
    if weight.shape != pred.shape[:2]:
        raise ValueError(f"weight shape {tuple(weight.shape)} != token shape {tuple(pred.shape[:2])}")
    err = (pred.float() - target.float()) ** 2
    if mask is None:
        per_token = err.mean(dim=-1)
        token_on = torch.ones_like(per_token)
    else:
        if mask.shape != pred.shape:
            raise ValueError(f"mask shape {tuple(mask.shape)} != prediction shape {tuple(pred.shape)}")
        m = mask.to(err.dtype)
        count = m.sum(dim=-1)
        # where() rather than multiplication: a NaN/inf in a masked prediction must not leak into the sum.
        per_token = torch.where(mask, err, torch.zeros_like(err)).sum(dim=-1) / count.clamp(min=1.0)
        token_on = (count > 0).to(err.dtype)
    total = (weight.float() * per_token * token_on).sum()
    return total / token_on.sum().clamp(min=1.0)


def joint_loss(losses: Mapping[str, Tensor], lambdas: Mapping[str, float]) -> Tensor:
    """sum_k lambda_k L_k over the streams present in ``losses`` (e.g. ``video``, ``manipulation``, ``uwbc``);
    a stream without a lambda is an error."""
    missing = sorted(set(losses) - set(lambdas))
    if missing:
        raise KeyError(f"no lambda for stream(s) {missing} (known: {sorted(lambdas)})")
    if not losses:
        raise ValueError("joint_loss needs at least one stream")
    return sum(lambdas[name] * value for name, value in losses.items())


def lambdas_from_config(flow_config) -> dict[str, float]:
    """The per-stream lambda_k of a ``model.config.FlowConfig`` keyed by stream name."""
    return {
        "video": flow_config.lambda_video,
        "manipulation": flow_config.lambda_manipulation,
        "uwbc": flow_config.lambda_uwbc,
    }


def apply_mask(x: Tensor, mask: Tensor | None) -> Tensor:
    """``x`` with inactive entries set to exactly 0 (``mask`` bool, same shape; None keeps ``x``). Used on the
    UWBC targets, on the noisy UWBC input and, at inference, as the sampler's projection after every step."""
    if mask is None:
        return x
    return torch.where(mask, x, torch.zeros((), dtype=x.dtype, device=x.device))
