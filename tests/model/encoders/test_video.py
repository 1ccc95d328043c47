"""model/encoders/video.py: PatchVAE (Wan geometry, exact round trip) and latent_frames."""

from __future__ import annotations

import pytest
import torch

from model.encoders.video import PatchVAE, VideoAutoencoder, latent_frames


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
