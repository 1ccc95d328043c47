"""WholeBodyWAM end to end on the tiny-cpu preset: loss, masked-field gradients, block causality, CASA in the
network, sampling with the mask re-applied, the ablation switches, a short overfit, the backbone loader."""

from __future__ import annotations

import pytest
import torch

from model.layout import M, U
from model.wam import Conditioning, Streams, load_backbone_state_dict
from tests.model.batches import D_MANIPULATION, make_batch, tiny_model


def _gen(seed=0):
    return torch.Generator().manual_seed(seed)


def test_loss_is_finite_and_every_trainable_part_gets_gradient():
    model = tiny_model()
    batch = make_batch(model.config, 3, images=True)
    out = model.loss(batch, generator=_gen())
    assert torch.isfinite(out.loss) and set(out.terms) == {"video", "manipulation", "uwbc"}
    assert out.sigma.shape == (3, model.config.num_blocks)
    out.loss.backward()
    no_grad = [n for n, p in model.named_parameters() if p.grad is None or not torch.any(p.grad != 0)]
    assert no_grad == [] or all("img_emb" in n or "k_img" in n for n in no_grad), no_grad
    # same generator -> same loss (explicit randomness only)
    assert model.loss(batch, generator=_gen()).loss.item() == out.loss.item()


def test_masked_uwbc_fields_get_exactly_zero_gradient_and_do_not_change_the_loss():
    model = tiny_model()
    batch = make_batch(model.config, 3)
    mask = batch["uwbc_mask"]
    assert (~mask).any() and mask.any()
    captured = {}

    def keep(module, inputs, output):  # the network's UWBC velocity output
        output.retain_grad()
        captured["u"] = output

    hook = model.uwbc_decoder.register_forward_hook(keep)
    u = batch["uwbc"].clone().requires_grad_(True)
    out = model.loss({**batch, "uwbc": u}, generator=_gen())
    out.loss.backward()
    hook.remove()
    assert torch.all(u.grad[~mask] == 0) and torch.any(u.grad[mask] != 0)
    pred_grad = captured["u"].grad
    assert torch.all(pred_grad[~mask] == 0) and torch.any(pred_grad[mask] != 0)
    garbage = torch.where(mask, batch["uwbc"], torch.full_like(batch["uwbc"], 1e6))
    assert model.loss({**batch, "uwbc": garbage}, generator=_gen()).loss.item() == out.loss.item()


def _velocity_inputs(model, batch, seed=0):
    g = _gen(seed)
    c = model.config
    b, h = batch["manipulation"].shape[:2]
    noisy = Streams(manipulation=torch.randn(b, h, D_MANIPULATION, generator=g),
                    uwbc=torch.randn(b, h, c.uwbc_dim, generator=g) * batch["uwbc_mask"])  # fmt: skip
    text, text_mask = model.encode_text(batch["instruction"], torch.device("cpu"))
    cond = Conditioning(state=batch["state"], gate=batch["gate"], uwbc_mask=batch["uwbc_mask"], text=text,
                        text_mask=text_mask)  # fmt: skip
    sigma = torch.rand(b, c.num_blocks, generator=g)
    return noisy, sigma, cond


def test_blocks_do_not_see_each_other_and_casa_moves_only_with_gate_when_beta_is_positive():
    model = tiny_model().eval()
    a = model.config.action_steps_per_block
    batch = make_batch(model.config, 2)
    noisy, sigma, cond = _velocity_inputs(model, batch)
    base = model.velocity(noisy, sigma, cond)
    # perturb block 2's manipulation input and its time: block 1's outputs are unchanged
    noisy2 = Streams(manipulation=noisy.manipulation.clone(), uwbc=noisy.uwbc)
    noisy2.manipulation[:, a:] += 3.0
    sigma2 = sigma.clone()
    sigma2[:, 1] = 0.01
    out2 = model.velocity(noisy2, sigma2, cond)
    assert torch.equal(out2.manipulation[:, :a], base.manipulation[:, :a])
    assert torch.equal(out2.uwbc[:, :a], base.uwbc[:, :a])
    assert not torch.allclose(out2.manipulation[:, a:], base.manipulation[:, a:])
    # the gate changes the output through CASA; with beta = 0 it changes nothing
    cond_g = Conditioning(**{**cond.__dict__, "gate": 1.0 - cond.gate})
    assert not torch.allclose(model.velocity(noisy, sigma, cond_g).uwbc, base.uwbc)
    model0 = tiny_model(casa_beta=0.0).eval()
    v0, v0g = model0.velocity(noisy, sigma, cond), model0.velocity(noisy, sigma, cond_g)
    assert torch.equal(v0.uwbc, v0g.uwbc) and torch.equal(v0.manipulation, v0g.manipulation)


def test_noisy_block_sees_only_earlier_clean_context():
    """With video (K = 2, one latent frame per block; clean frames 0 = observation, 1, 2): changing clean frame 1
    changes block 2's V/M/U velocities, not block 1's; changing clean frame 2 (block 2's own) changes none."""
    model = tiny_model().eval()
    a = model.config.action_steps_per_block
    batch = make_batch(model.config, 2, images=True)
    noisy, sigma, cond = _velocity_inputs(model, batch)
    latents = model.encode_video(batch["images"])
    noisy.video = torch.randn(latents[:, :, 1:].shape, generator=_gen(5))
    cond.context_latents = latents
    base = model.velocity(noisy, sigma, cond)
    outs = []
    for frame in (1, 2):
        changed = latents.clone()
        changed[:, :, frame] += 1.0
        cond.context_latents = changed
        outs.append(model.velocity(noisy, sigma, cond))
    first = outs[0]
    assert torch.equal(first.manipulation[:, :a], base.manipulation[:, :a])
    assert torch.equal(first.uwbc[:, :a], base.uwbc[:, :a]) and torch.equal(first.video[:, :, :1], base.video[:, :, :1])
    assert not torch.allclose(first.manipulation[:, a:], base.manipulation[:, a:])
    assert not torch.allclose(first.video[:, :, 1:], base.video[:, :, 1:])
    for name in ("manipulation", "uwbc", "video"):
        assert torch.equal(getattr(outs[1], name), getattr(base, name))


def test_sample_respects_the_mask_and_the_generator():
    model = tiny_model().eval()
    for images in (False, True):
        batch = make_batch(model.config, 2, images=images)
        preds = [model.sample(batch, sampler=s, steps=3, generator=_gen(1)) for s in ("unipc", "euler", "unipc")]
        for p in preds:
            assert p.uwbc.shape == batch["uwbc"].shape and p.manipulation.shape == batch["manipulation"].shape
            assert torch.all(p.uwbc[~batch["uwbc_mask"]] == 0) and torch.all(torch.isfinite(p.uwbc))
        assert torch.equal(preds[0].uwbc, preds[2].uwbc) and not torch.equal(preds[0].uwbc, preds[1].uwbc)
        assert (preds[0].video is not None) == images


def test_ablation_switches():
    # monolithic action stream: no U tokens, no UWBC encoder/decoder, one encoder over [m, u*mask, mask]
    mono = tiny_model(ablation={"structured_streams": False})
    assert mono.layout(None).num_u == 0 and not hasattr(mono, "uwbc_encoder")
    assert mono.action_encoder.W1.W.shape[1] == mono.config.manipulation_dim + 2 * mono.config.uwbc_dim
    batch = make_batch(mono.config, 2)
    assert torch.isfinite(mono.loss(batch, generator=_gen()).loss)
    assert torch.all(mono.sample(batch, steps=2).uwbc[~batch["uwbc_mask"]] == 0)
    # without UWBC: the WBC stream carries one controller's native commands
    native = tiny_model(ablation={"wbc_interface": "native", "native_dim": 23})
    batch = make_batch(native.config, 2, native_dim=23)
    assert native.uwbc_decoder.layer2.W.shape[-1] == 23
    assert torch.isfinite(native.loss(batch, generator=_gen()).loss)
    assert native.sample(batch, steps=2).uwbc.shape == (2, native.config.horizon, 23)
    with pytest.raises(ValueError, match="native_dim"):
        tiny_model(ablation={"wbc_interface": "native"})
    # without CASA: beta = 0 (see test_blocks_do_not_see_each_other_...)
    assert tiny_model(casa_beta=0.0).config.casa_beta == 0.0


def test_tiny_model_overfits_one_batch():
    model = tiny_model()
    batch = make_batch(model.config, 2)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(40):
        out = model.loss(batch, generator=_gen(0))  # fixed noise and times: a deterministic objective
        opt.zero_grad()
        out.loss.backward()
        opt.step()
        losses.append(out.loss.item())
    assert losses[-1] < 0.3 * losses[0], losses[::10]


def test_load_backbone_state_dict_by_name_reports_missing_and_unexpected(tmp_path):
    from safetensors.torch import save_file

    src, dst = tiny_model(seed=1), tiny_model(seed=2)
    state = {f"model.{k}": v for k, v in src.state_dict().items() if k.startswith(("blocks.", "head."))}
    state["model.some_unknown.weight"] = torch.zeros(3)
    state["model.patch_embedding.weight"] = torch.zeros(1, 2, 3)  # wrong shape: reported, not loaded
    save_file(state, tmp_path / "dit.safetensors")
    report = load_backbone_state_dict(dst, tmp_path / "dit.safetensors")
    assert report["unexpected"] == ["some_unknown.weight"] and report["mismatched"] == ["patch_embedding.weight"]
    assert "time_embedding.0.weight" in report["missing"] and not any(
        k.startswith("blocks.") for k in report["missing"]
    )
    torch.testing.assert_close(dst.blocks[1].self_attn.q.weight, src.blocks[1].self_attn.q.weight)
    with pytest.raises(ValueError, match="does not match"):
        load_backbone_state_dict(dst, tmp_path, strict=True)
    with pytest.raises(FileNotFoundError, match="not found"):
        load_backbone_state_dict(dst, tmp_path / "absent.safetensors")


def test_layout_slices_in_the_model_match_the_streams():
    model = tiny_model()
    layout = model.layout((4, 4))
    assert layout.slice(M).stop - layout.slice(M).start == model.config.horizon
    assert layout.slice(U).stop - layout.slice(U).start == model.config.horizon
    assert layout.video.tokens_per_frame == 4


def test_bf16_autocast_and_bf16_weights_give_finite_losses_close_to_float32():
    model = tiny_model()
    batch = make_batch(model.config, 2, images=True)
    ref = model.loss(batch, generator=_gen()).loss.item()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        auto = model.loss(batch, generator=_gen()).loss
    auto.backward()
    assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)
    half = tiny_model().to(torch.bfloat16)
    pred = half.sample(batch, steps=2)
    assert torch.all(pred.uwbc[~batch["uwbc_mask"]] == 0)
    for value in (auto.item(), half.loss(batch, generator=_gen()).loss.item()):
        assert abs(value - ref) < 0.05 * ref
