"""Inference with a trained checkpoint: the future chunk at (episode, frame) of a published version, in physical
units, carrying only the target controller's active UWBC fields; and that prediction as the controller's native
command, through the code ``wbdata export-native`` uses (wbdata.uwbc.native / wbdata.uwbc.io.save_native).

The inference mask is the profile's capability mask on every horizon step (the future labels' validity is not
known at inference; evaluation compares only where the recorded labels are valid, model/evaluate.py). Sampling is
seeded: the same checkpoint, frame and seed give the same prediction.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch


@dataclass(frozen=True)
class FramePrediction:
    """One predicted chunk in physical units.

    Attributes:
        profile: the target controller profile.
        episode_index, frame_index: the conditioning frame.
        uwbc: (H, 56) float32 UWBC commands in the slots' units, exactly 0 where ``mask`` is False.
        mask: (56,) bool the profile's active fields (its capability mask in the dataset version).
        manipulation: (H, D_m) float32 manipulation stream in its feature's units.
        manipulation_names: names of the D_m manipulation components.
        fps: the version's frame rate (the horizon's step rate).
    """

    profile: str
    episode_index: int
    frame_index: int
    uwbc: np.ndarray
    mask: np.ndarray
    manipulation: np.ndarray
    manipulation_names: tuple[str, ...]
    fps: float

    def as_json(self) -> dict[str, Any]:
        return {
            "profile": self.profile,
            "episode": self.episode_index,
            "frame": self.frame_index,
            "fps": self.fps,
            "uwbc": self.uwbc.tolist(),
            "mask": [bool(x) for x in self.mask],
            "manipulation": self.manipulation.tolist(),
            "manipulation_names": list(self.manipulation_names),
        }


def require_uwbc_interface(loaded) -> None:
    """Refuse a checkpoint of the no-UWBC ablation (``ablation.wbc_interface: native``): its WBC stream predicts
    one controller's normalised native commands, which prediction and evaluation do not support.

    Raises:
        RunError: naming the checkpoint.
    """
    from model.run import RunError

    if loaded.config.ablation.wbc_interface != "uwbc":
        raise RunError(
            f"{loaded.path}: a no-UWBC ablation checkpoint (ablation.wbc_interface: native) predicts native "
            "commands; prediction and evaluation support only UWBC checkpoints"
        )


def inference_batch(samples: Sequence[Mapping[str, Any]], profile_mask: np.ndarray) -> dict[str, Any]:
    """Collate dataset samples into a batch for ``model.sample`` with the inference masks: ``uwbc_mask`` = the
    capability mask on every step, ``manipulation_mask`` all True (the recorded future is not read)."""
    from model.data.loader import collate

    batch = collate(samples)
    b, h, d = batch["uwbc"].shape
    batch["uwbc_mask"] = torch.as_tensor(np.asarray(profile_mask, bool)).expand(b, h, d).clone()
    batch["manipulation_mask"] = torch.ones_like(batch["manipulation_mask"])
    batch["uwbc"] = torch.zeros_like(batch["uwbc"])
    return batch


def sample_physical(
    loaded, dataset, batch: Mapping[str, Any], *, sampler: str | None = None, steps: int | None = None, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Sample a batch and denormalise: ((B, H, 56) UWBC physical, 0 where the batch's mask is False; (B, H, D_m)
    manipulation physical)."""
    spec = dataset.spec
    generator = torch.Generator().manual_seed(int(seed))
    pred = loaded.model.sample(batch, sampler=sampler, steps=steps, generator=generator)
    mask = batch["uwbc_mask"].numpy()
    uwbc = loaded.normalizer.to_physical(spec.uwbc.feature, pred.uwbc.float().cpu().numpy(), mask)
    d_m = batch["manipulation"].shape[-1]
    manip = loaded.normalizer.denormalize(spec.manipulation.feature, pred.manipulation[..., :d_m].float().cpu().numpy())
    return uwbc.astype(np.float32), manip.astype(np.float32)


def predict_frame(
    loaded,
    ref: str,
    root: str | Path,
    episode: int,
    frame: int,
    *,
    profile: str | None = None,
    sampler: str | None = None,
    steps: int | None = None,
    seed: int = 0,
) -> FramePrediction:
    """The chunk ``loaded`` predicts at ``frame`` of ``episode`` of the pinned version ``ref``.

    Args:
        loaded: a model.run.LoadedCheckpoint.
        profile: the target controller (default: the one the checkpoint was trained for).
        sampler, steps: default the preset's (UniPC, 16 steps).

    Raises:
        DatasetError: no such episode, or ``frame`` outside it (names the episode and its length).
        RunError: a no-UWBC ablation checkpoint (:func:`require_uwbc_interface`).
    """
    from model.data.source import DatasetError
    from model.run import open_dataset

    require_uwbc_interface(loaded)
    profile = profile or loaded.profile
    source, dataset = open_dataset(
        ref, root, profile, loaded.config, episodes=[episode], verify=False, normalizer=loaded.normalizer
    )
    length = int(dataset.episodes[0]["length"])
    if not 0 <= frame < length:
        raise DatasetError(f"{source.ref}: episode {episode}: frame {frame} outside [0, {length})")
    batch = inference_batch([dataset[frame]], dataset.profile_mask)
    uwbc, manip = sample_physical(loaded, dataset, batch, sampler=sampler, steps=steps, seed=seed)
    return FramePrediction(
        profile=profile,
        episode_index=int(episode),
        frame_index=int(frame),
        uwbc=uwbc[0],
        mask=np.asarray(dataset.profile_mask, bool),
        manipulation=manip[0],
        manipulation_names=tuple(dataset.manipulation_names),
        fps=float(source.fps),
    )


# --------------------------------------------------------------------------------------------- native commands
def snap_categorical(uwbc: np.ndarray, mask: np.ndarray, profile) -> np.ndarray:
    """(H, 56) predicted UWBC with every active slot a ``code_map`` component reads rounded to the nearest of its
    codes (a sampled value is continuous; the controller takes a code)."""
    out = np.array(uwbc, dtype=np.float64, copy=True)
    for comp in profile.native:
        op = comp.from_uwbc
        if op.op != "code_map":
            continue
        slot = op.slots[0]
        if not mask[slot]:
            continue
        codes = np.array(sorted(op.code_map), dtype=np.float64)
        out[:, slot] = codes[np.abs(out[:, slot, None] - codes[None, :]).argmin(axis=1)]
    return out


def to_native(prediction: FramePrediction, profile_name: str | None = None):
    """The prediction as the controller's native command (the mapping of ``wbdata export-native``).

    Returns:
        (native (H, N) float64 in the controller's order and units, NaN where invalid; native_valid (H, N) bool: a
        component is valid where every UWBC slot it reads is active; the Profile).
    """
    from wbdata.uwbc.native import native_valid, uwbc_to_native
    from wbdata.uwbc.profiles import load_profile

    profile = load_profile(profile_name or prediction.profile)
    valid = np.broadcast_to(prediction.mask, prediction.uwbc.shape)
    uwbc = snap_categorical(prediction.uwbc, prediction.mask, profile)
    native = uwbc_to_native(uwbc, profile, valid)
    nvalid = native_valid(valid, profile)
    return np.where(nvalid, native, np.nan), nvalid, profile


def save_native_prediction(path: str | Path, prediction: FramePrediction, extra_meta: Mapping[str, Any] | None = None):
    """Write the prediction as ``export-native``'s native command file (wbdata.uwbc.io.save_native), returns
    its metadata."""
    from wbdata.uwbc.io import save_native
    from wbdata.uwbc.profiles import load_profile

    profile = load_profile(prediction.profile)
    valid = np.broadcast_to(prediction.mask, prediction.uwbc.shape).copy()
    uwbc = snap_categorical(prediction.uwbc, prediction.mask, profile)
    return save_native(path, uwbc, valid, profile, prediction.fps, dict(extra_meta or {}))
