"""The real encoders behind the interfaces of model/encoders/text.py and video.py, loaded only from a path the
user gives: the Wan VAE (:func:`load_wan_vae`, diffusers) and umT5 (:func:`load_umt5`, transformers). Nothing
downloads (``local_files_only``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
from torch import Tensor

from model.encoders.video import WAN_SPATIAL_STRIDE, WAN_TEMPORAL_STRIDE, latent_frames


def _existing_dir(path: str | Path, what: str) -> Path:
    path = Path(path).expanduser()
    if not path.is_dir():
        raise FileNotFoundError(
            f"{what}: {path} is not a directory (give the path of a local copy; nothing is downloaded)"
        )
    return path


class WanVAE(torch.nn.Module):
    """diffusers' ``AutoencoderKLWan`` behind :class:`VideoAutoencoder`: the posterior mode, normalised per channel
    with the config's ``latents_mean`` / ``latents_std`` (as Wan feeds its DiT)."""

    temporal_stride = WAN_TEMPORAL_STRIDE
    spatial_stride = WAN_SPATIAL_STRIDE

    def __init__(self, vae: torch.nn.Module):
        super().__init__()
        self.vae = vae
        cfg = vae.config
        self.latent_channels = int(cfg.z_dim)
        self.register_buffer("mean", torch.tensor(cfg.latents_mean, dtype=torch.float32).view(1, -1, 1, 1, 1))
        self.register_buffer("std", torch.tensor(cfg.latents_std, dtype=torch.float32).view(1, -1, 1, 1, 1))

    def encode(self, video: Tensor) -> Tensor:
        latent_frames(video.shape[2], self.temporal_stride)
        dist = self.vae.encode(video.to(self.vae.dtype)).latent_dist
        return (dist.mode().float() - self.mean) / self.std

    def decode(self, latents: Tensor) -> Tensor:
        z = latents.float() * self.std + self.mean
        return self.vae.decode(z.to(self.vae.dtype)).sample.float()


def load_wan_vae(path: str | Path, dtype: torch.dtype = torch.float32) -> WanVAE:
    """The Wan VAE from a local diffusers directory (``AutoencoderKLWan.from_pretrained(path)``, e.g. the ``vae``
    folder of Wan2.1-I2V-14B-480P-Diffusers). Raises FileNotFoundError naming the path when it is absent."""
    path = _existing_dir(path, "Wan VAE")
    from diffusers import AutoencoderKLWan

    vae = AutoencoderKLWan.from_pretrained(str(path), torch_dtype=dtype, local_files_only=True)
    return WanVAE(vae.eval().requires_grad_(False))


class Umt5TextEncoder:
    """A transformers umT5 encoder (Wan: umt5-xxl, 4096-d) behind :class:`TextEncoder`; features past each text's
    tokens are zeroed, as Wan does before padding to ``text_len``."""

    def __init__(self, tokenizer, encoder: torch.nn.Module, max_len: int):
        self.tokenizer, self.encoder, self.max_len = tokenizer, encoder, max_len
        self.dim = int(encoder.config.d_model)

    @torch.no_grad()
    def __call__(self, texts: Sequence[str]) -> tuple[Tensor, Tensor]:
        tok = self.tokenizer(
            list(texts), padding="max_length", truncation=True, max_length=self.max_len, return_tensors="pt"
        )
        device = next(self.encoder.parameters()).device
        mask = tok.attention_mask.to(device)
        feats = self.encoder(input_ids=tok.input_ids.to(device), attention_mask=mask).last_hidden_state
        feats = feats.float() * mask[..., None]
        return feats, mask.bool()

    encode = __call__


def load_umt5(path: str | Path, max_len: int = 512, dtype: torch.dtype = torch.float32) -> Umt5TextEncoder:
    """umT5's encoder and tokenizer from a local transformers directory (``UMT5EncoderModel`` and
    ``AutoTokenizer.from_pretrained(path)``, e.g. the ``text_encoder`` + ``tokenizer`` folders of a Wan diffusers
    checkout: pass their parent). Raises FileNotFoundError naming the path when it is absent."""
    path = _existing_dir(path, "umT5")
    from transformers import AutoTokenizer, UMT5EncoderModel

    enc_dir = path / "text_encoder" if (path / "text_encoder").is_dir() else path
    tok_dir = path / "tokenizer" if (path / "tokenizer").is_dir() else path
    tokenizer = AutoTokenizer.from_pretrained(str(tok_dir), local_files_only=True)
    encoder = UMT5EncoderModel.from_pretrained(str(enc_dir), dtype=dtype, local_files_only=True)
    return Umt5TextEncoder(tokenizer, encoder.eval().requires_grad_(False), max_len)
