"""The Wan-style AdaLN DiT block, head, time embedding, (un)patchify and gradient checkpointing (model/dit.py)."""

from __future__ import annotations

import torch

from model.attention import AttentionContext
from model.dit import DiTBlock, Head, gated, modulate, patchify, run_blocks, sinusoidal_embedding_1d, unpatchify
from model.layout import TokenLayout, VideoGrid
from model.rope import rope_cos_sin, token_angles

WAN_BLOCK_NAMES = {
    "modulation",
    "self_attn.q.weight", "self_attn.q.bias", "self_attn.k.weight", "self_attn.k.bias",
    "self_attn.v.weight", "self_attn.v.bias", "self_attn.o.weight", "self_attn.o.bias",
    "self_attn.norm_q.weight", "self_attn.norm_k.weight",
    "norm3.weight", "norm3.bias",
    "cross_attn.q.weight", "cross_attn.q.bias", "cross_attn.k.weight", "cross_attn.k.bias",
    "cross_attn.v.weight", "cross_attn.v.bias", "cross_attn.o.weight", "cross_attn.o.bias",
    "cross_attn.norm_q.weight", "cross_attn.norm_k.weight",
    "ffn.0.weight", "ffn.0.bias", "ffn.2.weight", "ffn.2.bias",
}  # fmt: skip


def _inputs(layout, dim=16, heads=2, batch=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(batch, layout.length, dim, generator=g)
    e_slots = torch.randn(batch, layout.num_blocks + 1, 6, dim, generator=g) * 0.1
    cos, sin = rope_cos_sin(token_angles(layout.rope_family, layout.rope_pos, dim // heads))
    ctx = AttentionContext.build(layout, torch.tensor([0.5] * batch), 1.0)
    text = torch.randn(batch, 3, dim, generator=g)
    return x, e_slots, layout.slot_runs, cos, sin, ctx, text


def test_block_has_wan_state_dict_names():
    assert set(DiTBlock(16, 32, 2).state_dict()) == WAN_BLOCK_NAMES
    head = Head(16, 4, (1, 2, 2))
    assert set(head.state_dict()) == {"head.weight", "head.bias", "modulation"}
    assert head.head.out_features == 16


def test_block_time_modulation_is_per_token_slot():
    """Changing block 2's time embedding (slot 2) changes exactly block 2's M and U tokens: not block 1's (they
    cannot see block 2) and not the state tokens (slot 0, they see only themselves)."""
    layout = TokenLayout(num_blocks=2, steps_per_block=2)
    block = DiTBlock(16, 32, 2)
    x, e, slot, cos, sin, ctx, text = _inputs(layout)
    y = block(x, e, slot, cos, sin, ctx, text)
    e2 = e.clone()
    e2[:, 2] += 1.0
    y2 = block(x, e2, slot, cos, sin, ctx, text)
    changed = (y2 - y).abs().amax(dim=(0, 2)) > 0
    assert changed.tolist() == (layout.time_slot == 2).tolist()


def test_gradient_checkpointing_gives_the_same_values_and_gradients():
    layout = TokenLayout(num_blocks=2, steps_per_block=2)
    torch.manual_seed(0)
    blocks = torch.nn.ModuleList(DiTBlock(16, 32, 2) for _ in range(2))
    x, e, slot, cos, sin, ctx, text = _inputs(layout)
    outs, grads = [], []
    for ckpt in (False, True):
        blocks.zero_grad()
        out = run_blocks(blocks, x, e, slot, cos, sin, ctx, text, checkpointing=ckpt)
        out.square().sum().backward()
        outs.append(out.detach())
        grads.append([p.grad.clone() for p in blocks.parameters()])
    torch.testing.assert_close(outs[0], outs[1], rtol=0, atol=0)
    for a, b in zip(*grads):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def test_run_modulation_equals_per_token_modulation():
    layout = TokenLayout(num_blocks=3, steps_per_block=2, video=VideoGrid(1, 2), frames_per_block=2)
    assert len(layout.slot_runs) == 2 + 3 * 3
    g = torch.Generator().manual_seed(3)
    x = torch.randn(2, layout.length, 8, generator=g)
    shift, scale = torch.randn(2, 4, 8, generator=g), torch.randn(2, 4, 8, generator=g)
    slot = layout.time_slot
    expected = x * (1 + scale[:, slot]) + shift[:, slot]
    torch.testing.assert_close(modulate(x, shift, scale, layout.slot_runs), expected)
    torch.testing.assert_close(gated(x, scale, layout.slot_runs), x * scale[:, slot])


def test_sinusoidal_embedding_known_answer():
    emb = sinusoidal_embedding_1d(8, torch.tensor([0.0, 1.0]))
    assert emb.shape == (2, 8)
    torch.testing.assert_close(emb[0], torch.tensor([1.0] * 4 + [0.0] * 4))
    freqs = 10000.0 ** (-torch.arange(4) / 4)
    torch.testing.assert_close(emb[1], torch.cat([torch.cos(freqs), torch.sin(freqs)]))


def test_unpatchify_inverts_patchify_in_wan_order():
    lat = torch.randn(2, 3, 2, 4, 6)
    tokens = patchify(lat, (1, 2, 2))
    assert tokens.shape == (2, 2 * 2 * 3, 12)
    # patchify's channel order is (C, pt, ph, pw); the head's is (pt, ph, pw, C) as Wan: permute to compare
    head_tokens = tokens.reshape(2, 12, 3, 1, 2, 2).permute(0, 1, 3, 4, 5, 2).reshape(2, 12, 12)
    torch.testing.assert_close(unpatchify(head_tokens, (2, 2, 3), 3, (1, 2, 2)), lat, rtol=0, atol=0)
