"""The structured token sequence of one sample, its RoPE positions, the native blockwise-causal mask and the CASA
selector (WAM_NOTES section 4; paper Eq. 5).

Sequence (modality-major, DreamZero-compatible)::

    [CTX clean latents (first frame + K blocks) | V noisy latents (K blocks) | M (K*A) | U (K*A) | S (K)]

Every token has a ``kind`` (CTX, V, M, U, S) and a ``block``. Blocks are numbered so that the native rules are
plain comparisons: the first clean frame is CTX block 0, clean block i (i = 1..K) is CTX block i, and the noisy
video / manipulation / UWBC / state tokens of prediction block i carry block i.

Native mask (True = may attend):
  CTX -> CTX if b_k <= b_q;  {V, M, U} -> CTX if b_k < b_q;  {V, M, U} -> {V, M, U, S} and S -> S within the block;
  the diagonal is always on (a fully masked row would give NaN).
CASA selector: ``(kind_q == U) & (kind_k == M) & (b_q == b_k)``.

Without cameras the sequence is M, U, S only; the "without UWBC" ablation still has a WBC stream (native commands);
the monolithic ablation has one action stream (kind M) and no U tokens, hence no CASA pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import torch


def _on_cpu(fn):
    """A cached property computed on the CPU even inside a ``torch.device(...)`` context (e.g. meta): layout ids
    are small index tensors that callers move to their device."""

    def wrapper(self):
        with torch.device("cpu"):
            return fn(self)

    wrapper.__name__, wrapper.__doc__ = fn.__name__, fn.__doc__
    return cached_property(wrapper)


CTX, V, M, U, S = 0, 1, 2, 3, 4
KIND_NAMES = ("CTX", "V", "M", "U", "S")

# RoPE families: 3-D video positions (f, h, w), 1-D action steps, 1-D state blocks.
ROPE_VIDEO, ROPE_ACTION, ROPE_STATE = 0, 1, 2


@dataclass(frozen=True)
class VideoGrid:
    """Token grid of one latent frame after patchify: ``h * w`` tokens per frame."""

    h: int
    w: int

    @property
    def tokens_per_frame(self) -> int:
        return self.h * self.w


@dataclass(frozen=True, eq=False)
class TokenLayout:
    """Token kinds, blocks and RoPE positions of one sample's sequence.

    Args:
        num_blocks: K prediction blocks.
        steps_per_block: A action steps per block (one M and one U token per step).
        video: the latent token grid per frame, or None for a sequence without video tokens.
        frames_per_block: latent frames per prediction block (the first latent frame is extra).
        has_uwbc: whether U tokens exist (False for the monolithic ablation).
    """

    num_blocks: int
    steps_per_block: int
    video: VideoGrid | None = None
    frames_per_block: int = 1
    has_uwbc: bool = True

    # ---- segment sizes -------------------------------------------------------------------------------------
    @property
    def horizon(self) -> int:
        return self.num_blocks * self.steps_per_block

    @property
    def num_ctx(self) -> int:
        if self.video is None:
            return 0
        return (1 + self.num_blocks * self.frames_per_block) * self.video.tokens_per_frame

    @property
    def num_video(self) -> int:
        if self.video is None:
            return 0
        return self.num_blocks * self.frames_per_block * self.video.tokens_per_frame

    @property
    def num_m(self) -> int:
        return self.horizon

    @property
    def num_u(self) -> int:
        return self.horizon if self.has_uwbc else 0

    @property
    def num_s(self) -> int:
        return self.num_blocks

    @property
    def length(self) -> int:
        return self.num_ctx + self.num_video + self.num_m + self.num_u + self.num_s

    def slice(self, kind: int) -> slice:
        """The contiguous range of ``kind``'s tokens in the sequence."""
        sizes = (self.num_ctx, self.num_video, self.num_m, self.num_u, self.num_s)
        start = sum(sizes[:kind])
        return slice(start, start + sizes[kind])

    # ---- per-token ids (L,) --------------------------------------------------------------------------------
    @_on_cpu
    def kind(self) -> torch.Tensor:
        """(L,) int64 token kind."""
        sizes = (self.num_ctx, self.num_video, self.num_m, self.num_u, self.num_s)
        return torch.cat([torch.full((n,), k, dtype=torch.long) for k, n in enumerate(sizes)])

    @_on_cpu
    def block(self) -> torch.Tensor:
        """(L,) int64 block id (CTX first frame 0, clean block i -> i; prediction blocks 1..K)."""
        parts = []
        if self.video is not None:
            tpf = self.video.tokens_per_frame
            ctx_frames = torch.cat([torch.zeros(1, dtype=torch.long), self._frame_block()])
            parts.append(ctx_frames.repeat_interleave(tpf))
            parts.append(self._frame_block().repeat_interleave(tpf))
        steps = torch.arange(1, self.num_blocks + 1).repeat_interleave(self.steps_per_block)
        parts.append(steps)
        if self.has_uwbc:
            parts.append(steps)
        parts.append(torch.arange(1, self.num_blocks + 1))
        return torch.cat(parts)

    def _frame_block(self) -> torch.Tensor:
        """Block id (1..K) of each latent frame after the first."""
        return torch.arange(1, self.num_blocks + 1).repeat_interleave(self.frames_per_block)

    @_on_cpu
    def time_slot(self) -> torch.Tensor:
        """(L,) int64 index into the per-sample flow times ``[0, sigma_1, ..., sigma_K]``: CTX reads slot 0 (clean,
        tau = 0), V/M/U of block b read slot b, S reads slot 0 (the state is an observation)."""
        slot = self.block.clone()
        slot[(self.kind == CTX) | (self.kind == S)] = 0
        return slot

    @_on_cpu
    def slot_runs(self) -> tuple[tuple[int, int, int], ...]:
        """Maximal runs ``(start, stop, slot)`` of consecutive tokens with the same time slot (2 + 3K runs with
        video): AdaLN modulation is applied per run by broadcasting, never materialised per token."""
        slots = self.time_slot.tolist()
        runs, start = [], 0
        for i in range(1, len(slots) + 1):
            if i == len(slots) or slots[i] != slots[start]:
                runs.append((start, i, slots[start]))
                start = i
        return tuple(runs)

    @_on_cpu
    def rope_family(self) -> torch.Tensor:
        """(L,) int64: ROPE_VIDEO for CTX/V, ROPE_ACTION for M/U, ROPE_STATE for S."""
        fam = torch.full((self.length,), ROPE_ACTION, dtype=torch.long)
        fam[(self.kind == CTX) | (self.kind == V)] = ROPE_VIDEO
        fam[self.kind == S] = ROPE_STATE
        return fam

    @_on_cpu
    def rope_pos(self) -> torch.Tensor:
        """(L, 3) int64 RoPE positions: video (frame, row, col); M and U (step, 0, 0) with U sharing M's step
        index (same time step, same phase); S (block - 1, 0, 0). Noisy frames take the positions of their clean
        counterparts."""
        parts = []
        if self.video is not None:
            g = self.video
            rows = torch.arange(g.h).repeat_interleave(g.w)
            cols = torch.arange(g.w).repeat(g.h)
            nf = 1 + self.num_blocks * self.frames_per_block

            def frames(indices: torch.Tensor) -> torch.Tensor:
                f = indices.repeat_interleave(g.tokens_per_frame)
                return torch.stack([f, rows.repeat(len(indices)), cols.repeat(len(indices))], dim=1)

            parts.append(frames(torch.arange(nf)))
            parts.append(frames(torch.arange(1, nf)))
        steps = torch.arange(self.horizon)
        zeros = torch.zeros_like(steps)
        step_pos = torch.stack([steps, zeros, zeros], dim=1)
        parts.append(step_pos)
        if self.has_uwbc:
            parts.append(step_pos)
        blocks = torch.arange(self.num_blocks)
        parts.append(torch.stack([blocks, torch.zeros_like(blocks), torch.zeros_like(blocks)], dim=1))
        return torch.cat(parts)

    # ---- masks ---------------------------------------------------------------------------------------------
    @_on_cpu
    def native_mask(self) -> torch.Tensor:
        """(L, L) bool, True where query row may attend key column (rules in the module docstring)."""
        return native_mask(self.kind, self.block)

    @_on_cpu
    def casa_selector(self) -> torch.Tensor:
        """(L, L) bool CASA selector S^{M->U}: U query, M key, same block."""
        return casa_selector(self.kind, self.block)

    @_on_cpu
    def u_rows(self) -> slice:
        """The U query rows (the only rows that carry the per-sample CASA bias)."""
        return self.slice(U)

    @_on_cpu
    def other_rows(self) -> torch.Tensor:
        """(L - num_u,) int64 indices of every row that is not a U query."""
        return torch.nonzero(self.kind != U).flatten()


def native_mask(kind: torch.Tensor, block: torch.Tensor) -> torch.Tensor:
    """Native blockwise-causal mask from per-token ``kind`` and ``block`` (L,) -> (L, L) bool."""
    kq, kk = kind[:, None], kind[None, :]
    bq, bk = block[:, None], block[None, :]
    noisy_q = (kq == V) | (kq == M) | (kq == U)
    ctx_ctx = (kq == CTX) & (kk == CTX) & (bk <= bq)
    noisy_ctx = noisy_q & (kk == CTX) & (bk < bq)
    in_block = noisy_q & (kk != CTX) & (bk == bq)
    state_state = (kq == S) & (kk == S) & (bk == bq)
    diagonal = torch.eye(len(kind), dtype=torch.bool)
    return ctx_ctx | noisy_ctx | in_block | state_state | diagonal


def casa_selector(kind: torch.Tensor, block: torch.Tensor) -> torch.Tensor:
    """CASA selector (L, L) bool: U query row, M key column, same block."""
    return (kind[:, None] == U) & (kind[None, :] == M) & (block[:, None] == block[None, :])
