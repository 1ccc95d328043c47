"""Self-attention with the native mask and CASA (paper Eq. 5), q/k RMSNorm, RoPE, text cross-attention."""

from __future__ import annotations

import math
import os

import pytest
import torch
import torch.nn.functional as F

from model import attention as attn_mod
from model.attention import (
    HAS_FLEX,
    AttentionContext,
    CrossAttention,
    RMSNorm,
    SelfAttention,
    casa_float_mask,
    full_mask_attention,
    masked_attention,
)
from model.layout import M, TokenLayout, U, VideoGrid
from model.rope import apply_rope, rope_cos_sin, token_angles, video_split

LAYOUT = TokenLayout(num_blocks=2, steps_per_block=3, video=VideoGrid(1, 2), frames_per_block=1)


def _qkv(batch=3, heads=2, d=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    shape = (batch, heads, LAYOUT.length, d)
    return (torch.randn(shape, generator=g) for _ in range(3))


def _ctx(gate, beta, layout=LAYOUT, backend="sdpa"):
    return AttentionContext.build(layout, torch.tensor(gate, dtype=torch.float32), beta, backend=backend)


def _u_to_m_mass(q, k, ctx):
    """Attention probability mass from U queries to the same block's M keys (mean over U rows), per sample."""
    logits = q[:, :, LAYOUT.u_rows] @ k.transpose(-1, -2) / math.sqrt(q.shape[-1])
    probs = torch.softmax(logits + casa_float_mask(ctx, q.dtype), dim=-1)
    sel = LAYOUT.casa_selector[LAYOUT.u_rows]
    return (probs * sel).sum(-1).mean(dim=(1, 2))


def test_split_equals_full_mask_computation_values_and_gradients():
    q, k, v = (t.requires_grad_(True) for t in _qkv())
    ctx = _ctx([0.0, 0.5, 1.0], beta=2.0)
    out = masked_attention(q, k, v, ctx)
    ref = full_mask_attention(q, k, v, ctx)
    torch.testing.assert_close(out, ref, atol=1e-6, rtol=1e-6)
    grads = torch.autograd.grad(out.square().sum(), (q, k, v))
    grads_ref = torch.autograd.grad(ref.square().sum(), (q, k, v))
    for a, b in zip(grads, grads_ref):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
    # U rows equal a manual softmax with the additive mask (paper Eq. 5)
    logits = q[:, :, LAYOUT.u_rows] @ k.transpose(-1, -2) / math.sqrt(q.shape[-1])
    manual = torch.softmax(logits + casa_float_mask(ctx, q.dtype), -1) @ v
    torch.testing.assert_close(out[:, :, LAYOUT.u_rows], manual, atol=1e-6, rtol=1e-6)


def test_casa_bias_is_only_materialised_for_u_rows(monkeypatch):
    """No attention mask of B * L^2 elements is built: the per-sample mask covers the U query rows only."""
    seen = []
    real = F.scaled_dot_product_attention

    def spy(q, k, v, attn_mask=None, **kw):
        seen.append(tuple(attn_mask.shape))
        return real(q, k, v, attn_mask=attn_mask, **kw)

    monkeypatch.setattr(attn_mod.F, "scaled_dot_product_attention", spy)
    q, k, v = _qkv(batch=4)
    masked_attention(q, k, v, _ctx([0.1, 0.2, 0.3, 0.4], beta=2.0))
    length, lu = LAYOUT.length, LAYOUT.num_u
    assert seen == [(length - lu, length), (4, 1, lu, length)]
    assert all(math.prod(s) < 4 * length * length for s in seen)


def test_u_to_m_mass_grows_monotonically_with_gate_and_is_unchanged_at_beta_zero():
    q, k, v = _qkv(batch=5)
    gates = [0.0, 0.25, 0.5, 0.75, 1.0]
    mass = _u_to_m_mass(q[:1].expand(5, -1, -1, -1), k[:1].expand(5, -1, -1, -1), _ctx(gates, beta=2.0))
    assert torch.all(mass[1:] > mass[:-1]), mass
    # beta = 0: the gate changes nothing (exactly), and the result equals the native mask alone
    qs, ks, vs = (t[:1].expand(5, -1, -1, -1) for t in (q, k, v))
    out0 = masked_attention(qs, ks, vs, _ctx(gates, beta=0.0))
    assert all(torch.equal(out0[0], out0[i]) for i in range(5))
    native = F.scaled_dot_product_attention(qs, ks, vs, attn_mask=LAYOUT.native_mask)
    assert torch.equal(out0, native)
    # g = 0 with beta > 0 equals beta = 0 (the bias is beta * g)
    outg0 = masked_attention(qs, ks, vs, _ctx([0.0] * 5, beta=2.0))
    torch.testing.assert_close(outg0, native, atol=1e-6, rtol=1e-6)
    # only U rows move with the gate
    out1 = masked_attention(qs, ks, vs, _ctx(gates, beta=2.0))
    rows = torch.zeros(LAYOUT.length, dtype=torch.bool)
    rows[LAYOUT.u_rows] = True
    assert torch.equal(out1[:, :, ~rows], native[:, :, ~rows])
    assert not torch.allclose(out1[-1, :, rows], native[-1, :, rows])


def test_masked_keys_have_no_influence():
    """Perturbing keys/values a query may not see leaves its output unchanged (here: M block 1 vs block 2)."""
    q, k, v = _qkv(batch=2)
    ctx = _ctx([1.0, 1.0], beta=3.0)
    out = masked_attention(q, k, v, ctx)
    m = LAYOUT.slice(M)
    block2 = slice(m.start + 3, m.stop)
    k2, v2 = k.clone(), v.clone()
    k2[:, :, block2] += 5.0
    v2[:, :, block2] -= 7.0
    out2 = masked_attention(q, k2, v2, ctx)
    first_m = slice(m.start, m.start + 3)
    first_u = slice(LAYOUT.slice(U).start, LAYOUT.slice(U).start + 3)
    assert torch.equal(out[:, :, first_m], out2[:, :, first_m])
    torch.testing.assert_close(out[:, :, first_u], out2[:, :, first_u], atol=0, rtol=0)


# FlexAttention's first call traces its score_mod (several seconds on a CPU): run where CUDA is, or on request.
FLEX_ON_REQUEST = os.environ.get("WBDATA_FLEX_TEST") == "1"


@pytest.mark.skipif(not HAS_FLEX, reason="FlexAttention not in this torch build")
@pytest.mark.skipif(not (torch.cuda.is_available() or FLEX_ON_REQUEST), reason="set WBDATA_FLEX_TEST=1 on a CPU")
def test_flex_attention_matches_sdpa():
    device = "cuda" if torch.cuda.is_available() else "cpu"
    q, k, v = (t.to(device) for t in _qkv(batch=2, d=16))
    gate = torch.tensor([0.3, 1.0], device=device)
    flex = masked_attention(q, k, v, AttentionContext.build(LAYOUT, gate, 2.0, backend="flex"))
    ref = masked_attention(q, k, v, AttentionContext.build(LAYOUT, gate, 2.0))
    torch.testing.assert_close(flex, ref, atol=1e-5, rtol=1e-5)


def test_rmsnorm_known_answer():
    norm = RMSNorm(4, eps=0.0)
    x = torch.tensor([[3.0, -3.0, 3.0, -3.0]])
    torch.testing.assert_close(norm(x), torch.tensor([[1.0, -1.0, 1.0, -1.0]]))


def test_rope_is_relative_and_u_shares_m_phase():
    d = 12
    layout = TokenLayout(num_blocks=2, steps_per_block=4)
    cos, sin = rope_cos_sin(token_angles(layout.rope_family, layout.rope_pos, d))
    g = torch.Generator().manual_seed(1)
    q, k = torch.randn(1, 1, 1, d, generator=g), torch.randn(1, 1, 1, d, generator=g)
    L = layout.length
    qr = apply_rope(q.expand(1, L, 1, d), cos, sin)[0, :, 0]
    kr = apply_rope(k.expand(1, L, 1, d), cos, sin)[0, :, 0]
    m, u = layout.slice(M), layout.slice(U)
    # same phase for U step n and M step n
    torch.testing.assert_close(qr[u], qr[m])
    # the score depends only on the step difference: (step 1, step 3) == (step 4, step 6)
    torch.testing.assert_close(qr[m.start + 1] @ kr[m.start + 3], qr[m.start + 4] @ kr[m.start + 6])
    assert video_split(128) == (22, 21, 21)  # Wan: d - 4(d//6) = 44 channels for frames, 42 for rows and cols
    # rotation preserves the norm
    torch.testing.assert_close(qr.norm(dim=-1), q.norm().expand(L), rtol=1e-5, atol=1e-5)


def test_self_attention_uses_wan_names_and_shapes():
    sa = SelfAttention(16, 2)
    assert {n.split(".")[0] for n, _ in sa.named_parameters()} == {"q", "k", "v", "o", "norm_q", "norm_k"}
    layout = TokenLayout(num_blocks=2, steps_per_block=2)
    cos, sin = rope_cos_sin(token_angles(layout.rope_family, layout.rope_pos, 8))
    x = torch.randn(2, layout.length, 16)
    y = sa(x, cos, sin, AttentionContext.build(layout, torch.tensor([0.0, 1.0]), 1.0))
    assert y.shape == x.shape and torch.isfinite(y).all()


def test_cross_attention_ignores_padded_text_tokens():
    ca = CrossAttention(16, 2, image_branch=True)
    assert {"k_img", "v_img", "norm_k_img"} <= {n.split(".")[0] for n, _ in ca.named_parameters()}
    g = torch.Generator().manual_seed(2)
    x, ctx = torch.randn(1, 5, 16, generator=g), torch.randn(1, 4, 16, generator=g)
    mask = torch.tensor([[True, True, False, False]])
    y = ca(x, ctx, mask)
    ctx2 = ctx.clone()
    ctx2[:, 2:] = 100.0
    torch.testing.assert_close(ca(x, ctx2, mask), y)
    torch.testing.assert_close(y, ca(x, ctx[:, :2]))
