"""PICO poses -> the wbdata world (``schemas/capture/frames.yaml``, convention ``openxr``: right-handed, Y up,
+Z back; M is its ``world_to_wbdata``, C its ``canonical_to_joint_rest``).

- positions (body, hands, devices): ``p_wbdata = M @ p_source`` (Z-up world; the source's forward -Z becomes +x).
- body joint orientations: ``R_wbdata = M @ R_source @ C``, the canonical joint frame of ``wbdata/motion.py``
  (x forward, y left, z up in T-pose), because PICO body joint frames in T-pose are +X right, +Y up, +Z back.
- hand joint and device orientations: ``R_wbdata = M @ R_source``, the source's own frame re-expressed in the
  Z-up world: column 0 of the matrix is the frame's +X (right), column 1 its +Y (up; the back of the hand for hand
  joints), column 2 its +Z (back). The headset looks along -column 2; a hand joint's bone points along -column 2.
- ``config.pico_handedness == "left"`` mirrors Z first (z -> -z, quaternion (x, y, z, w) -> (-x, -y, z, w)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbdata.capture.frames import FrameConvention
from wbdata.capture.pico.format import IDENTITY_WXYZ, PicoFormat
from wbdata.capture.pico.parse import RawRecording
from wbdata.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix, quat_xyzw_to_wxyz


def mirror_z(poses: np.ndarray) -> np.ndarray:
    """Mirror x,y,z,qx,qy,qz,qw poses through the XY plane: z -> -z, (qx, qy, qz, qw) -> (-qx, -qy, qz, qw)."""
    out = poses.copy()
    out[..., 2] *= -1.0
    out[..., 3:5] *= -1.0
    return out


def pose_quat_wxyz(poses: np.ndarray) -> np.ndarray:
    """(..., 7) poses -> (..., 4) unit wxyz quaternions (zero quaternions of untracked poses -> identity)."""
    q = quat_xyzw_to_wxyz(poses[..., 3:7])
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(norm > 1e-9, q / np.where(norm > 1e-9, norm, 1.0), IDENTITY_WXYZ)


def to_wbdata(poses: np.ndarray, conv: FrameConvention, joint_frames: bool) -> tuple[np.ndarray, np.ndarray]:
    """(..., 7) source poses -> (..., 3) positions (m) and (..., 4) wxyz quaternions in the wbdata world.

    ``joint_frames``: body joints (canonical frames, M R C); otherwise the source's frame re-expressed (M R).
    """
    rot = quat_wxyz_to_matrix(pose_quat_wxyz(poses))
    rot = conv.rotations(rot) if joint_frames else conv.world_to_wbdata @ rot
    return conv.positions(poses[..., :3]), matrix_to_quat_wxyz(rot)


@dataclass
class Channels:
    """Per-frame arrays to resample together (wbdata world), by channel name."""

    positions: dict[str, np.ndarray] = field(default_factory=dict)
    quaternions_wxyz: dict[str, np.ndarray] = field(default_factory=dict)
    flags: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, name: str, pos_m: np.ndarray, quat_wxyz: np.ndarray, flag: np.ndarray) -> None:
        self.positions[name], self.quaternions_wxyz[name], self.flags[name] = pos_m, quat_wxyz, flag


def tracked_sources(raw: RawRecording, fmt: PicoFormat) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Device name -> (poses (F, 7), tracked (F,)) for every device that appears in the file."""
    names = fmt.devices
    out = {}
    if raw.head_seen:
        out[names["head"]] = (raw.head, raw.head_valid)
    for side, key in enumerate(("left_controller", "right_controller")):
        if raw.controller_seen[side]:
            out[names[key]] = (raw.controllers[:, side], raw.controller_valid[:, side])
    for sn, (poses, present) in sorted(raw.trackers.items()):
        out[names["tracker_prefix"] + sn] = (poses, present)
    return out
