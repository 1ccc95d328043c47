"""A training run on a pinned published version, and a trained checkpoint loaded back for inference: what
``wbdata train`` / ``wbdata predict`` / ``wbdata eval`` and ``wbdata.api.train`` drive (the trainer itself is
model/trainer/, the data model/data/).

- :func:`train_run`: open ``NAME@X.Y.Z`` (refused unpinned; every file hash verified before the first step), build
  the preset's WholeBodyWAM with the CPU stand-in encoders, train ``steps`` optimizer steps in total into ``out``
  (resuming from its latest checkpoint, whose recorded config and data are then required to match).
- :func:`load_checkpoint`: a run directory (its latest checkpoint) or one ``step-*`` directory -> the model with
  its trained weights, its config, its normaliser and data record.

Text is encoded with the hashing stand-in (model.encoders.text.HashTextEncoder) and camera frames with the exact
patch autoencoder (PatchVAE): the presets that train on CPU need nothing else, and nothing downloads. Real umT5 /
Wan-VAE weights are loaded from user paths in Python (model.encoders.pretrained.load_umt5 / load_wan_vae), not here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from wbdata.errors import WbdataError


class RunError(WbdataError):
    """A run or checkpoint that cannot be used as asked (the message names the directory or file and why)."""


def build_model(config, seed: int):
    """The WholeBodyWAM of ``config`` with the stand-in encoders, initialised from ``seed`` (torch's global RNG is
    seeded and restored, so building a model does not disturb the caller's random stream)."""
    from model.encoders.text import HashTextEncoder
    from model.encoders.video import PatchVAE
    from model.wam import WholeBodyWAM

    state = torch.get_rng_state()
    try:
        torch.manual_seed(int(seed))
        return WholeBodyWAM(config, text_encoder=HashTextEncoder(config.text_dim, config.text_len), vae=PatchVAE())
    finally:
        torch.set_rng_state(state)


def _image_offsets(config, source) -> tuple[int, ...]:
    """Camera frame offsets of a sample (one frame at t, then 4 K F_b over the horizon, Wan-VAE geometry)."""
    if not source.video_keys:
        return (0,)
    from model.data.samples import video_frame_offsets

    frames = 1 + config.vae_stride[0] * config.num_blocks * config.latent_frames_per_block
    return tuple(int(o) for o in video_frame_offsets(config.horizon, frames))


def open_dataset(
    ref: str,
    root: str | Path,
    profile: str,
    config,
    *,
    episodes: Sequence[int] | None = None,
    verify: bool = True,
    normalizer=None,
):
    """(source, WamDataset) of the pinned version ``ref`` for ``config``'s horizon and ``profile``'s mask.

    Raises:
        RegistryError: unpinned ``ref``. IntegrityError: a file changed after publishing (``verify``; names it).
        DatasetError: no such profile or episode.
    """
    from model.data.loader import WamDataset
    from model.data.source import open_pinned

    source = open_pinned(ref, root, verify=verify)
    dataset = WamDataset(
        source,
        profile,
        config.horizon,
        episodes=episodes,
        normalizer=normalizer,
        image_offsets=_image_offsets(config, source),
        native=config.ablation.wbc_interface == "native",
    )
    return source, dataset


#: ``wbdata train --ablation``: the paper's ablations as config overrides (schemas/model/presets.yaml ``ablation``).
ABLATION_OVERRIDES: dict[str, dict[str, Any]] = {
    "no-uwbc": {"ablation": {"wbc_interface": "native"}},
    "no-casa": {"casa_beta": 0.0},
    "monolithic": {"ablation": {"structured_streams": False}},
}


def ablation_overrides(name: str | None) -> dict[str, Any]:
    """The config overrides of the ablation ``name`` (None: none).

    Raises:
        RunError: an unknown ablation (names the known ones).
    """
    if name is None:
        return {}
    if name not in ABLATION_OVERRIDES:
        raise RunError(f"unknown ablation '{name}' (known: {', '.join(ABLATION_OVERRIDES)})")
    return {k: dict(v) if isinstance(v, dict) else v for k, v in ABLATION_OVERRIDES[name].items()}


def native_config(config, profile: str, load):
    """``config`` with ``ablation.native_dim`` set to ``profile``'s native width when it asks for the native
    interface with ``native_dim`` 0 (``load(native_dim)`` rebuilds the config with that override).

    Raises:
        RunError: ``native_dim`` set to another width than the profile's (names both).
    """
    if config.ablation.wbc_interface != "native":
        return config
    from wbdata.uwbc.profiles import load_profile

    expected = int(load_profile(profile).native_dim)
    if config.ablation.native_dim == 0:
        return load(expected)
    if config.ablation.native_dim != expected:
        raise RunError(
            f"ablation.native_dim is {config.ablation.native_dim}, but profile '{profile}' has {expected} native "
            f"command components: set native_dim to {expected} (or 0 to take the profile's width)"
        )
    return config


def train_run(
    dataset: str,
    root: str | Path,
    *,
    profile: str,
    preset: str = "tiny-cpu",
    steps: int,
    out: str | Path,
    episodes: Sequence[int] | None = None,
    num_workers: int = 0,
    progress: bool = False,
    on_log: Callable[[dict[str, Any]], None] | None = None,
    overrides: dict[str, Any] | None = None,
):
    """Train ``preset`` on the pinned version ``dataset`` for ``profile``, ``steps`` optimizer steps in total.

    A run directory that holds a checkpoint is resumed: its recorded config is used (the preset named must be the
    one it was trained with; ``overrides`` are refused on resume), and the trainer refuses other data (content
    hash, profile, episodes, horizon). ``on_log`` is called with the metrics record of every logged step (the
    preset's ``train.log_every`` and the last step), as the metrics file holds them. Returns the trainer's
    TrainResult.

    Raises:
        RegistryError / IntegrityError / DatasetError: see :func:`open_dataset`. RunError: the run directory holds
        another preset's run.
    """
    from model.config import WamConfig, load_preset
    from model.data.loader import WamDataset
    from model.data.source import open_pinned
    from wbdata.schema import parse_contract

    if steps < 1:
        raise RunError(f"--steps must be >= 1, found {steps}")
    source = open_pinned(dataset, root, verify=True)  # refusals first, before the trainer's imports
    from model.trainer import latest_checkpoint, train
    from model.trainer.distributed import distributed

    out = Path(out)
    latest = latest_checkpoint(out) if out.is_dir() else None
    if latest is not None:
        saved = latest.record.get("config") or {}
        if saved.get("name") != preset:
            raise RunError(f"{latest.path}: the run was trained with preset '{saved.get('name')}', not '{preset}'")
        if overrides:
            raise RunError(f"{out}: resuming a run takes its recorded config; overrides are not allowed")
        config = parse_contract(WamConfig, saved, latest.path / "trainer.json", prefix="config")
    else:
        overrides = dict(overrides or {})
        config = load_preset(preset, **overrides)

        def with_native_dim(width: int):
            ablation = {**dict(overrides.get("ablation") or {}), "native_dim": width}
            return load_preset(preset, **{**overrides, "ablation": ablation})

        config = native_config(config, profile, with_native_dim)
    data = WamDataset(
        source,
        profile,
        config.horizon,
        episodes=episodes,
        image_offsets=_image_offsets(config, source),
        native=config.ablation.wbc_interface == "native",
    )
    every = config.train.log_every
    with distributed() as ctx:  # one process, or the torchrun process group (model/trainer/distributed.py)
        lead = ctx.is_main

        def on_step(record: dict[str, Any]) -> None:
            if lead and on_log is not None and (record["step"] % every == 0 or record["step"] == steps):
                on_log(record)

        model = build_model(config, config.train.seed).to(ctx.device)
        return train(
            config,
            data,
            model,
            out,
            steps,
            num_workers=num_workers,
            progress=progress and lead,
            on_step=on_step,
            dist=ctx,
        )


@dataclass
class LoadedCheckpoint:
    """A trained model ready for inference.

    Attributes:
        path: the checkpoint directory (``RUN/checkpoints/step-*``).
        step: its optimizer step.
        model: the WholeBodyWAM in eval mode with the trained weights (LoRA adapters merged).
        config: its WamConfig.
        normalizer: the version's normaliser the run trained with (predictions are denormalised by it).
        data_record: model.data's record of the training data (dataset, content hash, profile, episodes, ...).
    """

    path: Path
    step: int
    model: Any
    config: Any
    normalizer: Any
    data_record: dict[str, Any]

    @property
    def profile(self) -> str:
        return str(self.data_record["profile"])

    @property
    def trained_episodes(self) -> list[int] | None:
        """The training episodes, or None when the run used every episode of its version."""
        episodes = self.data_record.get("episodes", "all")
        return None if episodes == "all" else [int(e) for e in episodes]


def resolve_checkpoint(path: str | Path):
    """A run directory -> its latest complete checkpoint; a ``step-*`` directory -> that one.

    Raises:
        RunError: neither (names the path).
    """
    from model.trainer.checkpoint import FORMAT, Checkpoint, latest_checkpoint

    path = Path(path)
    if (path / "trainer.json").is_file():
        import json

        record = json.loads((path / "trainer.json").read_text())
        if record.get("format") != FORMAT:
            raise RunError(f"{path / 'trainer.json'}: format {record.get('format')!r}, expected {FORMAT!r}")
        return Checkpoint(path, int(record["step"]), record)
    if not path.is_dir():
        raise RunError(f"{path}: no such checkpoint or run directory")
    latest = latest_checkpoint(path)
    if latest is None:
        raise RunError(f"{path}: holds no checkpoint (a run directory has checkpoints/step-*/)")
    return latest


def load_checkpoint(path: str | Path) -> LoadedCheckpoint:
    """Load a checkpoint (see :func:`resolve_checkpoint`) for inference.

    Raises:
        RunError: no checkpoint there, it lacks the data record or normaliser (not a model.data run), or it is a
            LoRA checkpoint (adapters only: the base weights are the user's, load them in Python with
            model.wam.load_backbone_state_dict and model.lora).
    """
    from model.config import WamConfig
    from model.data.normalize import Normalizer
    from wbdata.schema import parse_contract

    ckpt = resolve_checkpoint(path)
    record = ckpt.record
    if record.get("data_record") is None:
        raise RunError(f"{ckpt.path / 'trainer.json'}: no data_record (not trained on a published version)")
    config = parse_contract(WamConfig, record["config"], ckpt.path / "trainer.json", prefix="config")
    if config.train.lora:
        raise RunError(
            f"{ckpt.path}: a LoRA checkpoint holds adapters only; load its base weights in Python "
            "(model.wam.load_backbone_state_dict) before the adapters"
        )
    extras = ckpt.extras()
    norm = {k.split(".", 1)[1]: v for k, v in extras.items() if k.startswith("normalizer.")}
    if not norm:
        raise RunError(f"{ckpt.path / 'extras.safetensors'}: no normaliser tensors")
    model = build_model(config, config.train.seed)
    _load_parameters(model, ckpt.model_state(), ckpt.path / "model.safetensors")
    model.eval()
    return LoadedCheckpoint(
        path=ckpt.path,
        step=ckpt.step,
        model=model,
        config=config,
        normalizer=Normalizer.from_state_dict(norm),
        data_record=dict(record["data_record"]),
    )


def _load_parameters(model, state, where: Path) -> None:
    """Copy a full run's saved parameters into ``model`` (every parameter, same shapes; without importing peft,
    which model.lora needs and a full checkpoint does not).

    Raises:
        RunError: a parameter missing, unknown or of another shape (names it and ``where``).
    """
    params = dict(model.named_parameters())
    missing = sorted(set(params) - set(state))
    unknown = sorted(set(state) - set(params))
    if missing or unknown:
        what = f"lacks parameter {missing[0]}" if missing else f"has parameter {unknown[0]} the model lacks"
        raise RunError(f"{where}: {what} (another preset or model version?)")
    with torch.no_grad():
        for name, value in state.items():
            if params[name].shape != value.shape:
                raise RunError(f"{where}: {name} has shape {tuple(value.shape)}, the model {tuple(params[name].shape)}")
            params[name].copy_(value)
