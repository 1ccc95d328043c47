"""Shared by the BVH tests: the CMU clip, synthetic hierarchies (a chain, a LAFAN1 T-pose), editing and reading."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.shared_data import CMU_BVH_PARTS, shared_dir
from wbdata.capture.bvh.reader import BvhReader
from wbdata.capture.bvh.skeleton_map import bvh_skeleton
from wbdata.capture.config import IngestConfig
from wbdata.capture.frames import frame_convention
from wbdata.errors import CaptureError
from wbdata.skeleton import smpl24

CMU_PATH = shared_dir().joinpath(*CMU_BVH_PARTS)


CMU_UNIT_M = 0.056444
# Synthetic clips are shorter than the default min_segment_s, and some turn 90 deg between two frames on purpose
# (known-answer FK), which the teleport check (wbdata/capture/discontinuity.py, tested there) would flag.


SHORT = IngestConfig.defaults().with_overrides(min_segment_s=0.0, max_joint_speed_m_s=1e9)


J = {name: i for i, name in enumerate(smpl24().joint_names)}


def split_cmu(text: str) -> tuple[str, list[str]]:
    """(HIERARCHY text up to and including the MOTION line, frame lines)."""
    head, motion = text.split("MOTION\n", 1)
    lines = motion.split("\n")
    return head + "MOTION\n", [line for line in lines[2:] if line.strip()]


def bvh_text(hierarchy: str, frames: list[str], frame_time: str = ".0083333", declared: int | None = None) -> str:
    count = len(frames) if declared is None else declared
    return f"{hierarchy}Frames: {count}\nFrame Time: {frame_time}\n" + "\n".join(frames) + "\n"


def cmu_subset(text: str, num_frames: int = 20) -> str:
    hierarchy, frames = split_cmu(text)
    return bvh_text(hierarchy, frames[:num_frames])


def write(tmp_path: Path, text: str, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def read_error(path: Path, config: IngestConfig = SHORT) -> CaptureError:
    with pytest.raises(CaptureError) as info:
        BvhReader().read(path, config)
    assert str(path) in str(info.value)
    return info.value


def angle_deg(r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) between (..., 3, 3) rotations."""
    rel = np.swapaxes(r_a, -1, -2) @ r_b
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.rad2deg(np.arccos(cos))


CHAIN = """HIERARCHY
ROOT Root
{
  OFFSET 5 5 5
  CHANNELS 6 Zposition Xposition Yposition Xrotation Yrotation Zrotation
  JOINT A
  {
    OFFSET 1 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT B
    {
      OFFSET 0 2 0
      CHANNELS 3 Yrotation Xrotation Zrotation
      End Site
      {
        OFFSET 0 0 3
      }
    }
  }
}
MOTION
Frames: 4
Frame Time: 0.1
3 1 2  0 0 0   0 0 0    0 0 0
3 1 2  0 0 90  0 90 0   0 0 0
3 1 2  0 0 0   90 0 90  0 0 0
3 1 2  0 0 0   0 0 0    90 90 0
"""


LAFAN_BONES = {  # joint: (parent, offset in the parent's frame, cm); bones along +X as in LAFAN1
    "Hips": (None, (0, 0, 0)),
    "LeftUpLeg": ("Hips", (0, 2, 10)),
    "LeftLeg": ("LeftUpLeg", (43, 0, 0)),
    "LeftFoot": ("LeftLeg", (42, 0, 0)),
    "LeftToe": ("LeftFoot", (17, 0, 0)),
    "RightUpLeg": ("Hips", (0, 2, -10)),
    "RightLeg": ("RightUpLeg", (43, 0, 0)),
    "RightFoot": ("RightLeg", (42, 0, 0)),
    "RightToe": ("RightFoot", (17, 0, 0)),
    "Spine": ("Hips", (7, -3, 0)),
    "Spine1": ("Spine", (12, 0, 0)),
    "Spine2": ("Spine1", (12, 0, 0)),
    "Neck": ("Spine2", (26, 0, 0)),
    "Head": ("Neck", (12, 0, 0)),
    "LeftShoulder": ("Spine2", (20, -1, 6)),
    "LeftArm": ("LeftShoulder", (11, 0, 0)),
    "LeftForeArm": ("LeftArm", (33, 0, 0)),
    "LeftHand": ("LeftForeArm", (25, 0, 0)),
    "RightShoulder": ("Spine2", (20, -1, -6)),
    "RightArm": ("RightShoulder", (11, 0, 0)),
    "RightForeArm": ("RightArm", (33, 0, 0)),
    "RightHand": ("RightForeArm", (25, 0, 0)),
}


def lafan_tpose_text(num_frames: int = 3) -> str:
    """LAFAN1-named BVH whose every joint is posed so that the schema's joint_axes describe a T-pose facing +x."""
    skel = bvh_skeleton("lafan1")
    m = frame_convention("yup_face_z").world_to_wbdata
    names = list(LAFAN_BONES)
    glob = {n: m.T @ skel.canonical_to_rest(n).T for n in names}  # M G C = I

    def block(name: str, depth: int) -> str:
        parent, offset = LAFAN_BONES[name]
        pad = "  " * depth
        kind = "ROOT" if parent is None else "JOINT"
        chans = "6 Xposition Yposition Zposition" if parent is None else "3"
        out = f"{pad}{kind} {name}\n{pad}{{\n{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}\n"
        out += f"{pad}  CHANNELS {chans} Zrotation Yrotation Xrotation\n"
        children = [c for c in names if LAFAN_BONES[c][0] == name]
        for child in children:
            out += block(child, depth + 1)
        if not children:
            out += f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 0 0\n{pad}  }}\n"
        return out + f"{pad}}}\n"

    row = [100.0, 95.0, -50.0]
    for n in names:
        parent = LAFAN_BONES[n][0]
        local = glob[n] if parent is None else glob[parent].T @ glob[n]
        with warnings.catch_warnings():  # 90 deg middle angles: scipy warns, the angles still reproduce `local`
            warnings.simplefilter("ignore", UserWarning)
            row += list(Rotation.from_matrix(local).as_euler("ZYX", degrees=True))
    line = " ".join(f"{v:.9f}" for v in row)
    return bvh_text("HIERARCHY\n" + block("Hips", 0) + "MOTION\n", [line] * num_frames, "0.033333")


# GMR (github.com/YanjieZe/GMR, general_motion_retargeting/ik_configs/bvh_lafan1_to_g1.json): the rotation (wxyz)
# GMR appends to each LAFAN1 joint's global rotation to get the G1 link's, and the canonical pose of that G1 link
# in the G1 zero configuration (legs straight, upper arms hanging, forearms pointing forward; G1 URDF).
_DOWN_L, _DOWN_R = Rotation.from_euler("x", -90, degrees=True), Rotation.from_euler("x", 90, degrees=True)
_FWD = Rotation.from_euler("y", -90, degrees=True)


GMR_LAFAN1_TO_G1 = {
    "Hips": ((0.5, 0.5, 0.5, 0.5), Rotation.identity()),
    "Spine2": ((0.5, 0.5, 0.5, 0.5), Rotation.identity()),
    "LeftUpLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "RightUpLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "LeftLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "RightLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "LeftToe": ((-0.70710678, 0.70710678, 0, 0), Rotation.identity()),
    "RightToe": ((-0.70710678, 0.70710678, 0, 0), Rotation.identity()),
    "LeftArm": ((0.5, 0.5, -0.5, -0.5), _DOWN_L),
    "RightArm": ((0.5, 0.5, -0.5, -0.5), _DOWN_R),
    "LeftForeArm": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_L),
    "RightForeArm": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_R),
    "LeftHand": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_L),
    "RightHand": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_R),
}
