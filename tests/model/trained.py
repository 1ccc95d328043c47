"""A tiny-cpu checkpoint trained on the published version of conftest.py, for the predict and evaluate tests."""

from __future__ import annotations

from pathlib import Path

TRAIN_EPISODES = (0, 1, 2)  # 3 and 4 held out


def train_tiny(published, out: Path, steps: int = 1) -> Path:
    """Train ``steps`` steps on episodes 0-2 for profile amo into ``out``; returns the run directory."""
    from model.run import train_run

    train_run(published.ref, published.root, profile="amo", steps=steps, out=out, episodes=list(TRAIN_EPISODES))
    return out
