"""Shared by the AMASS and body-model tests: synthetic captures of each SMPL family and the config."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.synthetic_smpl import SyntheticModel
from wbdata.capture.amass.reader import AmassReader
from wbdata.capture.config import IngestConfig

WIDTH = {"smpl": 72, "smplh": 156, "smplx": 165}


FAMILIES = list(WIDTH)
# SMPL-24 joint -> model joint name, written out independently of schemas/capture/smpl_families.yaml.


HAND_NAMES = {
    "smpl": ("left_hand", "right_hand"),
    "smplh": ("left_middle1", "right_middle1"),
    "smplx": ("left_middle1", "right_middle1"),
}


C = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float)  # canonical axes -> SMPL rest axes (frames.yaml amass_zup)


READER = AmassReader()


def smpl24_of(model: SyntheticModel, family: str, joints: np.ndarray) -> np.ndarray:
    """Pick the SMPL-24 joints out of (..., J, 3) model joints by name."""
    names = model.joint_names
    index = list(range(22)) + [names.index(n) for n in HAND_NAMES[family]]
    return joints[..., index, :]


def write_capture(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


def capture(family: str, num_frames: int = 40, seed: int = 0, *, pose_scale: float = 0.0, **extra) -> dict:
    rng = np.random.default_rng(seed)
    arrays = {
        "poses": rng.normal(0.0, pose_scale, (num_frames, WIDTH[family])),
        "trans": rng.normal(0.0, 0.5, (num_frames, 3)),
        "betas": np.zeros(16),
        "gender": "neutral",
        "mocap_framerate": np.array(30.0),
    }
    arrays.update(extra)
    return arrays


def config(model_dir: Path | None = None, **kw) -> IngestConfig:
    return IngestConfig.defaults().with_overrides(
        smpl_model_dir=str(model_dir) if model_dir else None, min_segment_s=0.0, **kw
    )
