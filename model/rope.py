"""Rotary position embedding as Wan / DreamZero apply it: interleaved (even, odd) pairs of each head's channels.

Video tokens use a 3-D RoPE whose head_dim/2 frequency pairs are split (c - 2*(c//3), c//3, c//3) between the
frame, row and column positions (c = head_dim / 2; Wan's split d - 4(d//6), 2(d//6), 2(d//6)). Action (M, U) and
state (S) tokens use a 1-D RoPE over the full head width, from separate tables as DreamZero (``freqs_action``,
``freqs_state``), so a U step at index n has exactly M step n's phase.
"""

from __future__ import annotations

import torch

from model.layout import ROPE_ACTION, ROPE_STATE, ROPE_VIDEO


def rope_frequencies(head_dim: int, theta: float = 10000.0) -> torch.Tensor:
    """(head_dim/2,) angular frequencies 1 / theta^(2i / head_dim) of a 1-D RoPE over ``head_dim`` channels."""
    return 1.0 / theta ** (torch.arange(0, head_dim, 2, dtype=torch.float64) / head_dim)


def video_split(head_dim: int) -> tuple[int, int, int]:
    """Frequency pairs given to (frame, row, col) in the 3-D RoPE."""
    c = head_dim // 2
    return (c - 2 * (c // 3), c // 3, c // 3)


def token_angles(family: torch.Tensor, pos: torch.Tensor, head_dim: int, theta: float = 10000.0) -> torch.Tensor:
    """(L, head_dim/2) rotation angles in radians for tokens of the given RoPE ``family`` (L,) at ``pos`` (L, 3).

    Video: pair j of the frame part turns by ``pos[:,0] * f_j`` with frequencies of a ``2*n_f``-wide 1-D RoPE, and
    likewise rows and columns (Wan's ``rope_params(1024, d - 4(d//6))`` etc.); actions/state: ``pos[:,0] * f_j`` over
    the full width."""
    pos = pos.to(torch.float64)
    n_f, n_h, n_w = video_split(head_dim)
    video = torch.cat(
        [
            pos[:, :1] * rope_frequencies(2 * n_f, theta)[None],
            pos[:, 1:2] * rope_frequencies(2 * n_h, theta)[None],
            pos[:, 2:3] * rope_frequencies(2 * n_w, theta)[None],
        ],
        dim=1,
    )
    one_d = pos[:, :1] * rope_frequencies(head_dim, theta)[None]
    is_video = (family == ROPE_VIDEO)[:, None]
    assert bool(((family == ROPE_VIDEO) | (family == ROPE_ACTION) | (family == ROPE_STATE)).all())
    return torch.where(is_video, video, one_d)


def rope_cos_sin(angles: torch.Tensor, dtype: torch.dtype = torch.float32) -> tuple[torch.Tensor, torch.Tensor]:
    """cos and sin (L, head_dim/2) of ``angles``, cast to ``dtype``."""
    return angles.cos().to(dtype), angles.sin().to(dtype)


def apply_rope(x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    """Rotate interleaved channel pairs of ``x`` (B, L, heads, head_dim) by angles with cos/sin (L, head_dim/2).

    Computed in float32 (Wan uses float64 complex numbers; float32 differs by < 1e-6 relative)."""
    dtype = x.dtype
    x = x.float().reshape(*x.shape[:-1], -1, 2)
    c = cos.float()[None, :, None, :]
    s = sin.float()[None, :, None, :]
    real, imag = x[..., 0], x[..., 1]
    out = torch.stack([real * c - imag * s, real * s + imag * c], dim=-1)
    return out.flatten(-2).to(dtype)
