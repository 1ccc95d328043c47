"""Shared by the PICO tests: the sample generator, file editing, reading expecting an error, heading frames."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from wbdata.capture.config import IngestConfig
from wbdata.capture.pico.reader import PicoReader
from wbdata.errors import CaptureError
from wbdata.motion import HumanMotion
from wbdata.rotations import quat_wxyz_to_matrix
from wbdata.skeleton import hand26, smpl24

REPO = Path(__file__).resolve().parents[3]
SK = smpl24()
HAND = hand26()
CONFIG = IngestConfig.defaults()
READER = PicoReader()


def _load_generator():
    spec = importlib.util.spec_from_file_location("make_sample_capture", REPO / "tools" / "make_sample_capture.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


GEN = _load_generator()


def write(path: Path, lines: list[str], newline_at_end: bool = True) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + ("\n" if newline_at_end else ""), encoding="utf-8")
    return path


def shift_timestamps(line: str, ns: int) -> str:
    head, sep, tail = line.rpartition('"timeStampNs":')
    digits = len(tail) - len(tail.lstrip("0123456789"))
    return f"{head}{sep}{int(tail[:digits]) + ns}{tail[digits:]}"


def edit(lines: list[str], line_no: int, fn) -> list[str]:
    """Copy of ``lines`` with 1-based line ``line_no`` parsed, changed by fn(frame) in place, and re-serialised."""
    out = list(lines)
    frame = json.loads(out[line_no - 1])
    fn(frame)
    out[line_no - 1] = json.dumps(frame, separators=(",", ":"))
    return out


def read_error(path: Path, config: IngestConfig = CONFIG) -> CaptureError:
    with pytest.raises(CaptureError) as info:
        READER.read(path, config)
    return info.value


def heading_frame(m: HumanMotion, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Subject forward and left (horizontal unit vectors) from the pelvis canonical frame at sample k."""
    rot = quat_wxyz_to_matrix(m.joint_quat_world_wxyz[k, 0])
    fwd = rot[:, 0].copy()
    fwd[2] = 0.0
    fwd /= np.linalg.norm(fwd)
    return fwd, np.array([-fwd[1], fwd[0], 0.0])


def at(m: HumanMotion, t_s: float) -> int:
    return round(t_s * m.fps)
