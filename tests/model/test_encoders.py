"""model/encoders.py: HashTextEncoder, PatchVAE (Wan geometry, exact round trip) and the real-encoder loaders (on
tiny randomly initialised models saved to a temporary directory: nothing is downloaded)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import torch

from model.encoders import (
    HashTextEncoder,
    PatchVAE,
    TextEncoder,
    VideoAutoencoder,
    latent_frames,
    load_umt5,
    load_wan_vae,
)


def test_hash_text_encoder_is_deterministic_and_padded():
    enc = HashTextEncoder(dim=32, max_len=8)
    assert isinstance(enc, TextEncoder)
    feats, mask = enc(["Pick up the box", "walk to the table and pick up the box now please ok"])
    assert feats.shape == (2, 8, 32) and mask.shape == (2, 8) and mask.dtype == torch.bool
    assert mask[0].tolist() == [True] * 4 + [False] * 4
    assert bool(mask[1].all())  # truncated to max_len words
    assert bool((feats[0, 4:] == 0).all())
    # The same word gives the same vector wherever it appears (case-insensitive), another word another vector.
    torch.testing.assert_close(feats[0, 0], feats[1, 5])  # "pick"
    torch.testing.assert_close(feats[0, 2], feats[1, 2])  # "the"
    assert not torch.allclose(feats[0, 0], feats[0, 1])
    assert feats[0, 0].pow(2).mean().item() == pytest.approx(1.0, rel=1e-5)
    # A fresh encoder gives identical features; another seed different ones.
    again, _ = HashTextEncoder(dim=32, max_len=8)(["pick up the box"])
    torch.testing.assert_close(again[0], feats[0])
    other, _ = HashTextEncoder(dim=32, max_len=8, seed=1)(["pick up the box"])
    assert not torch.allclose(other[0, :4], feats[0, :4])
    empty, empty_mask = enc([""])
    assert not empty_mask.any() and bool((empty == 0).all())
    with pytest.raises(TypeError):
        enc("one string")


def test_hash_text_encoder_is_the_same_in_another_process():
    code = (
        "from model.encoders import HashTextEncoder; f, _ = HashTextEncoder(8, 4)(['grasp cup']);"
        "print(','.join(f'{v:.6f}' for v in f[0, :2].flatten().tolist()))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    here, _ = HashTextEncoder(8, 4)(["grasp cup"])
    assert out.strip() == ",".join(f"{v:.6f}" for v in here[0, :2].flatten().tolist())


def test_patch_vae_has_the_wan_geometry():
    vae = PatchVAE()
    assert isinstance(vae, VideoAutoencoder)
    assert (vae.latent_channels, vae.temporal_stride, vae.spatial_stride) == (16, 4, 8)
    video = torch.rand(2, 3, 9, 16, 40) * 2 - 1
    z = vae.encode(video)
    assert z.shape == (2, 16, 3, 2, 5)
    assert vae.decode(z).shape == video.shape
    assert latent_frames(1) == 1 and latent_frames(33) == 9
    for bad in (torch.zeros(1, 3, 8, 16, 16), torch.zeros(1, 3, 5, 12, 16), torch.zeros(1, 4, 5, 16, 16)):
        with pytest.raises(ValueError, match="video"):
            vae.encode(bad)
    assert not list(vae.parameters())  # fixed buffers, nothing to train


def test_patch_vae_round_trip_is_exact():
    vae = PatchVAE()
    z = torch.randn(2, 16, 3, 2, 3, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(vae.encode(vae.decode(z)), z, atol=1e-5, rtol=1e-5)
    # Pixels in the decoder's range come back exactly; decode(encode(.)) is an orthogonal projection.
    x = vae.decode(z)
    torch.testing.assert_close(vae.decode(vae.encode(x)), x, atol=1e-5, rtol=1e-5)
    y = torch.rand(1, 3, 5, 16, 16) * 2 - 1
    p = vae.decode(vae.encode(y))
    torch.testing.assert_close(vae.decode(vae.encode(p)), p, atol=1e-5, rtol=1e-5)
    assert ((y - p) * p).sum().abs().item() < 1e-3  # the residual is orthogonal to the range
    # The first three channels carry each patch's mean colour: a constant-colour video is reproduced exactly.
    flat = torch.tensor([0.5, -0.25, 0.75]).view(1, 3, 1, 1, 1).expand(1, 3, 5, 16, 16).contiguous()
    torch.testing.assert_close(vae.decode(vae.encode(flat)), flat, atol=1e-5, rtol=1e-5)
    # The basis is fixed: another instance encodes identically.
    torch.testing.assert_close(PatchVAE().encode(y), vae.encode(y))


def test_loaders_name_a_missing_path(tmp_path):
    missing = tmp_path / "no_such_model"
    with pytest.raises(FileNotFoundError, match="no_such_model"):
        load_wan_vae(missing)
    with pytest.raises(FileNotFoundError, match="no_such_model"):
        load_umt5(missing)


def test_load_wan_vae_from_a_local_directory(tmp_path):
    from diffusers import AutoencoderKLWan

    tiny = AutoencoderKLWan(
        base_dim=8, z_dim=16, dim_mult=[1, 1, 1, 1], num_res_blocks=1, attn_scales=[],
        temperal_downsample=[False, True, True],
    )  # fmt: skip
    tiny.save_pretrained(tmp_path / "vae")
    vae = load_wan_vae(tmp_path / "vae")
    assert isinstance(vae, VideoAutoencoder)
    video = torch.rand(1, 3, 5, 16, 24) * 2 - 1
    z = vae.encode(video)
    assert z.shape == (1, 16, 2, 2, 3)
    mean = torch.tensor(tiny.config.latents_mean).view(1, -1, 1, 1, 1)
    std = torch.tensor(tiny.config.latents_std).view(1, -1, 1, 1, 1)
    with torch.no_grad():
        raw = tiny.encode(video).latent_dist.mode()
    torch.testing.assert_close(z, (raw - mean) / std)
    assert vae.decode(z).shape == video.shape


def test_load_umt5_from_a_local_directory(tmp_path):
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast, UMT5Config, UMT5EncoderModel

    vocab = {"<pad>": 0, "</s>": 1, "<unk>": 2, "pick": 3, "up": 4, "the": 5, "box": 6}
    tk = Tokenizer(models.WordLevel(vocab, unk_token="<unk>"))
    tk.pre_tokenizer = pre_tokenizers.Whitespace()
    tokenizer = PreTrainedTokenizerFast(tokenizer_object=tk, pad_token="<pad>", eos_token="</s>", unk_token="<unk>")
    tokenizer.save_pretrained(tmp_path / "tokenizer")
    config = UMT5Config(vocab_size=8, d_model=16, d_kv=4, d_ff=32, num_layers=1, num_heads=2)
    UMT5EncoderModel(config).save_pretrained(tmp_path / "text_encoder")
    enc = load_umt5(tmp_path, max_len=6)
    assert isinstance(enc, TextEncoder) and enc.dim == 16
    feats, mask = enc(["pick up the box", "box"])
    assert feats.shape == (2, 6, 16)
    assert mask.tolist() == [[True] * 4 + [False] * 2, [True] + [False] * 5]
    assert bool((feats[1, 1:] == 0).all()) and bool((feats[0, :4] != 0).any())
