"""The presets of schemas/model/presets.yaml and the dreamzero-14b geometry on the meta device."""

from __future__ import annotations

import pytest
import torch

from model.config import load_preset, preset_names
from model.wam import WholeBodyWAM, count_parameters
from wbdata.errors import SchemaError

HEAD_PREFIXES = ("action_encoder.", "action_decoder.", "state_encoder.", "uwbc_encoder.", "uwbc_decoder.")


def wan_i2v_backbone_parameters(d, ffn, layers, text, freq, in_dim, out_dim, patch, image) -> int:
    """Parameter count of a Wan 2.1 I2V DiT, written out from the Wan architecture (not from our modules)."""
    lin = lambda i, o: i * o + o  # noqa: E731 - a linear layer with bias
    p = patch[0] * patch[1] * patch[2]
    embed = in_dim * p * d + d + lin(text, d) + lin(d, d) + lin(freq, d) + lin(d, d) + lin(d, 6 * d)
    self_attn = 4 * lin(d, d) + 2 * d  # q, k, v, o + RMSNorm weights of q and k
    cross_attn = 6 * lin(d, d) + 3 * d  # q, k, v, o, k_img, v_img + norm_q, norm_k, norm_k_img
    block = self_attn + cross_attn + 2 * d + lin(d, ffn) + lin(ffn, d) + 6 * d  # + norm3 (affine), ffn, modulation
    head = lin(d, p * out_dim) + 2 * d
    img_emb = 2 * image + lin(image, image) + lin(image, d) + 2 * d  # LN, Linear, GELU, Linear, LN
    return embed + layers * block + head + img_emb


def wam_head_parameters(d, hidden, m_dim, u_dim, s_dim) -> int:
    """Parameters of the M/U/S encoders and decoders (DreamZero's structure; U encoder reads [u*mask, mask])."""
    lin = lambda i, o: i * o + o  # noqa: E731
    action_encoder = lin(m_dim, d) + lin(2 * d, d) + lin(d, d)
    uwbc_encoder = lin(2 * u_dim, d) + lin(2 * d, d) + lin(d, d) + d  # + U type embedding
    decoders = lin(d, hidden) + lin(hidden, m_dim) + lin(d, hidden) + lin(hidden, u_dim)
    state_encoder = lin(s_dim, hidden) + lin(hidden, d)
    return action_encoder + uwbc_encoder + decoders + state_encoder


def test_presets_load_and_tiny_cpu_is_tiny():
    assert {"tiny-cpu", "small-gpu", "dreamzero-14b"} <= set(preset_names())
    tiny = load_preset("tiny-cpu")
    assert 64 <= tiny.dim <= 128 and 2 <= tiny.num_layers <= 4
    assert tiny.horizon == tiny.num_blocks * tiny.action_steps_per_block
    assert load_preset("tiny-cpu", casa_beta=0.0).casa_beta == 0.0
    assert load_preset("tiny-cpu", ablation={"structured_streams": False}).ablation.wbc_interface == "uwbc"


@pytest.mark.parametrize("name", ["tiny-cpu", "small-gpu"])
def test_other_presets_build_on_the_meta_device(name):
    c = load_preset(name)
    with torch.device("meta"):
        model = WholeBodyWAM(c)
    per_block = sum(p.numel() for p in model.blocks[0].parameters())
    d, f = c.dim, c.ffn_dim
    assert per_block == 8 * (d * d + d) + 4 * d + 2 * d + (d * f + f) + (f * d + d) + 6 * d  # t2v: no image branch
    assert len(model.blocks) == c.num_layers


def test_bad_preset_values_name_the_file_and_key():
    with pytest.raises(SchemaError) as info:
        load_preset("tiny-cpu", dimm=3)
    assert info.value.key == "presets.tiny-cpu.dimm" and str(info.value.source).endswith("presets.yaml")
    with pytest.raises(SchemaError, match="presets.tiny-cpu.ablation.structured_streams"):
        load_preset("tiny-cpu", ablation={"structured_streams": "no"})
    with pytest.raises(SchemaError, match="divisible"):
        load_preset("tiny-cpu", num_heads=5)
    with pytest.raises(SchemaError, match="unknown preset"):
        load_preset("huge")


def test_dreamzero_14b_on_the_meta_device_has_the_wan_i2v_14b_parameter_count():
    c = load_preset("dreamzero-14b")
    assert (c.dim, c.num_layers, c.num_heads, c.ffn_dim, c.patch, c.in_dim, c.out_dim, c.text_dim) == (
        5120, 40, 40, 13824, (1, 2, 2), 36, 16, 4096
    )  # fmt: skip
    with torch.device("meta"):
        model = WholeBodyWAM(c)
    assert all(p.is_meta for p in model.parameters())
    backbone = sum(p.numel() for n, p in model.named_parameters() if not n.startswith(HEAD_PREFIXES))
    expected = wan_i2v_backbone_parameters(5120, 13824, 40, 4096, 256, 36, 16, (1, 2, 2), 1280)
    assert backbone == expected == 16_394_878_784  # Wan2.1-I2V-14B (diffusers' WanTransformer3DModel: the same)
    heads = wam_head_parameters(5120, c.head_hidden, c.manipulation_dim, c.uwbc_dim, c.state_dim_max)
    assert count_parameters(model) == expected + heads


@pytest.mark.slow  # importing diffusers takes ~10 s
def test_backbone_count_matches_diffusers_wan_transformer():
    """A second, independent count: diffusers' own Wan 2.1 I2V-14B transformer on the meta device."""
    diffusers = pytest.importorskip("diffusers")
    with torch.device("meta"):
        wan = diffusers.WanTransformer3DModel(
            patch_size=(1, 2, 2), num_attention_heads=40, attention_head_dim=128, in_channels=36, out_channels=16,
            text_dim=4096, freq_dim=256, ffn_dim=13824, num_layers=40, cross_attn_norm=True,
            qk_norm="rms_norm_across_heads", eps=1e-6, image_dim=1280, added_kv_proj_dim=5120,
        )  # fmt: skip
    assert sum(p.numel() for p in wan.parameters()) == 16_394_878_784


@pytest.mark.slow  # ~30 s of meta-kernel dispatch for 40 layers
def test_dreamzero_14b_forward_shapes_on_the_meta_device():
    from model.wam import Conditioning, Streams

    c = load_preset("dreamzero-14b")
    b, k, h = 1, c.num_blocks, c.horizon
    frames = 1 + k * c.latent_frames_per_block
    with torch.device("meta"):
        model = WholeBodyWAM(c)
        latents = torch.randn(b, c.latent_channels, frames, 4, 6)
        noisy = Streams(
            manipulation=torch.randn(b, h, 28), uwbc=torch.randn(b, h, c.uwbc_dim), video=latents[:, :, 1:].clone()
        )
        cond = Conditioning(
            state=torch.randn(b, 82), gate=torch.rand(b), uwbc_mask=torch.ones(b, h, c.uwbc_dim, dtype=torch.bool),
            text=torch.randn(b, c.text_len, c.text_dim), context_latents=latents,
            image_embeds=torch.randn(b, 257, c.image_dim),
        )  # fmt: skip
        out = model.velocity(noisy, torch.rand(b, k), cond)
    assert out.video.shape == noisy.video.shape
    assert out.manipulation.shape == (b, h, 28) and out.uwbc.shape == (b, h, c.uwbc_dim)
