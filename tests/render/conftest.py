"""Fixtures of the renderer tests: robot motions, small renderers, and scene/rig files written for a test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from wbdata.motion import RobotMotion
from wbdata.schema import load_yaml, schemas_root


def standing_motion(num_frames: int = 3, yaw_rad=0.0, fps: float = 30.0, seed: int | None = None) -> RobotMotion:
    """The G1 at the origin, pelvis at the default height, turned by ``yaw_rad`` (a number or (T,)); with ``seed``,
    random joint angles within +-0.3 rad (shoulders and elbows bent: the wrists move)."""
    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (num_frames,))
    quat = np.stack([np.cos(yaw / 2), np.zeros(num_frames), np.zeros(num_frames), np.sin(yaw / 2)], axis=1)
    q = np.zeros((num_frames, 29))
    if seed is not None:
        q = np.random.default_rng(seed).uniform(-0.3, 0.3, size=(num_frames, 29))
    return RobotMotion(
        root_pos_world_m=np.tile([0.1, -0.2, 0.793], (num_frames, 1)),
        root_quat_world_wxyz=quat,
        joint_pos_rad=q,
        fps=fps,
    )


def write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def default_scene_data() -> dict:
    return load_yaml(schemas_root() / "render/scenes/default.yaml")


def default_rig_data() -> dict:
    return load_yaml(schemas_root() / "render/rigs/g1_d435i.yaml")


@pytest.fixture(autouse=True)
def _embedded_geometry(monkeypatch):
    """Render the embedded geometry unless a test passes the official directory itself."""
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
