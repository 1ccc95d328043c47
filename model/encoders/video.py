"""Video autoencoders: the :class:`VideoAutoencoder` interface, the Wan VAE geometry and the stand-in :class:`PatchVAE`.

``encode(video (B, 3, T, H, W) float in [-1, 1]) -> latents (B, C, 1 + (T - 1) / 4, H / 8, W / 8)`` and ``decode``
back; the Wan VAE geometry (causal: the first frame alone, then groups of 4 frames; 8x spatial; 16 channels),
latents normalised per channel. :class:`PatchVAE` (tests, tiny-cpu) is a fixed orthonormal projection of each
space-time patch: ``encode(decode(z)) == z`` exactly and ``decode(encode(x))`` is the orthogonal projection of x onto
the decoder's range, so x in that range comes back exactly. The real Wan VAE loads from a user path in
model/encoders/pretrained.py.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import torch
from torch import Tensor

WAN_TEMPORAL_STRIDE = 4
WAN_SPATIAL_STRIDE = 8
WAN_LATENT_CHANNELS = 16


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
