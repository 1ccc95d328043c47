"""Synthetic batches of the batch contract (/tmp model_contract: ``state``, ``manipulation`` + mask, ``uwbc`` + mask,
``is_pad``, ``gate``, ``instruction``, optional ``images``, ``episode_index``, ``frame_index``) for model tests.

Real data reaches the model only through model/data's loader; these batches only have the right shapes, dtypes
and mask semantics: the UWBC mask is a per-sample capability mask AND per-step validity AND not is_pad, and masked
UWBC values are exactly 0.
"""

from __future__ import annotations

import torch

from model.config import WamConfig

D_STATE = 29 + 14 + 29 + 3 + 3 + 2 + 2  # joints + hand joints, joint velocities, gravity, ang. vel, heading, xy
D_MANIPULATION = 14 + 14  # arm joints + hand joints
VAE_TEMPORAL_STRIDE = 4
VAE_SPATIAL_STRIDE = 8


def num_image_frames(config: WamConfig) -> int:
    """Camera frames per sample whose Wan-VAE latents have 1 + K * F_b frames (1 + 4k frames -> 1 + k)."""
    return 1 + VAE_TEMPORAL_STRIDE * config.num_blocks * config.latent_frames_per_block


def make_batch(
    config: WamConfig,
    batch_size: int = 2,
    *,
    seed: int = 0,
    images: bool = False,
    views: int = 1,
    image_hw: tuple[int, int] = (32, 32),
    pad_steps: int = 2,
    gate: list[float] | None = None,
    native_dim: int | None = None,
) -> dict:
    """A batch for ``config``'s horizon. Sample 0 is unpadded; the others have their last ``pad_steps`` steps
    flagged ``is_pad`` (values clamped to the last real step, as LeRobot). Capability masks differ per sample
    (sample 0: all 56 active; others: a random ~half, always including slot 0)."""
    g = torch.Generator().manual_seed(seed)
    b, h = batch_size, config.horizon
    is_pad = torch.zeros(b, h, dtype=torch.bool)
    for i in range(1, b):
        is_pad[i, h - pad_steps :] = True
    valid = torch.rand(b, h, generator=g) > 0.1
    valid[0] = True
    capability = torch.rand(b, 1, config.uwbc_dim, generator=g) > 0.5
    capability[0] = True
    capability[:, :, 0] = True
    uwbc_mask = capability & valid[..., None] & ~is_pad[..., None]
    uwbc = torch.randn(b, h, config.uwbc_dim, generator=g)
    uwbc = torch.where(uwbc_mask, uwbc, torch.zeros(()))
    manipulation = torch.randn(b, h, D_MANIPULATION, generator=g)
    last_real = (~is_pad).sum(dim=1) - 1
    for i in range(b):  # clamp padded steps to the last real one
        manipulation[i, last_real[i] + 1 :] = manipulation[i, last_real[i]]
    batch = {
        "state": torch.randn(b, D_STATE, generator=g),
        "manipulation": manipulation,
        "manipulation_mask": (~is_pad)[..., None].expand(b, h, D_MANIPULATION).clone(),
        "uwbc": uwbc,
        "uwbc_mask": uwbc_mask,
        "is_pad": is_pad,
        "gate": torch.tensor(gate, dtype=torch.float32) if gate is not None else torch.rand(b, generator=g),
        "instruction": [f"pick up the box {i}" for i in range(b)],
        "episode_index": torch.arange(b, dtype=torch.int64),
        "frame_index": torch.full((b,), 5, dtype=torch.int64),
    }
    if images:
        hp, wp = image_hw
        frames = num_image_frames(config)
        batch["images"] = torch.randint(0, 256, (b, views, frames, 3, hp, wp), generator=g, dtype=torch.uint8)
    if native_dim is not None:
        batch["native_command"] = torch.randn(b, h, native_dim, generator=g)
        batch["native_command_mask"] = (~is_pad)[..., None].expand(b, h, native_dim).clone()
    return batch


def tiny_model(seed: int = 0, **overrides):
    """A tiny-cpu WholeBodyWAM (preset overrides as keyword arguments) with the CPU stand-in encoders
    (HashTextEncoder, PatchVAE), initialised from ``seed``."""
    from model.config import load_preset
    from model.encoders.text import HashTextEncoder
    from model.encoders.video import PatchVAE
    from model.wam import WholeBodyWAM

    config = load_preset("tiny-cpu", **overrides)
    torch.manual_seed(seed)
    return WholeBodyWAM(config, text_encoder=HashTextEncoder(config.text_dim, config.text_len), vae=PatchVAE())
