"""Shared by the pickle-safety tests: the crafted payloads, a GMR dict, a code-running object, the CLI runner."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)], capture_output=True, text=True, cwd=REPO
    )


def json_lines(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines() if line.strip()]


def crafted_dtype_pickle() -> bytes:
    """88 bytes naming only allow-listed globals: ``scalar(dtype('O') with its reference flags cleared, 8 raw
    bytes)``: numpy takes the bytes for an object pointer and segfaults (the red-team example of issue 9)."""
    return (
        b"\x80\x04"
        + b"cnumpy.core.multiarray\nscalar\n"
        + b"cnumpy\ndtype\n"
        + b"\x8c\x01O\x89\x88\x87R"
        + b"(K\x03\x8c\x01|NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb"
        + b"C\x08AAAAAAAA\x86R."
    )


def gmr_dict(num_frames: int = 40, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    root_pos = np.zeros((num_frames, 3))
    root_pos[:, 0] = np.linspace(0.0, 0.5, num_frames)
    root_pos[:, 2] = 0.78
    return {
        "fps": 30,
        "root_pos": root_pos,
        "root_rot": np.tile([0.0, 0.0, 0.0, 1.0], (num_frames, 1)),
        "dof_pos": rng.uniform(-0.3, 0.3, (num_frames, 29)),
        "local_body_pos": np.zeros((num_frames, 3, 3), np.float32),
        "link_body_list": ["pelvis", "left_hip_pitch_link", "torso_link"],
    }


class _Touch:
    """Unpickling this creates ``marker`` (the payload of a malicious file)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch '{self.marker}'",))
