"""Shared by the robot-file tests: known motions, writers of each format from known arrays, the config."""

from __future__ import annotations

import dataclasses
import io
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np

from wbdata.capture.config import IngestConfig
from wbdata.motion import RobotMotion
from wbdata.skeleton import g1_joint_names

NUM_FRAMES = 60  # 1.18 s at 50 Hz: longer than the default min_segment_s (1 s)

# Non-symmetric unit quaternions (wxyz) whose float64 norm is exactly 1.0, so renormalising leaves them
# bit-identical and the reader's output can be compared exactly.
QUAT_A_WXYZ = np.array([0.7059025442445032, 0.3480365654178443, -0.4186604062930267, 0.45309558744689377])
QUAT_B_WXYZ = np.array([0.42859456543367414, 0.6432851433954004, 0.23160300841438622, -0.590636071757292])

# Isaac Lab's breadth-first G1 articulation order (what BeyondMimic's csv_to_npz writes).
ISAACLAB_ORDER = (
    "left_hip_pitch_joint", "right_hip_pitch_joint", "waist_yaw_joint",
    "left_hip_roll_joint", "right_hip_roll_joint", "waist_roll_joint",
    "left_hip_yaw_joint", "right_hip_yaw_joint", "waist_pitch_joint",
    "left_knee_joint", "right_knee_joint",
    "left_shoulder_pitch_joint", "right_shoulder_pitch_joint",
    "left_ankle_pitch_joint", "right_ankle_pitch_joint",
    "left_shoulder_roll_joint", "right_shoulder_roll_joint",
    "left_ankle_roll_joint", "right_ankle_roll_joint",
    "left_shoulder_yaw_joint", "right_shoulder_yaw_joint",
    "left_elbow_joint", "right_elbow_joint",
    "left_wrist_roll_joint", "right_wrist_roll_joint",
    "left_wrist_pitch_joint", "right_wrist_pitch_joint",
    "left_wrist_yaw_joint", "right_wrist_yaw_joint",
)  # fmt: skip


@dataclasses.dataclass
class Known:
    """Known motion in wbdata conventions (wxyz, SDK order)."""

    root_pos_m: np.ndarray
    root_quat_wxyz: np.ndarray
    joint_pos_rad: np.ndarray

    @property
    def root_quat_xyzw(self) -> np.ndarray:
        return self.root_quat_wxyz[:, [1, 2, 3, 0]]

    def columns(self, names: tuple[str, ...]) -> np.ndarray:
        """Joint columns in the order of ``names``."""
        sdk = g1_joint_names()
        return self.joint_pos_rad[:, [sdk.index(n) for n in names]]


def _known(num_frames: int = NUM_FRAMES) -> Known:
    t = np.arange(num_frames)
    root = np.stack([0.01 * t, -0.02 * t + 0.5, 0.79 + 0.001 * t], axis=1)
    quat = np.where((t % 2 == 0)[:, None], QUAT_A_WXYZ, QUAT_B_WXYZ)
    # every joint column distinct and inside +-2 rad, so a column swap or unit error shows
    joints = 0.05 * (np.arange(29)[None, :] - 14) + 0.01 * np.sin(0.3 * t)[:, None]
    return Known(root, quat, joints)


def _config(**overrides) -> IngestConfig:
    return IngestConfig.defaults().with_overrides(**overrides)


def _only_motion(result) -> RobotMotion:
    assert len(result.segments) == 1
    motion = result.segments[0]
    assert isinstance(motion, RobotMotion)
    return motion


def _assert_motion_equals(motion: RobotMotion, known: Known, fps: float) -> None:
    np.testing.assert_array_equal(motion.root_pos_world_m, known.root_pos_m)
    np.testing.assert_array_equal(motion.root_quat_world_wxyz, known.root_quat_wxyz)
    np.testing.assert_array_equal(motion.joint_pos_rad, known.joint_pos_rad)
    assert motion.fps == fps
    assert motion.joint_names == g1_joint_names()
    assert motion.frame_valid.all()


class _Evil:
    """Pickles to a call of os.system that would create ``marker``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch '{self.marker}'",))


def _write_npz(path: Path, **arrays) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return path


def _holosoma_npz(path: Path, known: Known, **extra) -> Path:
    joint_pos = np.concatenate([known.root_pos_m, known.root_quat_wxyz, known.joint_pos_rad], axis=1)
    arrays = {"fps": np.array([50]), "joint_pos": joint_pos, "joint_vel": np.zeros((len(joint_pos), 35))}
    arrays.update(extra)
    return _write_npz(path, **arrays)


def _npz_with_raw_member(path: Path, arrays: dict, name: str, dtype: np.dtype, shape: tuple, payload: bytes) -> Path:
    """An npz whose member ``name`` is a hand-built .npy (header for ``dtype``/``shape``, then ``payload``)."""
    _write_npz(path, **arrays)
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        npy, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr(f"{name}.npy", npy.getvalue() + payload)
    return path


def _gmr_dict(known: Known, **overrides) -> dict:
    data = {
        "fps": 30,
        "root_pos": known.root_pos_m.copy(),
        "root_rot": known.root_quat_xyzw.copy(),
        "dof_pos": known.joint_pos_rad.copy(),
        "local_body_pos": np.zeros((len(known.root_pos_m), 3, 3), np.float32),
        "link_body_list": ["pelvis", "left_hip_pitch_link", "torso_link"],
    }
    data.update(overrides)
    return data


def _write_pickle(path: Path, obj, protocol: int = pickle.DEFAULT_PROTOCOL) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        pickle.dump(obj, fh, protocol=protocol)
    return path


def _csv_table(known: Known) -> np.ndarray:
    return np.concatenate([known.root_pos_m, known.root_quat_xyzw, known.joint_pos_rad], axis=1)


def _write_csv(path: Path, table: np.ndarray, header: str | None = None) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    np.savetxt(buffer, table, fmt="%.17g", delimiter=",")
    path.write_text((header + "\n" if header else "") + buffer.getvalue(), encoding="utf-8")
    return path
