"""Fixtures of the model tests: one small published dataset version, built once per session.

``published``: a registry with ``model_tiny@1.0.0``, published by the real publisher from the synthetic episodes of
tests/dataset/helpers.py (a real RobotMotion within the G1 limits, Dex3 hands, labels of the label-uwbc contract's
shapes, profiles amo and sonic, target profile amo). Five episodes of 40, 47, 54, 9 and 40 frames, at most two per
data file, so reads cross data files and row groups and one episode is shorter than a horizon. Read-only: tests
that tamper with files copy the registry first (:func:`copy_registry`).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch

from tests.dataset.helpers import episode
from wbdata.dataset.episode import EpisodeInput

# The model tests run tiny tensors: one intra-op thread avoids oversubscribing the shared cores (7x faster
# under load, same results).
torch.set_num_threads(1)

TINY_NAME = "model_tiny"
TINY_VERSION = "1.0.0"
TINY_REF = f"{TINY_NAME}@{TINY_VERSION}"
TINY_LENGTHS = (40, 47, 54, 9, 40)


@dataclass(frozen=True)
class Published:
    """A published version and the episodes it was made from (known answers)."""

    root: Path
    ref: str
    path: Path
    episodes: tuple[EpisodeInput, ...]


@pytest.fixture(scope="session")
def published(tmp_path_factory: pytest.TempPathFactory) -> Published:
    from wbdata.dataset.feature_spec import load_feature_spec
    from wbdata.dataset.publishing import publish

    root = tmp_path_factory.mktemp("model_registry") / "reg"
    eps = tuple(episode(i, n) for i, n in enumerate(TINY_LENGTHS))
    spec = load_feature_spec().with_layout(max_episodes_per_file=2)
    version = publish(TINY_NAME, TINY_VERSION, eps, root, spec=spec, parent=None)
    return Published(root=root, ref=TINY_REF, path=version.path, episodes=eps)


def copy_registry(published: Published, dest: Path) -> Path:
    """A writable copy of the registry (file modes and mtimes kept, so the copy opens cleanly)."""
    shutil.copytree(published.root, dest, copy_function=shutil.copy2)
    return dest
