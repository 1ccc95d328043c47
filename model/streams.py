"""Encoders and decoders of the action streams: manipulation (M), whole-body command (U) and state (S).

M and S reuse DreamZero's head structure and parameter names (``action_encoder.W1/W2/W3``,
``action_decoder.layer1/layer2``, ``state_encoder.layer1/layer2``; each a category-specific linear with one
category, parameters ``W`` (1, in, out) and ``b`` (1, out)) so DZ's trained heads load by name. U is new
(``uwbc_encoder``, ``uwbc_decoder``, ``uwbc_type_embedding``): its encoder reads ``[u * mask, mask]`` so a masked
field is indistinguishable from "not commanded", never from a value of 0.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class CategoryLinear(nn.Module):
    """DreamZero's CategorySpecificLinear with a single category: ``x @ W[0] + b[0]``."""

    def __init__(self, in_dim: int, out_dim: int):
        super().__init__()
        self.W = nn.Parameter(0.02 * torch.randn(1, in_dim, out_dim))
        self.b = nn.Parameter(torch.zeros(1, out_dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x @ self.W[0].to(x.dtype) + self.b[0].to(x.dtype)


def init_heads_fan_in(module: nn.Module) -> None:
    """Re-draw every CategoryLinear weight below ``module`` from N(0, 1/fan_in) (torch's global generator), for
    models trained from scratch (preset ``head_init: fan_in``); DreamZero's N(0, 0.02^2) suits heads fine-tuned beside
    a trained backbone."""
    with torch.no_grad():
        for m in module.modules():
            if isinstance(m, CategoryLinear):
                m.W.normal_(0.0, m.W.shape[1] ** -0.5)


class CategoryMLP(nn.Module):
    """``layer2(relu(layer1(x)))`` (DreamZero's CategorySpecificMLP, one category)."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int):
        super().__init__()
        self.layer1 = CategoryLinear(in_dim, hidden)
        self.layer2 = CategoryLinear(hidden, out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layer2(F.relu(self.layer1(x)))


def sinusoidal_encoding(timesteps: torch.Tensor, dim: int) -> torch.Tensor:
    """(..., ) flow timesteps (sigma * 1000) -> (..., dim) ``[sin, cos]`` encoding (GR00T/DZ action encoder)."""
    half = dim // 2
    exponent = -torch.arange(half, dtype=torch.float32, device=timesteps.device) * (math.log(10000.0) / half)
    angles = timesteps.float()[..., None] * torch.exp(exponent)
    return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)


class ActionEncoder(nn.Module):
    """DreamZero's action encoder: ``W3(swish(W2([W1(a), sinusoid(tau)])))``, (B, T, in) -> (B, T, dim)."""

    def __init__(self, in_dim: int, dim: int):
        super().__init__()
        self.dim = dim
        self.W1 = CategoryLinear(in_dim, dim)
        self.W2 = CategoryLinear(2 * dim, dim)
        self.W3 = CategoryLinear(dim, dim)

    def forward(self, actions: torch.Tensor, timesteps: torch.Tensor) -> torch.Tensor:
        """actions (B, T, in); timesteps (B, T) in Wan units (sigma * 1000)."""
        a = self.W1(actions)
        tau = sinusoidal_encoding(timesteps, self.dim).to(a.dtype)
        return self.W3(F.silu(self.W2(torch.cat([a, tau], dim=-1))))


class UwbcEncoder(nn.Module):
    """UWBC stream encoder: the action-encoder structure over ``[u * mask, mask]`` (2 * 56 inputs) plus a learned U
    type embedding (the U tokens share M's RoPE phase, so the type embedding tells them apart)."""

    def __init__(self, uwbc_dim: int, dim: int):
        super().__init__()
        self.encoder = ActionEncoder(2 * uwbc_dim, dim)
        self.type_embedding = nn.Parameter(0.02 * torch.randn(dim))

    def forward(self, u: torch.Tensor, mask: torch.Tensor, timesteps: torch.Tensor) -> torch.Tensor:
        """u (B, T, 56) normalised; mask (B, T, 56) bool; timesteps (B, T)."""
        maskf = mask.to(u.dtype)
        return self.encoder(torch.cat([u * maskf, maskf], dim=-1), timesteps) + self.type_embedding.to(u.dtype)


def pad_last(x: torch.Tensor, width: int, name: str) -> torch.Tensor:
    """Zero-pad the last dim of ``x`` to ``width``; refuses a wider input naming ``name``."""
    if x.shape[-1] > width:
        raise ValueError(f"{name}: width {x.shape[-1]} exceeds the model's {width}")
    return F.pad(x, (0, width - x.shape[-1]))
