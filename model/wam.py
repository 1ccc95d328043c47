"""WholeBodyWAM: the shared DiT that jointly denoises future video latents, manipulation actions and UWBC commands
(paper section Model Architecture; WAM_NOTES section 4).

``velocity(noisy, sigma, cond)`` is the network; ``loss(batch)`` is the joint flow-matching objective (paper Eq. 3)
on a batch of the batch contract (model_contract.md); ``sample(batch)`` integrates the flow with UniPC or Euler and
re-applies the UWBC mask after every step. Parameter names follow Wan 2.1 / DreamZero (``patch_embedding``,
``text_embedding``, ``time_embedding``, ``time_projection``, ``blocks.N.*``, ``head.*``, ``img_emb.*``,
``action_encoder``, ``action_decoder``, ``state_encoder``); the UWBC stream is new (``uwbc_encoder``,
``uwbc_decoder``). :func:`load_backbone_state_dict` loads a user's Wan/DZ safetensors by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from model import flow as fm
from model import sampler as samplers
from model.attention import AttentionContext
from model.config import WamConfig
from model.dit import DiTBlock, Head, MLPProj, run_blocks, sinusoidal_embedding_1d, unpatchify
from model.layout import M, TokenLayout, U, V, VideoGrid
from model.rope import rope_cos_sin, token_angles
from model.streams import ActionEncoder, CategoryMLP, UwbcEncoder, init_heads_fan_in, pad_last

I2V_MASK_CHANNELS = 4  # Wan I2V: the first-frame mask repeated over the VAE's temporal stride


@dataclass
class Streams:
    """Values of the denoised streams of one batch (noisy inputs, velocities or clean predictions).

    video: (B, C, K*F_b, h, w) latents of the future frames, or None without cameras.
    manipulation: (B, H, D_m) (D_m = config.manipulation_dim, zero padded).
    uwbc: (B, H, D_u) whole-body commands (UWBC slots, or native commands in the no-UWBC ablation), or None."""

    manipulation: Tensor
    uwbc: Tensor | None = None
    video: Tensor | None = None

    def as_dict(self) -> dict[str, Tensor]:
        return {
            k: v
            for k, v in (("video", self.video), ("manipulation", self.manipulation), ("uwbc", self.uwbc))
            if v is not None
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Tensor]) -> Streams:
        return cls(manipulation=d["manipulation"], uwbc=d.get("uwbc"), video=d.get("video"))


@dataclass
class Conditioning:
    """Everything the network is conditioned on (never noised).

    state: (B, D_state) normalised observation; gate: (B,) CASA gate g_t in [0, 1];
    uwbc_mask: (B, H, D_u) bool active fields; text: (B, Lt, text_dim) features, text_mask: (B, Lt) bool or None;
    context_latents: (B, C, 1 + K*F_b, h, w) clean latents (first frame + teacher-forced future) or None;
    image_embeds: (B, Li, image_dim) CLIP tokens for the I2V branch or None."""

    state: Tensor
    gate: Tensor
    uwbc_mask: Tensor | None
    text: Tensor
    text_mask: Tensor | None = None
    context_latents: Tensor | None = None
    image_embeds: Tensor | None = None


@dataclass
class LossOutput:
    """``loss`` the scalar to minimise; ``terms`` the per-stream losses (detached); ``sigma`` (B, K) block times."""

    loss: Tensor
    terms: dict[str, float]
    sigma: Tensor


@dataclass
class Prediction:
    """A sampled chunk in normalised units: ``manipulation`` (B, H, D_m_real), ``uwbc`` (B, H, D_u) with masked
    fields exactly 0, ``uwbc_mask`` (B, H, D_u), ``video`` latents (B, C, K*F_b, h, w) or None."""

    manipulation: Tensor
    uwbc: Tensor | None
    uwbc_mask: Tensor | None
    video: Tensor | None = None
    extras: dict[str, Any] = field(default_factory=dict)


class WholeBodyWAM(nn.Module):
    """The WholeBodyWAM network for one :class:`~model.config.WamConfig`.

    Args:
        config: the preset (model/config.py).
        text_encoder: a model.encoders.text.TextEncoder: ``list[str] -> (features (B, Lt, text_dim), mask (B, Lt))``;
            required by ``loss``/``sample`` (HashTextEncoder on CPU, load_umt5 for real weights).
        vae: a model.encoders.video.VideoAutoencoder: ``encode(video (B, 3, T, H, W) in [-1, 1]) -> (B, C, F, h, w)``;
            required only for batches with ``images`` (PatchVAE on CPU, load_wan_vae for real weights).
    """

    def __init__(self, config: WamConfig, text_encoder=None, vae=None):
        super().__init__()
        c = config
        self.config = c
        # Frozen encoders live outside the module tree: their weights are not parameters of the WAM (not trained,
        # not in its state dict or checkpoints, not moved by .to()); move them to the device yourself.
        self.encoders = _Frozen(text_encoder=text_encoder, vae=vae)
        self.structured = c.ablation.structured_streams
        self.wbc_dim = c.uwbc_dim if c.ablation.wbc_interface == "uwbc" else c.ablation.native_dim
        if self.wbc_dim <= 0:
            raise ValueError("ablation.wbc_interface 'native' needs ablation.native_dim > 0")
        # Wan backbone
        self.patch_embedding = nn.Conv3d(c.in_dim, c.dim, kernel_size=c.patch, stride=c.patch)
        self.text_embedding = nn.Sequential(
            nn.Linear(c.text_dim, c.dim), nn.GELU(approximate="tanh"), nn.Linear(c.dim, c.dim)
        )
        self.time_embedding = nn.Sequential(nn.Linear(c.freq_dim, c.dim), nn.SiLU(), nn.Linear(c.dim, c.dim))
        self.time_projection = nn.Sequential(nn.SiLU(), nn.Linear(c.dim, c.dim * 6))
        self.blocks = nn.ModuleList(
            DiTBlock(
                c.dim,
                c.ffn_dim,
                c.num_heads,
                qk_norm=c.qk_norm,
                cross_attn_norm=c.cross_attn_norm,
                eps=c.eps,
                image_branch=c.image_dim > 0,
            )
            for _ in range(c.num_layers)
        )
        self.head = Head(c.dim, c.out_dim, c.patch, c.eps)
        if c.image_dim > 0:
            self.img_emb = MLPProj(c.image_dim, c.dim)
        # action streams (DreamZero names for M and S)
        m_in = c.manipulation_dim if self.structured else c.manipulation_dim + 2 * self.wbc_dim
        m_out = c.manipulation_dim if self.structured else c.manipulation_dim + self.wbc_dim
        self.action_encoder = ActionEncoder(m_in, c.dim)
        self.action_decoder = CategoryMLP(c.dim, c.head_hidden, m_out)
        self.state_encoder = CategoryMLP(c.state_dim_max, c.head_hidden, c.dim)
        if self.structured:
            self.uwbc_encoder = UwbcEncoder(self.wbc_dim, c.dim)
            self.uwbc_decoder = CategoryMLP(c.dim, c.head_hidden, self.wbc_dim)
        if c.head_init == "fan_in":
            init_heads_fan_in(self)
        self.schedule = fm.FlowSchedule.from_config(c.flow)
        self._layouts: dict[Any, TokenLayout] = {}

    @property
    def video_condition_channels(self) -> int:
        """Channels concatenated to the latents before ``patch_embedding`` (Wan I2V: 4 mask + C first-frame)."""
        return self.config.in_dim - self.config.latent_channels

    def layout(self, latent_hw: tuple[int, int] | None) -> TokenLayout:
        """The (cached) token layout for latents of spatial size ``latent_hw`` (None = no video tokens)."""
        c = self.config
        grid = None if latent_hw is None else VideoGrid(latent_hw[0] // c.patch[1], latent_hw[1] // c.patch[2])
        key = grid
        if key not in self._layouts:
            self._layouts[key] = TokenLayout(
                c.num_blocks,
                c.action_steps_per_block,
                grid,
                c.latent_frames_per_block // c.patch[0],
                has_uwbc=self.structured,
            )
        return self._layouts[key]

    def _video_condition(self, latents: Tensor, first: Tensor) -> Tensor | None:
        """Wan I2V condition channels for ``latents`` (B, C, F, h, w): a 4-channel first-frame mask and the first
        clean latent frame at frame 0 (zeros elsewhere); None for a text-to-video geometry."""
        extra = self.video_condition_channels
        if extra == 0:
            return None
        b, ch, f, h, w = latents.shape
        if extra != I2V_MASK_CHANNELS + ch:
            raise ValueError(
                f"in_dim {self.config.in_dim}: expected latent_channels ({ch}) or 2 * latent_channels + 4 (Wan I2V)"
            )
        mask = torch.zeros(b, I2V_MASK_CHANNELS, f, h, w, dtype=latents.dtype, device=latents.device)
        y = torch.zeros_like(latents)
        if first is not None:
            mask[:, :, :1] = 1
            y[:, :, :1] = first
        return torch.cat([mask, y], dim=1)

    def _embed_video(self, latents: Tensor, first: Tensor | None, frame_offset: int) -> Tensor:
        """Latents (B, C, F, h, w) -> tokens (B, F h' w', dim) through ``patch_embedding`` (with I2V channels)."""
        if self.video_condition_channels:
            b, ch, f, h, w = latents.shape
            full = torch.zeros(b, ch, f + frame_offset, h, w, dtype=latents.dtype, device=latents.device)
            cond = self._video_condition(full, first)[:, :, frame_offset:]
            latents = torch.cat([latents, cond], dim=1)
        x = self.patch_embedding(latents.to(self.patch_embedding.weight.dtype))
        return x.flatten(2).transpose(1, 2)

    def velocity(self, noisy: Streams, sigma: Tensor, cond: Conditioning) -> Streams:
        """Predicted velocities eps - x0 of every noisy stream.

        Args:
            noisy: noisy streams (video required iff ``cond.context_latents`` is given).
            sigma: (B, K) flow time of each prediction block (shared by its V, M and U tokens).
            cond: the conditioning (state, gate, mask, text, clean context latents).
        """
        c = self.config
        k, a = c.num_blocks, c.action_steps_per_block
        if sigma.shape != (noisy.manipulation.shape[0], k):
            raise ValueError(f"sigma shape {tuple(sigma.shape)} != (B, K={k})")
        has_video = cond.context_latents is not None
        if has_video != (noisy.video is not None):
            raise ValueError("noisy video and context latents must be given together")
        layout = self.layout(tuple(cond.context_latents.shape[-2:]) if has_video else None)
        dtype = self.param_dtype
        device = sigma.device

        # per-slot time embeddings: slot 0 = clean (tau 0), slot b = sigma_b; Wan timestep units (x 1000)
        t_slots = torch.cat([torch.zeros_like(sigma[:, :1]), sigma], dim=1) * self.config.flow.num_train_timesteps
        e_time = self.time_embedding(sinusoidal_embedding_1d(c.freq_dim, t_slots).to(dtype))
        e_mod = self.time_projection(e_time).unflatten(-1, (6, c.dim))

        # token embeddings in layout order
        t_steps = fm.per_step(sigma, a) * self.config.flow.num_train_timesteps
        parts = []
        if has_video:
            ctx = cond.context_latents
            first = ctx[:, :, :1]
            parts.append(self._embed_video(ctx, first, 0))
            parts.append(self._embed_video(noisy.video, first, 1))
        m_in = pad_last(noisy.manipulation, c.manipulation_dim, "manipulation")
        u_mask = cond.uwbc_mask
        if self.structured:
            parts.append(self.action_encoder(m_in.to(dtype), t_steps))
            parts.append(self.uwbc_encoder(noisy.uwbc.to(dtype), u_mask, t_steps))
        else:
            maskf = u_mask.to(dtype)
            mono = torch.cat([m_in.to(dtype), noisy.uwbc.to(dtype) * maskf, maskf], dim=-1)
            parts.append(self.action_encoder(mono, t_steps))
        state = pad_last(cond.state, c.state_dim_max, "state").to(dtype)
        parts.append(self.state_encoder(state)[:, None].expand(-1, k, -1))
        x = torch.cat(parts, dim=1)
        assert x.shape[1] == layout.length

        with torch.device("cpu"):  # index math on the CPU, also when built under a meta/cuda device context
            cos, sin = rope_cos_sin(token_angles(layout.rope_family, layout.rope_pos, c.head_dim, c.rope_theta))
        cos, sin = cos.to(device), sin.to(device)
        attn = AttentionContext.build(
            layout, cond.gate, c.casa_beta, backend=c.attention_backend, mask_fill=c.mask_fill
        )
        context = self.text_embedding(cond.text.to(dtype))
        image_context = self.img_emb(cond.image_embeds.to(dtype)) if cond.image_embeds is not None else None
        x = run_blocks(
            self.blocks,
            x,
            e_mod,
            layout.slot_runs,
            cos,
            sin,
            attn,
            context,
            cond.text_mask,
            image_context,
            checkpointing=c.gradient_checkpointing and self.training,
        )

        out_m = self.action_decoder(x[:, layout.slice(M)]).float()
        video = None
        if has_video:
            vs = layout.slice(V)
            runs = tuple((a - vs.start, b - vs.start, t) for a, b, t in layout.slot_runs if vs.start <= a < vs.stop)
            tokens = self.head(x[:, vs], e_time, runs).float()
            grid = (noisy.video.shape[2] // c.patch[0], layout.video.h, layout.video.w)
            video = unpatchify(tokens, grid, c.out_dim, c.patch)
        if self.structured:
            out_u = self.uwbc_decoder(x[:, layout.slice(U)]).float()
            out_m = out_m[..., : noisy.manipulation.shape[-1]]
        else:
            out_u = out_m[..., c.manipulation_dim :]
            out_m = out_m[..., : noisy.manipulation.shape[-1]]
        return Streams(manipulation=out_m, uwbc=out_u, video=video)

    def encode_text(self, instructions: list[str], device: torch.device) -> tuple[Tensor, Tensor | None]:
        """Text features (B, Lt, text_dim) and mask (B, Lt) for the instructions."""
        if self.encoders.text_encoder is None:
            raise RuntimeError("WholeBodyWAM has no text_encoder (pass one, e.g. model.encoders.text.HashTextEncoder)")
        with torch.no_grad():
            out = self.encoders.text_encoder(list(instructions))
        feats, mask = out if isinstance(out, tuple) else (out, None)
        if mask is not None:
            mask = mask.to(device=device, dtype=torch.bool)
            mask = mask | ~mask.any(dim=1, keepdim=True)  # an all-padding row would give NaN
        return feats.to(device), mask

    def encode_video(self, images: Tensor) -> Tensor:
        """Camera frames (B, V, T, 3, H, W) uint8 -> latents (B, C, F, h, w); views tiled side by side."""
        vae = self.encoders.vae
        if vae is None:
            raise RuntimeError("the batch has images but WholeBodyWAM has no vae (e.g. model.encoders.video.PatchVAE)")
        b, nv, t, ch, h, w = images.shape
        video = images.permute(0, 3, 2, 4, 1, 5).reshape(b, ch, t, h, nv * w)
        video = video.float().div(127.5).sub(1.0)
        with torch.no_grad():
            latents = vae.encode(video.to(_module_device(vae, video.device))).to(video.device)
        expected = 1 + self.config.num_blocks * self.config.latent_frames_per_block
        if latents.shape[2] != expected:
            raise ValueError(
                f"images: {t} frames give {latents.shape[2]} latent frames, the preset needs {expected} "
                f"(1 + num_blocks * latent_frames_per_block)"
            )
        return latents

    def _targets(self, batch: Mapping[str, Any]) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """(m, m_mask, u, u_mask) of the batch with masked entries zero; the WBC stream reads ``uwbc`` or, in the
        no-UWBC ablation, ``native_command`` / ``native_command_mask``."""
        m = batch["manipulation"].float()
        m_mask = batch.get("manipulation_mask")
        m_mask = torch.ones_like(m, dtype=torch.bool) if m_mask is None else m_mask.bool()
        if self.config.ablation.wbc_interface == "uwbc":
            u, u_mask = batch["uwbc"].float(), batch["uwbc_mask"].bool()
        else:
            u = batch["native_command"].float()
            u_mask = batch.get("native_command_mask")
            u_mask = torch.ones_like(u, dtype=torch.bool) if u_mask is None else u_mask.bool()
        h = self.config.horizon
        for name, x in (("manipulation", m), ("uwbc", u)):
            if x.shape[1] != h:
                raise ValueError(f"batch field {name}: horizon {x.shape[1]} != preset horizon {h}")
        return fm.apply_mask(m, m_mask), m_mask, fm.apply_mask(u, u_mask), u_mask

    def _conditioning(self, batch: Mapping[str, Any], u_mask: Tensor, device: torch.device):
        text, text_mask = self.encode_text(batch["instruction"], device)
        latents = self.encode_video(batch["images"].to(device)) if "images" in batch else None
        gate = batch["gate"].float().to(device)
        cond = Conditioning(
            state=batch["state"].float().to(device),
            gate=gate,
            uwbc_mask=u_mask,
            text=text,
            text_mask=text_mask,
            context_latents=latents,
            image_embeds=batch.get("image_embeds"),
        )
        return cond, latents

    def loss(self, batch: Mapping[str, Any], generator: torch.Generator | None = None) -> LossOutput:
        """Joint flow-matching loss (paper Eq. 3) of one batch: one flow time per block shared by the streams,
        UWBC averaged over active fields only, manipulation over real dims, video only with cameras."""
        c = self.config
        device = self.param_device
        m0, m_mask, u0, u_mask = (t.to(device) for t in self._targets(batch))
        cond, latents = self._conditioning(batch, u_mask, device)
        b = m0.shape[0]
        times = fm.sample_block_times(self.schedule, b, c.num_blocks, generator=generator, device=device)
        step_sigma = fm.per_step(times.sigma, c.action_steps_per_block)
        step_weight = fm.per_step(times.weight, c.action_steps_per_block)

        eps_m, eps_u = fm.randn_like(m0, generator), fm.randn_like(u0, generator)
        noisy = Streams(
            manipulation=fm.apply_mask(fm.add_noise(m0, eps_m, step_sigma), m_mask),
            uwbc=fm.apply_mask(fm.add_noise(u0, eps_u, step_sigma), u_mask),
        )
        targets = {"manipulation": fm.velocity_target(m0, eps_m), "uwbc": fm.velocity_target(u0, eps_u)}
        masks = {"manipulation": m_mask, "uwbc": u_mask}
        weights = {"manipulation": step_weight, "uwbc": step_weight}
        if latents is not None:
            v0 = latents[:, :, 1:].float()
            eps_v = fm.randn_like(v0, generator)
            frame_sigma = fm.per_step(times.sigma, c.latent_frames_per_block)  # (B, K*F_b)
            noisy.video = fm.add_noise(v0.transpose(1, 2), eps_v.transpose(1, 2), frame_sigma).transpose(1, 2)
            targets["video"] = fm.velocity_target(v0, eps_v)
            weights["video"] = fm.per_step(times.weight, c.latent_frames_per_block)
        pred = self.velocity(noisy, times.sigma, cond).as_dict()
        terms = {}
        for name, target in targets.items():
            if name == "video":  # tokens = latent frames, dims = the frame's C*h*w values
                p = pred[name].transpose(1, 2).flatten(2)
                terms[name] = fm.stream_loss(p, target.transpose(1, 2).flatten(2), weights[name])
            else:
                terms[name] = fm.stream_loss(pred[name], target, weights[name], masks[name])
        total = fm.joint_loss(terms, fm.lambdas_from_config(c.flow))
        return LossOutput(loss=total, terms={k: float(v.detach()) for k, v in terms.items()}, sigma=times.sigma)

    @torch.no_grad()
    def sample(
        self,
        batch: Mapping[str, Any],
        sampler: str | None = None,
        steps: int | None = None,
        generator: torch.Generator | None = None,
    ) -> Prediction:
        """Sample the future chunk for a batch's observation (``manipulation``/``uwbc`` values in the batch are not
        read; their shapes and masks are). The UWBC mask is re-applied after every step.

        Without video all K blocks are independent given the observation (no cross-block attention) and are
        sampled jointly. With video, block i needs the clean blocks < i: blocks are sampled one after another,
        each sampled block becoming clean context for the next (the native mask makes the other blocks' tokens
        invisible to the block being sampled, so the full sequence can be reused)."""
        c = self.config
        sampler = sampler or c.sampler.name
        steps = steps or c.sampler.steps
        device = self.param_device
        _, m_mask, _, u_mask = (t.to(device) for t in self._targets(batch))
        cond, latents = self._conditioning(batch, u_mask, device)
        b = m_mask.shape[0]
        masks = {"manipulation": m_mask, "uwbc": u_mask}

        def project(x: Mapping[str, Tensor]) -> dict[str, Tensor]:
            return {k: fm.apply_mask(v, masks.get(k)) for k, v in x.items()}

        noise = {
            "manipulation": fm.randn_like(m_mask.float(), generator),
            "uwbc": fm.randn_like(u_mask.float(), generator),
        }
        if latents is None:

            def velocity(x, s):
                sig = torch.full((b, c.num_blocks), s, device=device)
                return self.velocity(Streams.from_dict(x), sig, cond).as_dict()

            out = samplers.sample(velocity, noise, sampler=sampler, steps=steps, shift=c.sampler.shift, project=project)
            return Prediction(out["manipulation"], out["uwbc"], u_mask)

        blocks = _BlockSlices(c.latent_frames_per_block, c.action_steps_per_block)
        fb = c.latent_frames_per_block
        context = latents.clone()
        context[:, :, 1:] = 0  # future clean frames are unknown: filled block by block
        cond.context_latents = context
        result = {"video": fm.randn_like(latents[:, :, 1:].float(), generator), **noise}
        for blk in range(c.num_blocks):
            out = samplers.sample(
                self._block_velocity(result, blk, cond, blocks),
                blocks.take(result, blk),
                sampler=sampler,
                steps=steps,
                shift=c.sampler.shift,
                project=lambda x, blk=blk: {k: fm.apply_mask(v, blocks.take(masks, blk).get(k)) for k, v in x.items()},
            )
            blocks.put(result, out, blk)
            context[:, :, 1 + blk * fb : 1 + (blk + 1) * fb] = out["video"]
        return Prediction(result["manipulation"], result["uwbc"], u_mask, video=result["video"])

    def _block_velocity(self, full: dict[str, Tensor], blk: int, cond: Conditioning, blocks: _BlockSlices):
        """The sampler's velocity for prediction block ``blk`` alone: its state is written into a copy of the full
        streams (the other blocks' noisy tokens are invisible to it), the other blocks get sigma = 1."""
        b, k = full["manipulation"].shape[0], self.config.num_blocks

        def velocity(x: Mapping[str, Tensor], s: float) -> dict[str, Tensor]:
            streams = {name: t.clone() for name, t in full.items()}
            blocks.put(streams, x, blk)
            sigma = torch.ones((b, k), device=self.param_device)
            sigma[:, blk] = s
            return blocks.take(self.velocity(Streams.from_dict(streams), sigma, cond).as_dict(), blk)

        return velocity

    @property
    def param_device(self) -> torch.device:
        return self.patch_embedding.weight.device

    @property
    def param_dtype(self) -> torch.dtype:
        return self.patch_embedding.weight.dtype


@dataclass(frozen=True)
class _BlockSlices:
    """The part of each stream that belongs to one prediction block: latent frames (dim 2) or action steps
    (dim 1)."""

    frames_per_block: int
    steps_per_block: int

    def _index(self, name: str, blk: int) -> tuple[slice, ...]:
        if name == "video":
            f = self.frames_per_block
            return (slice(None), slice(None), slice(blk * f, (blk + 1) * f))
        a = self.steps_per_block
        return (slice(None), slice(blk * a, (blk + 1) * a))

    def take(self, streams: Mapping[str, Tensor], blk: int) -> dict[str, Tensor]:
        return {name: t[self._index(name, blk)] for name, t in streams.items()}

    def put(self, streams: dict[str, Tensor], part: Mapping[str, Tensor], blk: int) -> None:
        for name, t in part.items():
            streams[name][self._index(name, blk)] = t


class _Frozen:
    """A plain holder (not an nn.Module) for the frozen text encoder and video autoencoder."""

    def __init__(self, text_encoder=None, vae=None):
        self.text_encoder = text_encoder
        self.vae = vae


def _module_device(obj, default: torch.device) -> torch.device:
    """The device of ``obj``'s first parameter or buffer when it is an nn.Module, else ``default``."""
    if isinstance(obj, nn.Module):
        for t in list(obj.parameters()) + list(obj.buffers()):
            return t.device
    return default


def count_parameters(module: nn.Module) -> int:
    """Number of scalar parameters (works on the meta device)."""
    return sum(p.numel() for p in module.parameters())


def load_backbone_state_dict(model: nn.Module, path: str | Path, *, strict: bool = False) -> dict[str, list[str]]:
    """Load a Wan / DreamZero DiT state dict (safetensors, a file or a directory of shards, from a path the user
    gives) into ``model`` by parameter name. Known prefixes (``model.``, ``diffusion_model.``, ``action_head.model.``)
    are stripped. Returns ``{"missing": [...], "unexpected": [...], "mismatched": [...]}`` (shape mismatches are
    skipped, not loaded); with ``strict`` any of them raises. Nothing is downloaded."""
    from safetensors.torch import load_file

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: backbone weights not found (give the path of a .safetensors file or dir)")
    files = sorted(path.glob("*.safetensors")) if path.is_dir() else [path]
    if not files:
        raise FileNotFoundError(f"{path}: no .safetensors files in the directory")
    state: dict[str, Tensor] = {}
    for file in files:
        state.update(load_file(str(file)))
    prefixes = ("action_head.model.", "diffusion_model.", "model.")
    renamed = {}
    for key, value in state.items():
        for prefix in prefixes:
            if key.startswith(prefix):
                key = key[len(prefix) :]
                break
        renamed[key] = value
    own = model.state_dict()
    mismatched = sorted(k for k in renamed if k in own and own[k].shape != renamed[k].shape)
    loadable = {k: v for k, v in renamed.items() if k in own and k not in mismatched}
    result = model.load_state_dict(loadable, strict=False, assign=any(p.is_meta for p in own.values()))
    report = {
        "missing": sorted(set(result.missing_keys)),
        "unexpected": sorted(k for k in renamed if k not in own),
        "mismatched": mismatched,
    }
    if strict and any(report.values()):
        raise ValueError(
            f"{path}: state dict does not match: " + ", ".join(f"{k} {v[:5]}" for k, v in report.items() if v)
        )
    return report
