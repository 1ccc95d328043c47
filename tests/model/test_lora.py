"""model/lora.py: peft LoRA r=4, alpha=4 on Wan-named projections; frozen base, zero-init B, LoRA-only state dict,
merge; on a small Wan-named module and on the real tiny-cpu WholeBodyWAM."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from model.lora import (
    apply_lora,
    load_partial_state_dict,
    lora_state_dict,
    lora_target_names,
    merge_lora,
    trainable_state_dict,
)


class Attn(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.q, self.k, self.v, self.o = (nn.Linear(dim, dim) for _ in range(4))

    def forward(self, x):
        a = torch.softmax(self.q(x) @ self.k(x).transpose(-1, -2) / x.shape[-1] ** 0.5, dim=-1)
        return self.o(a @ self.v(x))


class Block(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.self_attn, self.cross_attn = Attn(dim), Attn(dim)
        self.ffn = nn.Sequential(nn.Linear(dim, 2 * dim), nn.GELU(approximate="tanh"), nn.Linear(2 * dim, dim))

    def forward(self, x):
        x = x + self.self_attn(x)
        x = x + self.cross_attn(x)
        return x + self.ffn(x)


class WanLike(nn.Module):
    """Wan's module names: blocks.N.{self_attn,cross_attn}.{q,k,v,o}, blocks.N.ffn.{0,2}; a base embedding
    (text_embedding.0, also a Linear named like a target suffix '0') and a new head."""

    def __init__(self, dim=16, layers=2):
        super().__init__()
        self.text_embedding = nn.Sequential(nn.Linear(dim, dim))
        self.blocks = nn.ModuleList(Block(dim) for _ in range(layers))
        self.action_decoder = nn.Linear(dim, 4)

    def forward(self, x):
        x = self.text_embedding(x)
        for block in self.blocks:
            x = block(x)
        return self.action_decoder(x)


def test_targets_are_the_wan_projections_only():
    names = lora_target_names(WanLike(layers=2))
    assert len(names) == 2 * (4 + 4 + 2)
    assert "blocks.0.self_attn.q" in names and "blocks.1.cross_attn.o" in names
    assert "blocks.0.ffn.0" in names and "blocks.0.ffn.2" in names
    assert "text_embedding.0" not in names and "action_decoder" not in names


def test_apply_lora_freezes_the_base_and_keeps_the_output():
    torch.manual_seed(0)
    model = WanLike()
    x = torch.randn(3, 5, 16)
    before = model(x)
    base = {n: p.detach().clone() for n, p in model.named_parameters()}
    apply_lora(model, rank=4, alpha=4)
    torch.testing.assert_close(model(x), before, atol=0, rtol=0)  # B = 0: exactly unchanged
    trainable = {n for n, p in model.named_parameters() if p.requires_grad}
    lora = set(lora_state_dict(model))
    assert lora and all(".lora_A.default." in n or ".lora_B.default." in n for n in lora)
    assert len(lora) == 2 * 20  # A and B for each of the 20 adapted layers
    assert trainable == lora | {"action_decoder.weight", "action_decoder.bias"}
    for name, p in model.named_parameters():
        if ".lora_B." in name:
            assert bool((p == 0).all()), name
        if ".lora_A." in name:
            assert p.shape[0] == 4 and bool((p != 0).any()), name
    # The base weights are the original ones under .base_layer.
    torch.testing.assert_close(dict(model.named_parameters())["blocks.0.self_attn.q.base_layer.weight"],
                               base["blocks.0.self_attn.q.weight"])  # fmt: skip
    # One optimiser step moves only the trainable parameters.
    opt = torch.optim.SGD([p for p in model.parameters() if p.requires_grad], lr=0.1)
    model(x).pow(2).mean().backward()
    assert all(p.grad is None for p in model.parameters() if not p.requires_grad)
    opt.step()
    after = dict(model.named_parameters())
    torch.testing.assert_close(after["text_embedding.0.weight"], base["text_embedding.0.weight"], atol=0, rtol=0)
    assert not torch.equal(after["action_decoder.weight"], base["action_decoder.weight"])
    assert not torch.equal(after["blocks.0.ffn.2.lora_B.default.weight"], torch.zeros(16, 4))


def _perturb_lora(model, seed=1):
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if ".lora_B." in name:
                p.copy_(torch.randn(p.shape, generator=g) * 0.1)


def test_lora_state_dict_round_trip_and_merge():
    torch.manual_seed(0)
    model = apply_lora(WanLike())
    _perturb_lora(model)
    x = torch.randn(2, 5, 16)
    adapted = model(x)
    state = trainable_state_dict(model)
    # A fresh base with the same seed plus the saved trainable state reproduces the adapted model.
    torch.manual_seed(0)
    other = apply_lora(WanLike())
    assert not torch.allclose(other(x), adapted)
    load_partial_state_dict(other, state)
    torch.testing.assert_close(other(x), adapted, atol=0, rtol=0)
    with pytest.raises(KeyError, match="not a parameter"):
        load_partial_state_dict(other, {"nope.weight": torch.zeros(1)})
    # Merging: same outputs, plain Linear layers, the original parameter names, W' = W + (alpha / r) B A.
    q = model.blocks[0].self_attn.q
    expected_w = q.base_layer.weight + (4 / 4) * q.lora_B["default"].weight @ q.lora_A["default"].weight
    merge_lora(model)
    torch.testing.assert_close(model(x), adapted, atol=1e-6, rtol=1e-5)
    assert type(model.blocks[0].self_attn.q) is nn.Linear
    assert not any("lora" in n or "base_layer" in n for n, _ in model.named_parameters())
    torch.testing.assert_close(model.blocks[0].self_attn.q.weight, expected_w.detach())
    assert set(dict(model.named_parameters())) == set(dict(WanLike().named_parameters()))


def test_lora_on_the_tiny_wholebody_wam():
    from tests.model.batches import make_batch, tiny_model

    model = tiny_model(seed=0)
    batch = make_batch(model.config, batch_size=2, seed=1)
    before = model.loss(batch, generator=torch.Generator().manual_seed(0)).loss.item()
    names = lora_target_names(model)
    assert len(names) == model.config.num_layers * (4 + 4 + 2)
    apply_lora(model)
    at_init = model.loss(batch, generator=torch.Generator().manual_seed(0)).loss.item()
    assert at_init == pytest.approx(before, rel=1e-6, abs=1e-7)
    trainable = {n for n, p in model.named_parameters() if p.requires_grad}
    assert any(n.startswith("uwbc_encoder.") for n in trainable) and any(
        n.startswith("action_decoder.") for n in trainable
    )
    assert not any(n.startswith(("patch_embedding.", "time_embedding.", "head.")) for n in trainable)
    assert all(".lora_" in n for n in trainable if n.startswith("blocks."))
    _perturb_lora(model)
    adapted = model.loss(batch, generator=torch.Generator().manual_seed(0)).loss.item()
    assert adapted != pytest.approx(before, rel=1e-6)
    merge_lora(model)
    merged = model.loss(batch, generator=torch.Generator().manual_seed(0)).loss.item()
    assert merged == pytest.approx(adapted, rel=1e-5)
