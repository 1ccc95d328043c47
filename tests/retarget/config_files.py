"""Helpers of the retarget config tests: the packaged data, a changed copy written to a file, rotation angles."""

from __future__ import annotations

import numpy as np
import yaml

from wbdata.retarget.config import config_dir


def rotation_angle_deg(quat_a, quat_b) -> float:
    dot = abs(float(np.dot(quat_a, quat_b)))
    return float(np.degrees(2 * np.arccos(min(1.0, dot))))


def write_config(tmp_path, data, name="custom.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def packaged_data(name="smpl24_pico"):
    return yaml.safe_load((config_dir() / f"{name}.yaml").read_text())
