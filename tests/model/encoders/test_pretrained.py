"""model/encoders/pretrained.py: the real-encoder loaders (on tiny randomly initialised models saved to a temporary
directory: nothing is downloaded)."""

from __future__ import annotations

import pytest
import torch

from model.encoders.pretrained import load_umt5, load_wan_vae
from model.encoders.text import TextEncoder
from model.encoders.video import VideoAutoencoder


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
