"""Model hyper-parameters as data: :class:`WamConfig` and the presets in ``schemas/model/presets.yaml``.

The YAML file holds ``defaults`` (shared by every preset) and ``presets`` (per-preset overrides, merged one level
deep into the nested sections). Every value lives in the YAML, none in this module.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import pydantic

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_yaml, parse_contract, schemas_root

PRESETS_PATH = "model/presets.yaml"
PRESETS_KIND = "wbdata.model.presets"

PositiveInt = pydantic.PositiveInt
NonNegInt = pydantic.NonNegativeInt


class AblationConfig(Contract):
    """The paper's ablation switches (section Ablation Studies). ``casa_beta = 0`` is the third one (no CASA)."""

    wbc_interface: Literal["uwbc", "native"]
    native_dim: NonNegInt
    structured_streams: bool


class FlowConfig(Contract):
    """Joint flow-matching training settings (model/flow.py)."""

    shift: pydantic.PositiveFloat
    num_train_timesteps: PositiveInt
    time_weighting: Literal["dz_gaussian", "uniform"]
    lambda_video: pydantic.NonNegativeFloat
    lambda_manipulation: pydantic.NonNegativeFloat
    lambda_uwbc: pydantic.NonNegativeFloat


class SamplerConfig(Contract):
    """Inference sampler settings (model/sampler.py)."""

    name: Literal["unipc", "euler"]
    steps: PositiveInt
    shift: pydantic.PositiveFloat


class TrainConfig(Contract):
    """Trainer settings (model/trainer/; DreamZero's recipe: AdamW betas (0.95, 0.999), no decay on biases and
    norms, warmup ratio 0.05 then cosine, grad-norm clip 1.0; paper: lr 1e-5, LoRA r = alpha = 4)."""

    lr: pydantic.PositiveFloat
    weight_decay: pydantic.NonNegativeFloat
    betas: list[float]
    adam_eps: pydantic.PositiveFloat
    warmup_ratio: float = pydantic.Field(ge=0.0, lt=1.0)
    lr_schedule: Literal["cosine", "constant"]
    grad_clip_norm: pydantic.NonNegativeFloat  # 0 = no clipping
    batch_size: PositiveInt
    checkpoint_every: PositiveInt
    log_every: PositiveInt
    seed: NonNegInt
    lora: bool  # True: LoRA adapters on the backbone (model/lora.py), base frozen; False: train every parameter
    lora_rank: PositiveInt
    lora_alpha: pydantic.PositiveFloat
    parallel: Literal["ddp", "fsdp"]  # multi-process wrapper under torchrun (model/trainer/distributed.py)
    grad_accum_steps: PositiveInt  # micro-batches of batch_size per optimizer step and process

    @pydantic.model_validator(mode="after")
    def _check_betas(self) -> TrainConfig:
        if len(self.betas) != 2 or not all(0.0 <= b < 1.0 for b in self.betas):
            raise ValueError(f"betas must be two numbers in [0, 1), found {self.betas}")
        return self


class WamConfig(Contract):
    """Geometry and switches of one WholeBodyWAM network (see the comments in schemas/model/presets.yaml)."""

    name: str
    dim: PositiveInt
    num_layers: PositiveInt
    num_heads: PositiveInt
    ffn_dim: PositiveInt
    freq_dim: PositiveInt
    text_dim: PositiveInt
    text_len: PositiveInt
    image_dim: NonNegInt
    in_dim: PositiveInt
    out_dim: PositiveInt
    patch_size: list[PositiveInt]
    qk_norm: bool
    cross_attn_norm: bool
    eps: pydantic.PositiveFloat
    rope_theta: pydantic.PositiveFloat
    gradient_checkpointing: bool
    attention_backend: Literal["sdpa", "flex", "auto"]
    latent_channels: PositiveInt
    vae_stride: list[PositiveInt]
    latent_frames_per_block: PositiveInt
    num_blocks: PositiveInt
    action_steps_per_block: PositiveInt
    manipulation_dim: PositiveInt
    uwbc_dim: PositiveInt
    state_dim_max: PositiveInt
    head_hidden: PositiveInt
    head_init: Literal["dreamzero", "fan_in"]
    casa_beta: pydantic.NonNegativeFloat
    mask_fill: float
    ablation: AblationConfig
    flow: FlowConfig
    sampler: SamplerConfig
    train: TrainConfig

    @pydantic.model_validator(mode="after")
    def _check_geometry(self) -> WamConfig:
        if self.dim % self.num_heads:
            raise ValueError(f"dim {self.dim} is not divisible by num_heads {self.num_heads}")
        head_dim = self.dim // self.num_heads
        if head_dim % 2:
            raise ValueError(f"head dim {head_dim} must be even for RoPE")
        if len(self.patch_size) != 3 or len(self.vae_stride) != 3:
            raise ValueError("patch_size and vae_stride are (t, h, w) triples")
        if self.mask_fill >= 0:
            raise ValueError(f"mask_fill must be negative, found {self.mask_fill}")
        return self

    @property
    def head_dim(self) -> int:
        return self.dim // self.num_heads

    @property
    def horizon(self) -> int:
        """H = K * A action steps per sample."""
        return self.num_blocks * self.action_steps_per_block

    @property
    def patch(self) -> tuple[int, int, int]:
        return (self.patch_size[0], self.patch_size[1], self.patch_size[2])

    def replace(self, **changes: Any) -> WamConfig:
        """A validated copy with top-level fields replaced (nested sections as dicts or models)."""
        data = self.model_dump()
        for key, value in changes.items():
            data[key] = value.model_dump() if isinstance(value, pydantic.BaseModel) else value
        return parse_contract(WamConfig, data, f"<WamConfig.replace of {self.name}>")


def _merge(defaults: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``defaults`` updated by ``override``; nested mappings are merged one level deep."""
    out = dict(defaults)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def preset_names(path: str | Path = PRESETS_PATH) -> list[str]:
    """Names of the presets in the presets file."""
    return list(_load_presets_file(path)[1].keys())


def _load_presets_file(path: str | Path) -> tuple[Path, dict[str, Any], dict[str, Any]]:
    path = Path(path)
    if not path.is_absolute():
        path = schemas_root() / path
    data = load_yaml(path)
    if data.get("schema") != PRESETS_KIND:
        raise SchemaError(path, "schema", f"expected '{PRESETS_KIND}', found {data.get('schema')!r}")
    if data.get("version") != 1:
        raise SchemaError(path, "version", f"expected 1, found {data.get('version')!r}")
    unknown = sorted(set(data) - {"schema", "version", "defaults", "presets"})
    if unknown:
        raise SchemaError(path, unknown[0], "unknown key (known: defaults, presets, schema, version)")
    defaults, presets = data.get("defaults"), data.get("presets")
    if not isinstance(defaults, dict):
        raise SchemaError(path, "defaults", "expected a mapping")
    if not isinstance(presets, dict) or not presets:
        raise SchemaError(path, "presets", "expected a non-empty mapping")
    return path, presets, defaults


def load_preset(name: str, path: str | Path = PRESETS_PATH, **overrides: Any) -> WamConfig:
    """The preset ``name`` (e.g. ``"tiny-cpu"``) as a validated :class:`WamConfig`; ``overrides`` replace
    top-level keys after the merge (nested sections merged one level deep). Errors name the file and the key
    ``presets.<name>.<field>``."""
    file, presets, defaults = _load_presets_file(path)
    if name not in presets:
        raise SchemaError(file, f"presets.{name}", f"unknown preset (known: {', '.join(presets)})")
    entry = presets[name]
    if not isinstance(entry, dict):
        raise SchemaError(file, f"presets.{name}", "expected a mapping")
    data = _merge(_merge(defaults, entry), overrides)
    data["name"] = name
    return parse_contract(WamConfig, data, file, prefix=f"presets.{name}")
