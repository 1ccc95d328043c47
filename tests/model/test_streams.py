"""Encoders and decoders of the M, U and S streams (model/streams.py)."""

from __future__ import annotations

import pytest
import torch

from model.streams import ActionEncoder, CategoryLinear, CategoryMLP, UwbcEncoder, pad_last


def test_category_linear_is_x_w_plus_b_with_dreamzero_names():
    lin = CategoryLinear(3, 2)
    assert set(lin.state_dict()) == {"W", "b"} and lin.W.shape == (1, 3, 2) and lin.b.shape == (1, 2)
    x = torch.randn(4, 5, 3)
    torch.testing.assert_close(lin(x), x @ lin.W[0] + lin.b[0])
    assert set(ActionEncoder(32, 8).state_dict()) == {f"W{i}.{p}" for i in (1, 2, 3) for p in ("W", "b")}
    assert set(CategoryMLP(8, 4, 32).state_dict()) == {f"layer{i}.{p}" for i in (1, 2) for p in ("W", "b")}


def test_uwbc_encoder_ignores_masked_values_but_not_the_mask():
    torch.manual_seed(0)
    enc = UwbcEncoder(56, 16)
    u = torch.randn(2, 4, 56)
    mask = torch.rand(2, 4, 56) > 0.5
    t = torch.full((2, 4), 500.0)
    out = enc(u, mask, t)
    garbage = torch.where(mask, u, torch.full_like(u, 1e6))
    torch.testing.assert_close(enc(garbage, mask, t), out, rtol=0, atol=0)
    # a masked field and an active field of value 0 are distinguishable
    zero_u = torch.where(mask, u, torch.zeros_like(u))
    mask2 = mask.clone()
    mask2[0, 0, ~mask[0, 0]] = True
    assert not torch.allclose(enc(zero_u, mask2, t)[0, 0], out[0, 0])
    # the flow time enters the encoding
    assert not torch.allclose(enc(u, mask, t + 100.0), out)


def test_gradient_of_masked_uwbc_inputs_is_exactly_zero():
    enc = UwbcEncoder(56, 16)
    u = torch.randn(2, 4, 56, requires_grad=True)
    mask = torch.rand(2, 4, 56) > 0.5
    enc(u, mask, torch.zeros(2, 4)).square().sum().backward()
    assert torch.all(u.grad[~mask] == 0) and torch.any(u.grad[mask] != 0)


def test_pad_last_refuses_wider_inputs():
    assert pad_last(torch.ones(2, 3), 5, "state").tolist() == [[1, 1, 1, 0, 0]] * 2
    with pytest.raises(ValueError, match="state: width 6 exceeds the model's 5"):
        pad_last(torch.ones(2, 6), 5, "state")
