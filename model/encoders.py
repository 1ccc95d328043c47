"""Text and video encoders behind two small interfaces, the CPU stand-ins, and the loaders of the real ones.

- :class:`TextEncoder`: ``encoder(texts) -> (features (B, L, dim) float32, mask (B, L) bool)``; positions past a
  text's tokens are zero with mask False (as Wan pads umT5 features to ``text_len``).
- :class:`VideoAutoencoder`: ``encode(video (B, 3, T, H, W) float in [-1, 1]) -> latents (B, C, 1 + (T - 1) / 4,
  H / 8, W / 8)`` and ``decode`` back; the Wan VAE geometry (causal: the first frame alone, then groups of 4
  frames; 8x spatial; 16 channels), latents normalised per channel.

Stand-ins (tests, tiny-cpu): :class:`HashTextEncoder` (hashed word embeddings, deterministic across processes) and
:class:`PatchVAE` (a fixed orthonormal projection of each space-time patch: ``encode(decode(z)) == z`` exactly and
``decode(encode(x))`` is the orthogonal projection of x onto the decoder's range, so x in that range comes back
exactly). Real encoders (:func:`load_wan_vae`, :func:`load_umt5`) load only from a path the user gives; nothing
downloads (``local_files_only``).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol, runtime_checkable

import torch
from torch import Tensor

WAN_TEMPORAL_STRIDE = 4
WAN_SPATIAL_STRIDE = 8
WAN_LATENT_CHANNELS = 16


@runtime_checkable
class TextEncoder(Protocol):
    """Instructions -> padded token features and their mask."""

    dim: int
    max_len: int

    def __call__(self, texts: Sequence[str]) -> tuple[Tensor, Tensor]: ...


@runtime_checkable
class VideoAutoencoder(Protocol):
    """Pixels in [-1, 1] (B, 3, T, H, W) <-> latents (B, C, F, H / s, W / s), F = 1 + (T - 1) / temporal_stride."""

    latent_channels: int
    temporal_stride: int
    spatial_stride: int

    def encode(self, video: Tensor) -> Tensor: ...

    def decode(self, latents: Tensor) -> Tensor: ...


def latent_frames(num_frames: int, temporal_stride: int = WAN_TEMPORAL_STRIDE) -> int:
    """Latent frames of a causal video VAE for ``num_frames`` = 1 + stride * k input frames; other counts raise."""
    if num_frames < 1 or (num_frames - 1) % temporal_stride:
        raise ValueError(f"video: {num_frames} frames; the VAE needs 1 + {temporal_stride} k frames")
    return 1 + (num_frames - 1) // temporal_stride


# --------------------------------------------------------------------------------------------------------------
_WORD = re.compile(r"[a-z0-9]+")


def _digest_seed(text: str, salt: int) -> int:
    return int.from_bytes(hashlib.blake2b(f"{salt}:{text}".encode(), digest_size=8).digest(), "little") & (2**63 - 1)


class HashTextEncoder:
    """Deterministic text features without weights: every lower-cased word becomes a unit-RMS Gaussian vector seeded
    by a BLAKE2b hash of the word (and ``seed``), so equal words give equal vectors in every process. Texts longer
    than ``max_len`` words are truncated. A stand-in for umT5 in tests and on CPU (no learned semantics)."""

    def __init__(self, dim: int, max_len: int, seed: int = 0):
        if dim < 1 or max_len < 1:
            raise ValueError(f"HashTextEncoder: dim and max_len must be >= 1, found {dim}, {max_len}")
        self.dim, self.max_len, self.seed = dim, max_len, seed
        self._cache: dict[str, Tensor] = {}

    def tokens(self, text: str) -> list[str]:
        return _WORD.findall(text.lower())[: self.max_len]

    def _word(self, word: str) -> Tensor:
        vec = self._cache.get(word)
        if vec is None:
            g = torch.Generator().manual_seed(_digest_seed(word, self.seed))
            vec = torch.randn(self.dim, generator=g)
            vec = vec / vec.pow(2).mean().sqrt()
            if len(self._cache) < 65536:
                self._cache[word] = vec
        return vec

    def __call__(self, texts: Sequence[str]) -> tuple[Tensor, Tensor]:
        if isinstance(texts, str):
            raise TypeError("HashTextEncoder takes a sequence of strings, not one string")
        feats = torch.zeros(len(texts), self.max_len, self.dim)
        mask = torch.zeros(len(texts), self.max_len, dtype=torch.bool)
        for i, text in enumerate(texts):
            for j, word in enumerate(self.tokens(text)):
                feats[i, j] = self._word(word)
                mask[i, j] = True
        return feats, mask

    encode = __call__


# --------------------------------------------------------------------------------------------------------------
def _orthonormal_basis(patch_len: int, channels: int, rgb: int, seed: int) -> Tensor:
    """(patch_len, channels) with orthonormal columns; the first ``rgb`` columns span the per-colour patch means
    (so the latent keeps each patch's mean colour), the rest a seeded random completion."""
    if channels > patch_len:
        raise ValueError(f"PatchVAE: {channels} channels exceed the patch size {patch_len}")
    g = torch.Generator().manual_seed(seed)
    start = torch.randn(patch_len, channels, generator=g, dtype=torch.float64)
    per_colour = patch_len // rgb
    for c in range(min(rgb, channels)):
        start[:, c] = 0.0
        start[c * per_colour : (c + 1) * per_colour, c] = 1.0
    q, r = torch.linalg.qr(start)
    return (q * torch.sign(torch.diagonal(r))).to(torch.float32)


class PatchVAE(torch.nn.Module):
    """An exact-round-trip patch autoencoder with the Wan VAE's geometry (1 + 4k frames -> 1 + k latent frames, 8x
    spatial, 16 channels): the first frame's 3x8x8 patches and the later 3x4x8x8 space-time patches are projected
    onto fixed orthonormal bases (buffers, no trainable parameters), then scaled by ``scale``."""

    def __init__(
        self,
        latent_channels: int = WAN_LATENT_CHANNELS,
        temporal_stride: int = WAN_TEMPORAL_STRIDE,
        spatial_stride: int = WAN_SPATIAL_STRIDE,
        image_channels: int = 3,
        scale: float = 1.0,
        seed: int = 0,
    ):
        super().__init__()
        self.latent_channels = latent_channels
        self.temporal_stride = temporal_stride
        self.spatial_stride = spatial_stride
        self.image_channels = image_channels
        self.scale = float(scale)
        s2 = spatial_stride * spatial_stride
        # Patch vectors are laid out colour-major: (colour, frame, y, x).
        self.register_buffer("basis_first", _orthonormal_basis(image_channels * s2, latent_channels, 3, seed))
        self.register_buffer(
            "basis_rest",
            _orthonormal_basis(image_channels * temporal_stride * s2, latent_channels, 3, seed + 1),
        )

    def _check_video(self, video: Tensor) -> tuple[int, int, int, int, int]:
        if video.dim() != 5 or video.shape[1] != self.image_channels:
            raise ValueError(f"video: expected (B, {self.image_channels}, T, H, W), found {tuple(video.shape)}")
        b, c, t, h, w = video.shape
        latent_frames(t, self.temporal_stride)
        s = self.spatial_stride
        if h % s or w % s:
            raise ValueError(f"video: height {h} and width {w} must be multiples of {s}")
        return b, c, t, h, w

    def _patches(self, frames: Tensor, tf: int) -> Tensor:
        """(B, c, F*tf, H, W) -> (B, F, H/s, W/s, c*tf*s*s)."""
        b, c, t, h, w = frames.shape
        s = self.spatial_stride
        x = frames.reshape(b, c, t // tf, tf, h // s, s, w // s, s)
        return x.permute(0, 2, 4, 6, 1, 3, 5, 7).reshape(b, t // tf, h // s, w // s, c * tf * s * s)

    def _unpatch(self, vecs: Tensor, tf: int) -> Tensor:
        """Inverse of :meth:`_patches`."""
        b, f, hh, ww, _ = vecs.shape
        s, c = self.spatial_stride, self.image_channels
        x = vecs.reshape(b, f, hh, ww, c, tf, s, s)
        return x.permute(0, 4, 1, 5, 2, 6, 3, 7).reshape(b, c, f * tf, hh * s, ww * s)

    def encode(self, video: Tensor) -> Tensor:
        """(B, 3, 1 + 4k, H, W) in [-1, 1] -> (B, 16, 1 + k, H/8, W/8)."""
        self._check_video(video)
        video = video.to(self.basis_first.dtype)
        first = self._patches(video[:, :, :1], 1) @ self.basis_first
        parts = [first]
        if video.shape[2] > 1:
            parts.append(self._patches(video[:, :, 1:], self.temporal_stride) @ self.basis_rest)
        z = torch.cat(parts, dim=1) * self.scale  # (B, F, h, w, C)
        return z.permute(0, 4, 1, 2, 3).contiguous()

    def decode(self, latents: Tensor) -> Tensor:
        """(B, 16, F, h, w) -> (B, 3, 1 + 4 (F - 1), 8h, 8w); the minimum-norm preimage of ``latents``."""
        if latents.dim() != 5 or latents.shape[1] != self.latent_channels:
            raise ValueError(f"latents: expected (B, {self.latent_channels}, F, h, w), found {tuple(latents.shape)}")
        z = latents.to(self.basis_first.dtype).permute(0, 2, 3, 4, 1) / self.scale
        first = self._unpatch(z[:, :1] @ self.basis_first.T, 1)
        if z.shape[1] == 1:
            return first
        rest = self._unpatch(z[:, 1:] @ self.basis_rest.T, self.temporal_stride)
        return torch.cat([first, rest], dim=2)


# --------------------------------------------------------------------------------------------------------------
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
