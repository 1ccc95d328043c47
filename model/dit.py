"""Wan-style DiT pieces: the AdaLN attention block, the output head, the CLIP projection and the time embedding.

State-dict names follow Wan 2.1 (``blocks.N.self_attn.q``, ``norm_q``, ``cross_attn.*``, ``norm3``, ``ffn.0``,
``ffn.2``, ``modulation``; ``head.head``, ``head.modulation``; ``img_emb.proj.*``), so Wan / DreamZero DiT weights
load by name. Modulation is per token: ``e`` is (B, L, 6, dim) so clean context (tau = 0) and each prediction block
(sigma_b) get their own AdaLN shift/scale/gate.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn
from torch.utils.checkpoint import checkpoint

from model.attention import AttentionContext, CrossAttention, SelfAttention


def sinusoidal_embedding_1d(dim: int, position: torch.Tensor) -> torch.Tensor:
    """Wan's time embedding: ``[cos(p w_i), sin(p w_i)]`` with w_i = 10000^(-i/(dim/2)); ``position`` (...,) is the
    flow time in Wan's timestep units (sigma * 1000). Returns (..., dim) float32."""
    half = dim // 2
    freqs = torch.pow(10000.0, -torch.arange(half, dtype=torch.float64, device=position.device).div(half))
    angles = position.to(torch.float64)[..., None] * freqs
    return torch.cat([torch.cos(angles), torch.sin(angles)], dim=-1).float()


class LayerNorm(nn.LayerNorm):
    """LayerNorm computed in float32 (Wan's WanLayerNorm)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        weight = None if self.weight is None else self.weight.float()
        bias = None if self.bias is None else self.bias.float()
        return F.layer_norm(x.float(), self.normalized_shape, weight, bias, self.eps).type_as(x)


class DiTBlock(nn.Module):
    """One Wan attention block: AdaLN (6-way) self-attention, text cross-attention, GELU FFN."""

    def __init__(
        self,
        dim: int,
        ffn_dim: int,
        num_heads: int,
        *,
        qk_norm: bool = True,
        cross_attn_norm: bool = True,
        eps: float = 1e-6,
        image_branch: bool = False,
    ):
        super().__init__()
        self.norm1 = LayerNorm(dim, eps, elementwise_affine=False)
        self.self_attn = SelfAttention(dim, num_heads, qk_norm, eps)
        self.norm3 = LayerNorm(dim, eps, elementwise_affine=True) if cross_attn_norm else nn.Identity()
        self.cross_attn = CrossAttention(dim, num_heads, qk_norm, eps, image_branch=image_branch)
        self.norm2 = LayerNorm(dim, eps, elementwise_affine=False)
        self.ffn = nn.Sequential(nn.Linear(dim, ffn_dim), nn.GELU(approximate="tanh"), nn.Linear(ffn_dim, dim))
        self.modulation = nn.Parameter(torch.randn(1, 6, dim) / dim**0.5)

    def forward(
        self,
        x: torch.Tensor,
        e_slots: torch.Tensor,
        runs: tuple[tuple[int, int, int], ...],
        cos: torch.Tensor,
        sin: torch.Tensor,
        ctx: AttentionContext,
        context: torch.Tensor,
        context_mask: torch.Tensor | None = None,
        image_context: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """x (B, L, dim); e_slots (B, K+1, 6, dim) time modulation per time slot; runs: the layout's
        ``slot_runs`` (which tokens read which slot)."""
        e = (self.modulation[:, None] + e_slots.float()).unbind(dim=2)  # 6 x (B, K+1, dim)
        h = modulate(self.norm1(x), e[0], e[1], runs)
        x = x + gated(self.self_attn(h, cos, sin, ctx), e[2], runs)
        x = x + self.cross_attn(self.norm3(x), context, context_mask, image_context)
        return x + gated(self.ffn(modulate(self.norm2(x), e[3], e[4], runs)), e[5], runs)


def modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor, runs) -> torch.Tensor:
    """AdaLN ``x * (1 + scale) + shift`` with per-slot ``shift``/``scale`` (B, K+1, dim) broadcast over each run
    of ``x`` (B, L, dim) (float32 arithmetic, result in x's dtype)."""
    parts = [x[:, a:b].float() * (1 + scale[:, s, None]) + shift[:, s, None] for a, b, s in runs]
    return torch.cat(parts, dim=1).to(x.dtype)


def gated(y: torch.Tensor, gate: torch.Tensor, runs) -> torch.Tensor:
    """``y * gate`` with the per-slot gate (B, K+1, dim) broadcast over each run of ``y`` (B, L, dim)."""
    return torch.cat([y[:, a:b].float() * gate[:, s, None] for a, b, s in runs], dim=1).to(y.dtype)


class Head(nn.Module):
    """Wan output head: AdaLN (2-way) + linear to ``prod(patch) * out_dim`` per video token."""

    def __init__(self, dim: int, out_dim: int, patch: tuple[int, int, int], eps: float = 1e-6):
        super().__init__()
        self.norm = LayerNorm(dim, eps, elementwise_affine=False)
        self.head = nn.Linear(dim, math.prod(patch) * out_dim)
        self.modulation = nn.Parameter(torch.randn(1, 2, dim) / dim**0.5)

    def forward(self, x: torch.Tensor, e_slots: torch.Tensor, runs) -> torch.Tensor:
        """x (B, L, dim) video tokens; e_slots (B, K+1, dim) time embedding per slot; runs over x's tokens."""
        shift, scale = (self.modulation[:, None] + e_slots.float()[:, :, None]).unbind(dim=2)
        return self.head(modulate(self.norm(x), shift, scale, runs))


class MLPProj(nn.Module):
    """Wan's CLIP image-embedding projection (``img_emb.proj.{0,1,3,4}``)."""

    def __init__(self, in_dim: int, out_dim: int):
        super().__init__()
        self.proj = nn.Sequential(
            nn.LayerNorm(in_dim),
            nn.Linear(in_dim, in_dim),
            nn.GELU(),
            nn.Linear(in_dim, out_dim),
            nn.LayerNorm(out_dim),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x)


def run_blocks(blocks: nn.ModuleList, x: torch.Tensor, *args, checkpointing: bool = False, **kwargs) -> torch.Tensor:
    """Apply ``blocks`` in order; with ``checkpointing`` (and grad enabled) each block is recomputed in backward."""
    for block in blocks:
        if checkpointing and torch.is_grad_enabled():
            x = checkpoint(lambda x_, b=block: b(x_, *args, **kwargs), x, use_reentrant=False)
        else:
            x = block(x, *args, **kwargs)
    return x


def patchify(latents: torch.Tensor, patch: tuple[int, int, int]) -> torch.Tensor:
    """(B, C, F, H, W) -> (B, F' H' W', C * pt * ph * pw) tokens in (frame, row, col) order; the inverse of
    :func:`unpatchify`. (The input projection uses ``patch_embedding``, a Conv3d, on the latents directly.)"""
    b, c, f, h, w = latents.shape
    pt, ph, pw = patch
    x = latents.reshape(b, c, f // pt, pt, h // ph, ph, w // pw, pw)
    x = x.permute(0, 2, 4, 6, 1, 3, 5, 7)
    return x.reshape(b, (f // pt) * (h // ph) * (w // pw), c * pt * ph * pw)


def unpatchify(tokens: torch.Tensor, grid: tuple[int, int, int], channels: int, patch: tuple[int, int, int]):
    """Head output (B, F' H' W', prod(patch) * C) -> latents (B, C, F, H, W) (Wan's ``unpatchify`` order: the
    head's last dim is laid out (pt, ph, pw, C))."""
    b = tokens.shape[0]
    f, h, w = grid
    pt, ph, pw = patch
    x = tokens.reshape(b, f, h, w, pt, ph, pw, channels)
    x = x.permute(0, 7, 1, 4, 2, 5, 3, 6)
    return x.reshape(b, channels, f * pt, h * ph, w * pw)
