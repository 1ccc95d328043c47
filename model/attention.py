"""Self-attention with q/k RMSNorm, RoPE, the native mask and CASA; text (and optional image) cross-attention.

CASA (paper Eq. 5) adds ``beta * g_b * S[q, k]`` to the logits, with S non-zero only on U query rows. The
per-sample bias therefore touches only those rows: :func:`masked_attention` runs every other row with the shared
boolean native mask (L_other x L, no batch dimension) and the U rows with a float mask of shape (B, 1, L_U, L).
Memory for the bias is O(B * L_U * L), not O(B * L^2). :func:`full_mask_attention` is the reference computation
with the full (B, 1, L, L) float mask; the tests prove both agree.

Backends: PyTorch SDPA (CPU and GPU) or FlexAttention (``torch.nn.attention.flex_attention``) with
``score_mod = s + beta * g[b] * sel[q, k]`` and the native mask as ``mask_mod``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from model.layout import TokenLayout
from model.rope import apply_rope

try:  # FlexAttention (torch >= 2.5); optional
    from torch.nn.attention.flex_attention import create_block_mask, flex_attention

    HAS_FLEX = True
except ImportError:  # pragma: no cover - depends on the torch build
    HAS_FLEX = False


class RMSNorm(nn.Module):
    """Wan's RMSNorm: ``x / sqrt(mean(x^2) + eps) * weight`` computed in float32, over the last dim."""

    def __init__(self, dim: int, eps: float = 1e-6):
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = x.float() * torch.rsqrt(x.float().pow(2).mean(dim=-1, keepdim=True) + self.eps)
        return y.to(x.dtype) * self.weight


@dataclass
class AttentionContext:
    """What every self-attention layer of one forward pass needs: the layout's masks on the right device, the
    per-sample gate ``gate`` (B,) in [0, 1], the CASA strength ``beta``, and the backend."""

    layout: TokenLayout
    gate: torch.Tensor
    beta: float
    backend: str = "sdpa"
    mask_fill: float = -1e4
    native: torch.Tensor | None = None  # (L, L) bool on device
    other_rows: torch.Tensor | None = None  # (L - L_U,) int64 on device
    u_allow: torch.Tensor | None = None  # (L_U, L) bool
    u_sel: torch.Tensor | None = None  # (L_U, L) float

    @classmethod
    def build(
        cls,
        layout: TokenLayout,
        gate: torch.Tensor,
        beta: float,
        *,
        backend: str = "sdpa",
        mask_fill: float = -1e4,
    ) -> AttentionContext:
        device = gate.device
        rows = layout.u_rows
        return cls(
            layout=layout,
            gate=gate,
            beta=float(beta),
            backend=resolve_backend(backend, device),
            mask_fill=mask_fill,
            native=layout.native_mask.to(device),
            other_rows=layout.other_rows.to(device),
            u_allow=layout.native_mask[rows].to(device),
            u_sel=layout.casa_selector[rows].to(device=device, dtype=torch.float32),
        )

    @property
    def casa_active(self) -> bool:
        """Whether any logit gets a bias (beta > 0 and the sequence has U tokens)."""
        return self.beta != 0.0 and self.layout.num_u > 0


def resolve_backend(backend: str, device: torch.device) -> str:
    """``auto`` -> ``flex`` on CUDA when FlexAttention imports, else ``sdpa``."""
    if backend == "auto":
        return "flex" if HAS_FLEX and device.type == "cuda" else "sdpa"
    if backend == "flex" and not HAS_FLEX:
        raise RuntimeError("attention_backend 'flex' requested but torch.nn.attention.flex_attention is missing")
    return backend


def _fill(dtype: torch.dtype, mask_fill: float) -> float:
    """-inf in float32/64 (exact masking); the finite ``mask_fill`` in half precision."""
    return float("-inf") if dtype in (torch.float32, torch.float64) else mask_fill


def casa_float_mask(ctx: AttentionContext, dtype: torch.dtype) -> torch.Tensor:
    """(B, 1, L_U, L) additive mask of the U query rows: native disallowed -> fill, CASA bias beta*g on the
    selected U->M pairs."""
    bias = ctx.beta * ctx.gate.to(torch.float32).view(-1, 1, 1, 1) * ctx.u_sel[None, None]
    fill = torch.full_like(bias, _fill(dtype, ctx.mask_fill))
    return torch.where(ctx.u_allow[None, None], bias, fill).to(dtype)


def full_float_mask(ctx: AttentionContext, dtype: torch.dtype) -> torch.Tensor:
    """Reference (B, 1, L, L) additive mask: native mask + beta * g * S (paper Eq. 5). O(B L^2) memory."""
    layout = ctx.layout
    sel = layout.casa_selector.to(ctx.gate.device, torch.float32)
    bias = ctx.beta * ctx.gate.to(torch.float32).view(-1, 1, 1, 1) * sel[None, None]
    fill = torch.full_like(bias, _fill(dtype, ctx.mask_fill))
    return torch.where(ctx.native[None, None], bias, fill).to(dtype)


def full_mask_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, ctx: AttentionContext) -> torch.Tensor:
    """Reference attention of (B, heads, L, d) q/k/v with the full per-sample float mask."""
    return F.scaled_dot_product_attention(q, k, v, attn_mask=full_float_mask(ctx, q.dtype))


def masked_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, ctx: AttentionContext) -> torch.Tensor:
    """Attention of (B, heads, L, d) q/k/v under the native mask plus CASA, the bias only on U query rows."""
    if ctx.backend == "flex":
        return _flex_attention(q, k, v, ctx)
    if not ctx.casa_active:
        return F.scaled_dot_product_attention(q, k, v, attn_mask=ctx.native)
    rows, other = ctx.layout.u_rows, ctx.other_rows
    y_other = F.scaled_dot_product_attention(q[:, :, other], k, v, attn_mask=ctx.native[other])
    y_u = F.scaled_dot_product_attention(q[:, :, rows], k, v, attn_mask=casa_float_mask(ctx, q.dtype))
    out = y_other.new_empty((*q.shape[:-1], v.shape[-1]))  # the dtype SDPA chose (autocast may differ from q's)
    out[:, :, other] = y_other
    out[:, :, rows] = y_u.to(y_other.dtype)
    return out


def _flex_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, ctx: AttentionContext) -> torch.Tensor:
    """FlexAttention with ``score_mod = native ? s + beta * g[b] * sel[q, k] : -inf``. On CUDA the native mask is
    also given as a block mask (skips fully masked tiles); on CPU building one costs seconds, so only the
    score_mod masks there (same result)."""
    native = ctx.native
    length = native.shape[0]
    sel = ctx.layout.casa_selector.to(q.device)
    bias = (ctx.beta * ctx.gate.to(torch.float32)).to(q.device)
    neg_inf = torch.tensor(float("-inf"), device=q.device)

    def score_mod(score, b, h, q_idx, kv_idx):
        biased = score + torch.where(sel[q_idx, kv_idx], bias[b], 0.0).to(score.dtype)
        return torch.where(native[q_idx, kv_idx], biased, neg_inf.to(score.dtype))

    block_mask = None
    if q.device.type == "cuda":

        def mask_mod(b, h, q_idx, kv_idx):
            return native[q_idx, kv_idx]

        block_mask = create_block_mask(mask_mod, None, None, length, length, device=q.device)
    return _flex_kernel(q.device)(q, k, v, score_mod=score_mod, block_mask=block_mask)


_COMPILED_FLEX = []


def _flex_kernel(device: torch.device):
    """flex_attention, compiled on CUDA (the eager version materialises the full score matrix). The CUDA path
    has not been run in this repository's tests (no GPU in CI); the CPU path is tested against SDPA."""
    if device.type != "cuda":
        return flex_attention
    if not _COMPILED_FLEX:
        _COMPILED_FLEX.append(torch.compile(flex_attention, dynamic=False))
    return _COMPILED_FLEX[0]


class WanProjections(nn.Module):
    """The projections every Wan attention layer has, under Wan's state-dict names: ``q``, ``k``, ``v``, ``o``
    (dim -> dim) and the q/k RMSNorms ``norm_q``, ``norm_k`` (identity without ``qk_norm``)."""

    def __init__(self, dim: int, num_heads: int, qk_norm: bool = True, eps: float = 1e-6):
        super().__init__()
        self.num_heads = num_heads
        self.head_dim = dim // num_heads
        self.q = nn.Linear(dim, dim)
        self.k = nn.Linear(dim, dim)
        self.v = nn.Linear(dim, dim)
        self.o = nn.Linear(dim, dim)
        self.norm_q = RMSNorm(dim, eps) if qk_norm else nn.Identity()
        self.norm_k = RMSNorm(dim, eps) if qk_norm else nn.Identity()


class SelfAttention(WanProjections):
    """Wan self-attention (``q``, ``k``, ``v``, ``o``, ``norm_q``, ``norm_k``) with RoPE and the WAM mask."""

    def qkv(self, x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor):
        """q, k, v as (B, heads, L, head_dim) after qk-norm and RoPE."""
        b, length, _ = x.shape
        shape = (b, length, self.num_heads, self.head_dim)
        q = apply_rope(self.norm_q(self.q(x)).view(shape), cos, sin)
        k = apply_rope(self.norm_k(self.k(x)).view(shape), cos, sin)
        v = self.v(x).view(shape)
        return q.transpose(1, 2), k.transpose(1, 2), v.transpose(1, 2)

    def forward(self, x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor, ctx: AttentionContext) -> torch.Tensor:
        """x (B, L, dim) -> (B, L, dim)."""
        q, k, v = self.qkv(x, cos, sin)
        y = masked_attention(q, k, v, ctx)
        return self.o(y.transpose(1, 2).flatten(2))


class CrossAttention(WanProjections):
    """Wan text cross-attention (``q``, ``k``, ``v``, ``o``, ``norm_q``, ``norm_k``); with ``image_dim`` > 0 also
    Wan's I2V image branch (``k_img``, ``v_img``, ``norm_k_img``) over CLIP tokens already projected to ``dim``."""

    def __init__(self, dim: int, num_heads: int, qk_norm: bool = True, eps: float = 1e-6, image_branch: bool = False):
        super().__init__(dim, num_heads, qk_norm, eps)
        self.image_branch = image_branch
        if image_branch:
            self.k_img = nn.Linear(dim, dim)
            self.v_img = nn.Linear(dim, dim)
            self.norm_k_img = RMSNorm(dim, eps) if qk_norm else nn.Identity()

    def _heads(self, x: torch.Tensor) -> torch.Tensor:
        return x.view(x.shape[0], x.shape[1], self.num_heads, self.head_dim).transpose(1, 2)

    def forward(
        self,
        x: torch.Tensor,
        context: torch.Tensor,
        context_mask: torch.Tensor | None = None,
        image_context: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """x (B, L, dim) attends to ``context`` (B, Lt, dim) (``context_mask`` (B, Lt) bool, True = real token)
        and, with the image branch, to ``image_context`` (B, Li, dim)."""
        q = self._heads(self.norm_q(self.q(x)))
        k = self._heads(self.norm_k(self.k(context)))
        v = self._heads(self.v(context))
        mask = None if context_mask is None else context_mask[:, None, None, :]
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        if self.image_branch and image_context is not None:
            k_img = self._heads(self.norm_k_img(self.k_img(image_context)))
            v_img = self._heads(self.v_img(image_context))
            y = y + F.scaled_dot_product_attention(q, k_img, v_img)
        return self.o(y.transpose(1, 2).flatten(2))
