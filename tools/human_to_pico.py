#!/usr/bin/env python3
"""Write a HumanMotion (e.g. a CMU BVH clip) as a PICO 4 Ultra / XRoboToolkit recording (``trackingData_*.txt``).

A test and benchmark helper, not a runtime dependency of wbdata: it lets a real studio clip be delivered to the
pipeline the way a PICO user's capture is (``wbdata/capture/pico/reader.py`` reads it back), e.g. CMU 01_01 at 120 Hz as a
60 Hz PICO recording that the reader resamples to its default 50 Hz.

What is written (format of ``tools/make_sample_capture.py``: a header line, then one JSON frame per line):

- frames: every ``decimate``-th frame of the motion (120 Hz -> 60 Hz for decimate 2), stamped at their own times
  (``timeStampNs``, ns from ``START_NS``), so the recording's rate is ``human.fps / decimate``;
- ``Body.joints``: the 24 SMPL-24 joints, ``"x,y,z,qx,qy,qz,qw"`` in the OpenXR world (Y up, +Z back):
  ``p_xr = A @ p_wbdata``, ``R_xr = A @ R_pico @ A^T`` (PICO joint frames are the world axes in T-pose, as
  ``schemas/capture/frames.yaml`` ``openxr`` says; A is its ``world_to_wbdata`` transposed);
- ``R_pico``, the joint orientation a PICO body tracker reports, in canonical axes: the motion's own orientation
  with its source skeleton's rest-pose offset removed, ``q_pico = q_src (x) off_src (x) off_pico^-1``, where
  ``off_src`` / ``off_pico`` are the rotation offsets of the two retarget configs for the target that tracks that
  joint (``bvh_cmu_cgspeed`` / ``smpl24_pico``). For CMU that turns the thighs and shanks by the rig's 20 deg rest
  splay (see ``schemas/retarget/bvh_cmu_cgspeed.yaml``); every other joint is unchanged. Without this a PICO-format
  clip would carry joint frames that disagree with its own bone directions (``raw=True`` writes them so, to measure
  what that does);
- a headset pose on the head (head frame, no offset); no hands, no controllers (zero pose, untracked).

Usage: ``python tools/human_to_pico.py CLIP.bvh OUT.txt [--decimate 2]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: wbdata (x forward, y left, z up) -> OpenXR (x right, y up, z back) coordinates: p_xr = A @ p_wb.
A_WB_TO_XR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
#: A device frame (OpenXR: +X right, +Y up, +Z back) in canonical axes (x forward, y left, z up).
DEVICE_IN_CANONICAL = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Unix time of the first frame line, ns.
START_NS = 1_773_483_667_123_000_000
#: Decimal places of the pose strings (0.01 mm; far below tracking noise: the clip stays "clean").
DECIMALS = 5
ZERO_POSE = "0,0,0,0,0,0,1"
ZERO_MOTION = "0,0,0,0,0,0"


def rest_correction_wxyz(
    source_config: str = "bvh_cmu_cgspeed", pico_config: str = "smpl24_pico"
) -> dict[str, np.ndarray]:
    """Human joint name -> (4,) wxyz rotation ``off_src (x) off_pico^-1`` (right-multiplied), for joints whose
    offsets differ between the two retarget configs (see the module docstring)."""
    from scipy.spatial.transform import Rotation

    from wbdata.retarget.config import load_config

    src = {t.human_joint: t.rotation_offset_wxyz for t in load_config(source_config).targets}
    dst = {t.human_joint: t.rotation_offset_wxyz for t in load_config(pico_config).targets}
    out = {}
    for joint, off_src in src.items():
        if joint in dst and not np.allclose(off_src, dst[joint]):
            rel = (
                Rotation.from_quat(off_src, scalar_first=True) * Rotation.from_quat(dst[joint], scalar_first=True).inv()
            )
            out[joint] = rel.as_quat(scalar_first=True)
    return out


def pico_joint_quat_wxyz(human, raw: bool = False) -> np.ndarray:
    """(T, 24, 4) joint orientations as a PICO tracker reports them (canonical axes), see the module docstring."""
    from wbdata.rotations import quat_multiply_wxyz
    from wbdata.skeleton import smpl24

    quat = np.array(human.joint_quat_world_wxyz, dtype=np.float64)
    if raw:
        return quat
    names = smpl24().joint_names
    for joint, rel in rest_correction_wxyz().items():
        j = names.index(joint)
        quat[:, j] = quat_multiply_wxyz(quat[:, j], np.broadcast_to(rel, quat[:, j].shape))
    return quat


def _num(v: float) -> str:
    s = f"{v:.{DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def pose_strings(pos_wb: np.ndarray, rot_xr: np.ndarray) -> np.ndarray:
    """(..., 3) wbdata positions and (..., 3, 3) OpenXR-world rotations -> (...) "x,y,z,qx,qy,qz,qw" strings."""
    from scipy.spatial.transform import Rotation

    p = pos_wb @ A_WB_TO_XR.T
    q = Rotation.from_matrix(rot_xr.reshape(-1, 3, 3)).as_quat(canonical=True).reshape(*rot_xr.shape[:-2], 4)
    vals = np.concatenate([p, q], axis=-1).reshape(-1, 7)
    return np.array([",".join(_num(v) for v in row) for row in vals]).reshape(pos_wb.shape[:-1])


def pico_lines(human, decimate: int = 2, raw: bool = False) -> list[str]:
    """Every line (without newline) of the PICO recording of ``human`` at ``human.fps / decimate`` Hz."""
    from wbdata.rotations import quat_wxyz_to_matrix

    if decimate < 1:
        raise ValueError(f"decimate: expected >= 1, got {decimate}")
    keep = np.arange(0, human.num_frames, decimate)
    pos = np.asarray(human.joint_pos_world_m)[keep]
    glob = quat_wxyz_to_matrix(pico_joint_quat_wxyz(human, raw)[keep])  # (F, 24, 3, 3) canonical joint frames
    body = pose_strings(pos, A_WB_TO_XR @ glob @ A_WB_TO_XR.T)
    head_j = 15  # SMPL-24 Head
    head = pose_strings(pos[:, head_j], A_WB_TO_XR @ glob[:, head_j] @ DEVICE_IN_CANONICAL)
    stamps_ns = START_NS + np.round(np.asarray(human.timestamps_s)[keep] * 1e9).astype(np.int64)
    header = {
        "notice": "This is the timestamp and head pose information when obtaining the image for the first frame.",
        "timeStampNs": int(stamps_ns[0]),
        "cameraExtrinsics": "converted mocap: no camera",
        "cameraIntrinsics": "converted mocap: no camera",
    }
    lines = [json.dumps(header, separators=(",", ":"))]
    controller = {
        "axisX": 0.0,
        "axisY": 0.0,
        "axisClick": False,
        "grip": 0.0,
        "trigger": 0.0,
        "primaryButton": False,
        "secondaryButton": False,
        "menuButton": False,
        "pose": ZERO_POSE,
    }
    for k in range(len(keep)):
        frame = {
            "predictTime": round(5412345678.0 + (stamps_ns[k] - stamps_ns[0]) * 1e-3, 1),
            "appState": {"focus": True},
            "Head": {"pose": head[k], "status": 3},
            "Controller": {"left": controller, "right": controller},
            "Body": {"joints": [{"p": body[k, j], "t": 0, "va": ZERO_MOTION, "wva": ZERO_MOTION} for j in range(24)]},
            "timeStampNs": int(stamps_ns[k]),
            "Input": 2,
        }
        lines.append(json.dumps(frame, separators=(",", ":")))
    return lines


def write_pico(human, out: str | Path, decimate: int = 2, raw: bool = False) -> Path:
    """Write the PICO recording of ``human`` to ``out`` (see :func:`pico_lines`); returns the path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(pico_lines(human, decimate, raw)) + "\n", encoding="utf-8")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clip", type=Path, help="any capture wbdata reads (first segment is written)")
    parser.add_argument("out", type=Path)
    parser.add_argument("--decimate", type=int, default=2, help="keep every n-th frame [default: 2]")
    parser.add_argument("--raw", action="store_true", help="keep the source's joint frames (no rest correction)")
    args = parser.parse_args(argv)
    from wbdata.capture.registry import read_capture

    human = read_capture(args.clip).segments[0]
    path = write_pico(human, args.out, args.decimate, args.raw)
    print(f"wrote {path}: {len(range(0, human.num_frames, args.decimate))} frames at {human.fps / args.decimate:g} Hz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
