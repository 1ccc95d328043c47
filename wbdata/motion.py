"""The canonical motion types: HumanMotion (what every capture reader produces) and RobotMotion (G1 trajectories).

Frames and units
----------------
- World: right-handed, Z up, metres, seconds, radians. Readers convert into it at the I/O boundary.
- Quaternions are wxyz (scalar first) and unit-norm.
- Human joint orientation ``joint_quat_world_wxyz[t, j]`` is the world rotation of joint j's *canonical frame*:
  a frame attached to the joint's body segment that coincides with the subject's body axes
  (x forward, y left, z up) when the subject stands in the T-pose. So a subject in T-pose facing world +x has
  identity orientation on every joint, and a subject in T-pose facing world +y has Rz(+90 deg) on every joint.
  Readers map each source convention (SMPL canonical, PICO/OpenXR joint frames, BVH rest frames) onto this one.
- Hand joints: the 26 OpenXR joints (``schemas/skeletons/hand26.yaml``), left hand at index 0, right at 1,
  orientations re-expressed in the Z-up world (the joint frame's axes are the source's, rotated by the same
  world conversion as the body).
- Robot: Unitree G1 29-DoF, joints in Unitree SDK order (``schemas/robots/unitree_g1_29dof_joints.yaml``);
  root = pelvis frame.

Both types validate on construction (shapes, dtypes, finiteness, unit quaternions, increasing timestamps) and
store as pickle-free npz with a JSON metadata record.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.errors import MotionValidationError
from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.skeleton import g1_joint_names, hand26, smpl24

HUMAN_MOTION_FORMAT = "wbdata.human_motion/1"
ROBOT_MOTION_FORMAT = "wbdata.robot_motion/1"

#: Units a robot hand joint position may have (see RobotMotion.hand_joint_units).
HAND_JOINT_UNITS = ("rad", "normalized")

#: Plausible standing height of a human subject; outside it the units are almost certainly wrong.
SUBJECT_HEIGHT_RANGE_M = (0.8, 2.4)


def _array(name: str, value: Any, shape: tuple[int | None, ...], dtype: type = np.float64) -> np.ndarray:
    """Convert to an array of ``dtype`` and check its shape (None = any length); raise naming the field."""
    arr = np.asarray(value)
    if arr.dtype == object:
        raise MotionValidationError(f"{name}: object arrays are not allowed")
    try:
        arr = arr.astype(dtype, copy=False)
    except (TypeError, ValueError) as exc:
        raise MotionValidationError(f"{name}: cannot convert to {np.dtype(dtype).name}: {exc}") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("T" if s is None else str(s) for s in shape) + ")"
        raise MotionValidationError(f"{name}: expected shape {want}, got {arr.shape}")
    return arr


def _check_finite(name: str, arr: np.ndarray) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        frame = int(np.argwhere(bad)[0][0])
        raise MotionValidationError(f"{name}: non-finite value at frame {frame}")


#: A quaternion whose norm is this close to 1 is unit already and kept as it is: normalizing is then idempotent, so a
#: motion saved and loaded again (the workspace) has exactly the arrays of the one read from the capture file.
UNIT_NORM_TOL = 1e-14


def _unit_quats(name: str, quat: np.ndarray) -> np.ndarray:
    _check_finite(name, quat)
    norm = np.linalg.norm(quat, axis=-1)
    off = np.abs(norm - 1.0) > 1e-3
    if off.any():
        frame = int(np.argwhere(off)[0][0])
        raise MotionValidationError(f"{name}: quaternion norm {norm[tuple(np.argwhere(off)[0])]:.4f} at frame {frame}")
    unit = np.abs(norm - 1.0) <= UNIT_NORM_TOL
    return np.where(unit[..., None], quat, quat / norm[..., None])


def frozen_array(arr: np.ndarray) -> np.ndarray:
    """A C-contiguous read-only view (or copy) of ``arr``: the arrays of the frozen motion types."""
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PoseTrack:
    """A tracked rigid device (headset, controller, motion tracker) in the Z-up world.

    Attributes:
        pos_world_m: (T, 3) position, m.
        quat_world_wxyz: (T, 4) orientation (the device's own frame as the source defines it, re-expressed in the
            Z-up world).
        valid: (T,) bool, False where the device was not tracked.
    """

    pos_world_m: np.ndarray
    quat_world_wxyz: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True)
class VideoRef:
    """A video recorded beside the capture.

    Attributes:
        path: path of the video file as found at ingest (absolute).
        sha256: content hash of the video file.
        offset_s: video time (s) that corresponds to ``timestamps_s == 0`` of the motion.
    """

    path: str
    sha256: str
    offset_s: float = 0.0


@dataclass(frozen=True)
class HumanMotion:
    """A human motion on the SMPL-24 skeleton, uniformly sampled, in the Z-up world.

    Attributes:
        joint_pos_world_m: (T, 24, 3) global joint positions, m.
        joint_quat_world_wxyz: (T, 24, 4) global joint orientations (canonical frames, see module docstring).
        timestamps_s: (T,) strictly increasing sample times, s, 0 at the first frame.
        fps: nominal sample rate, Hz.
        subject_height_m: standing height of the subject, m.
        frame_valid: (T,) bool, False where the body was not tracked (values there are filled, never trusted).
        hand_joint_pos_world_m: optional (T, 2, 26, 3) hand joints (left, right), m.
        hand_joint_quat_world_wxyz: optional (T, 2, 26, 4).
        hand_active: optional (T, 2) bool, True where that hand was tracked.
        devices: tracked devices by name ("head", "left_controller", "tracker_<serial>", ...).
        video: optional video recorded beside the capture.
        source: JSON-able provenance: format, path, sha256, reader version, conversions and repairs applied.
        instruction: language instruction of the demonstration ("" when unknown).
    """

    joint_pos_world_m: np.ndarray
    joint_quat_world_wxyz: np.ndarray
    timestamps_s: np.ndarray
    fps: float
    subject_height_m: float
    frame_valid: np.ndarray
    hand_joint_pos_world_m: np.ndarray | None = None
    hand_joint_quat_world_wxyz: np.ndarray | None = None
    hand_active: np.ndarray | None = None
    devices: dict[str, PoseTrack] = field(default_factory=dict)
    video: VideoRef | None = None
    source: dict[str, Any] = field(default_factory=dict)
    instruction: str = ""

    def __post_init__(self) -> None:
        skel = smpl24()
        j = skel.num_joints
        pos = _array("joint_pos_world_m", self.joint_pos_world_m, (None, j, 3))
        num_frames = pos.shape[0]
        if num_frames < 2:
            raise MotionValidationError(f"a motion needs at least 2 frames, got {num_frames}")
        _check_finite("joint_pos_world_m", pos)
        quat = _unit_quats(
            "joint_quat_world_wxyz", _array("joint_quat_world_wxyz", self.joint_quat_world_wxyz, (num_frames, j, 4))
        )
        ts = _array("timestamps_s", self.timestamps_s, (num_frames,))
        _check_finite("timestamps_s", ts)
        steps = np.diff(ts)
        if np.any(steps <= 0):
            frame = int(np.argmax(steps <= 0)) + 1
            raise MotionValidationError(f"timestamps_s: not strictly increasing at frame {frame}")
        fps = float(self.fps)
        if not np.isfinite(fps) or fps <= 0:
            raise MotionValidationError(f"fps: expected a positive number, got {self.fps}")
        height = float(self.subject_height_m)
        lo, hi = SUBJECT_HEIGHT_RANGE_M
        if not lo <= height <= hi:
            raise MotionValidationError(
                f"subject_height_m: {height:.3f} m is outside the plausible range [{lo}, {hi}] m (wrong units?)"
            )
        valid = _array("frame_valid", self.frame_valid, (num_frames,), bool)
        if not valid.any():
            raise MotionValidationError("frame_valid: no valid frame")
        hands = (self.hand_joint_pos_world_m, self.hand_joint_quat_world_wxyz, self.hand_active)
        if any(h is not None for h in hands) and not all(h is not None for h in hands):
            raise MotionValidationError(
                "hand_joint_pos_world_m, hand_joint_quat_world_wxyz and hand_active go together"
            )
        set_ = object.__setattr__
        if self.hand_joint_pos_world_m is not None:
            h = hand26().num_joints
            hpos = _array("hand_joint_pos_world_m", self.hand_joint_pos_world_m, (num_frames, 2, h, 3))
            _check_finite("hand_joint_pos_world_m", hpos)
            hquat = _unit_quats(
                "hand_joint_quat_world_wxyz",
                _array("hand_joint_quat_world_wxyz", self.hand_joint_quat_world_wxyz, (num_frames, 2, h, 4)),
            )
            set_(self, "hand_joint_pos_world_m", frozen_array(hpos))
            set_(self, "hand_joint_quat_world_wxyz", frozen_array(hquat))
            set_(self, "hand_active", frozen_array(_array("hand_active", self.hand_active, (num_frames, 2), bool)))
        devices = {}
        for name, track in self.devices.items():
            dpos = _array(f"devices[{name}].pos_world_m", track.pos_world_m, (num_frames, 3))
            _check_finite(f"devices[{name}].pos_world_m", dpos)
            dquat = _unit_quats(
                f"devices[{name}].quat_world_wxyz",
                _array(f"devices[{name}].quat_world_wxyz", track.quat_world_wxyz, (num_frames, 4)),
            )
            dvalid = _array(f"devices[{name}].valid", track.valid, (num_frames,), bool)
            devices[name] = PoseTrack(frozen_array(dpos), frozen_array(dquat), frozen_array(dvalid))
        set_(self, "devices", devices)
        set_(self, "joint_pos_world_m", frozen_array(pos))
        set_(self, "joint_quat_world_wxyz", frozen_array(quat))
        set_(self, "timestamps_s", frozen_array(ts))
        set_(self, "frame_valid", frozen_array(valid))
        set_(self, "fps", fps)
        set_(self, "subject_height_m", height)

    @property
    def num_frames(self) -> int:
        return int(self.joint_pos_world_m.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.timestamps_s[-1] - self.timestamps_s[0])

    @property
    def has_hands(self) -> bool:
        return self.hand_joint_pos_world_m is not None

    def replace(self, **changes: Any) -> HumanMotion:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # ---- storage -------------------------------------------------------------------------------------------
    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays and JSON metadata for storage."""
        arrays: dict[str, np.ndarray] = {
            "joint_pos_world_m": self.joint_pos_world_m,
            "joint_quat_world_wxyz": self.joint_quat_world_wxyz,
            "timestamps_s": self.timestamps_s,
            "frame_valid": self.frame_valid,
        }
        pos, quat, active = self.hand_joint_pos_world_m, self.hand_joint_quat_world_wxyz, self.hand_active
        if pos is not None and quat is not None and active is not None:  # has_hands (all three or none)
            arrays.update(hand_joint_pos_world_m=pos, hand_joint_quat_world_wxyz=quat, hand_active=active)
        for name, track in self.devices.items():
            arrays[f"device/{name}/pos_world_m"] = track.pos_world_m
            arrays[f"device/{name}/quat_world_wxyz"] = track.quat_world_wxyz
            arrays[f"device/{name}/valid"] = track.valid
        meta = {
            "format": HUMAN_MOTION_FORMAT,
            "skeleton": "smpl24",
            "joint_names": list(smpl24().joint_names),
            "fps": self.fps,
            "subject_height_m": self.subject_height_m,
            "devices": sorted(self.devices),
            "video": dataclasses.asdict(self.video) if self.video else None,
            "source": self.source,
            "instruction": self.instruction,
        }
        return arrays, meta

    def save(self, path: str | Path) -> None:
        """Write as a pickle-free npz, atomically."""
        arrays, meta = self.to_arrays()
        save_npz_atomic(path, arrays, meta)

    @classmethod
    def load(cls, path: str | Path) -> HumanMotion:
        """Read a file written by :meth:`save` (never unpickles)."""
        arrays, meta = load_npz_safe(path)
        if meta.get("format") != HUMAN_MOTION_FORMAT:
            raise MotionValidationError(f"{path}: not a HumanMotion file (format {meta.get('format')!r})")
        devices = {
            name: PoseTrack(
                arrays[f"device/{name}/pos_world_m"],
                arrays[f"device/{name}/quat_world_wxyz"],
                arrays[f"device/{name}/valid"],
            )
            for name in meta.get("devices", [])
        }
        video = VideoRef(**meta["video"]) if meta.get("video") else None
        return cls(
            joint_pos_world_m=arrays["joint_pos_world_m"],
            joint_quat_world_wxyz=arrays["joint_quat_world_wxyz"],
            timestamps_s=arrays["timestamps_s"],
            fps=meta["fps"],
            subject_height_m=meta["subject_height_m"],
            frame_valid=arrays["frame_valid"],
            hand_joint_pos_world_m=arrays.get("hand_joint_pos_world_m"),
            hand_joint_quat_world_wxyz=arrays.get("hand_joint_quat_world_wxyz"),
            hand_active=arrays.get("hand_active"),
            devices=devices,
            video=video,
            source=meta.get("source", {}),
            instruction=meta.get("instruction", ""),
        )


@dataclass(frozen=True)
class RobotMotion:
    """A Unitree G1 (29 DoF) trajectory, uniformly sampled at ``fps``, in the Z-up world.

    Attributes:
        root_pos_world_m: (T, 3) pelvis origin position, m.
        root_quat_world_wxyz: (T, 4) pelvis orientation.
        joint_pos_rad: (T, 29) joint positions, rad, Unitree SDK order.
        fps: sample rate, Hz; sample t is at time t / fps.
        frame_valid: (T,) bool.
        hand_joint_pos: optional (T, H) finger joint positions of ``hand_model``, each in its unit.
        hand_joint_names: names of the H hand joints.
        hand_joint_units: unit of each hand joint: ``"rad"`` (a URDF joint angle) or ``"normalized"`` (the hand
            SDK's command in [0, 1], e.g. Inspire, BrainCo), from the hand model (``schemas/hands/``).
        hand_model: hand model id (``schemas/hands/``), "" when no hand.
        source: JSON-able provenance.
    """

    root_pos_world_m: np.ndarray
    root_quat_world_wxyz: np.ndarray
    joint_pos_rad: np.ndarray
    fps: float
    frame_valid: np.ndarray | None = None
    hand_joint_pos: np.ndarray | None = None
    hand_joint_names: tuple[str, ...] = ()
    hand_joint_units: tuple[str, ...] = ()
    hand_model: str = ""
    source: dict[str, Any] = field(default_factory=dict)

    joint_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        pos = _array("root_pos_world_m", self.root_pos_world_m, (None, 3))
        num_frames = pos.shape[0]
        if num_frames < 2:
            raise MotionValidationError(f"a motion needs at least 2 frames, got {num_frames}")
        _check_finite("root_pos_world_m", pos)
        quat = _unit_quats(
            "root_quat_world_wxyz", _array("root_quat_world_wxyz", self.root_quat_world_wxyz, (num_frames, 4))
        )
        q = _array("joint_pos_rad", self.joint_pos_rad, (num_frames, 29))
        _check_finite("joint_pos_rad", q)
        fps = float(self.fps)
        if not np.isfinite(fps) or fps <= 0:
            raise MotionValidationError(f"fps: expected a positive number, got {self.fps}")
        valid = np.ones(num_frames, bool) if self.frame_valid is None else self.frame_valid
        valid = _array("frame_valid", valid, (num_frames,), bool)
        if self.hand_joint_pos is not None:
            hq = _array("hand_joint_pos", self.hand_joint_pos, (num_frames, None))
            _check_finite("hand_joint_pos", hq)
            if len(self.hand_joint_names) != hq.shape[1]:
                raise MotionValidationError(
                    f"hand_joint_names: {len(self.hand_joint_names)} names for {hq.shape[1]} hand joints"
                )
            units = tuple(self.hand_joint_units)
            if len(units) != hq.shape[1] or not set(units) <= set(HAND_JOINT_UNITS):
                raise MotionValidationError(
                    f"hand_joint_units: expected one of {HAND_JOINT_UNITS} per hand joint ({hq.shape[1]}), got {units}"
                )
            set_(self, "hand_joint_pos", frozen_array(hq))
        elif self.hand_joint_names or self.hand_joint_units:
            raise MotionValidationError("hand_joint_names/hand_joint_units given without hand_joint_pos")
        set_(self, "root_pos_world_m", frozen_array(pos))
        set_(self, "root_quat_world_wxyz", frozen_array(quat))
        set_(self, "joint_pos_rad", frozen_array(q))
        set_(self, "frame_valid", frozen_array(valid))
        set_(self, "fps", fps)
        set_(self, "hand_joint_names", tuple(self.hand_joint_names))
        set_(self, "hand_joint_units", tuple(self.hand_joint_units))
        set_(self, "joint_names", g1_joint_names())

    @property
    def num_frames(self) -> int:
        return int(self.joint_pos_rad.shape[0])

    @property
    def timestamps_s(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    def replace(self, **changes: Any) -> RobotMotion:
        return dataclasses.replace(self, **changes)

    def save(self, path: str | Path) -> None:
        """Write as a pickle-free npz, atomically (the retarget CLI's OUT.npz layout)."""
        arrays: dict[str, np.ndarray] = {
            "root_pos": self.root_pos_world_m,
            "root_quat_wxyz": self.root_quat_world_wxyz,
            "q": self.joint_pos_rad,
            "joint_names": np.array(self.joint_names),
            "fps": np.array(self.fps),
            "frame_valid": np.asarray(self.frame_valid),  # never None after __post_init__
        }
        if self.hand_joint_pos is not None:
            arrays["hand_q"] = self.hand_joint_pos
            arrays["hand_joint_names"] = np.array(self.hand_joint_names)
            arrays["hand_joint_units"] = np.array(self.hand_joint_units)
        meta = {"format": ROBOT_MOTION_FORMAT, "hand_model": self.hand_model, "source": self.source}
        save_npz_atomic(path, arrays, meta)

    @classmethod
    def load(cls, path: str | Path, data: bytes | None = None) -> RobotMotion:
        """Read a file written by :meth:`save` (never unpickles); from ``data``, the file's bytes already read,
        when given (``path`` then only names the file in errors)."""
        arrays, meta = load_npz_safe(path if data is None else data)
        if meta.get("format") != ROBOT_MOTION_FORMAT:
            raise MotionValidationError(f"{path}: not a RobotMotion file (format {meta.get('format')!r})")
        names = tuple(str(n) for n in arrays["joint_names"])
        if names != g1_joint_names():
            raise MotionValidationError(f"{path}: joint_names are not the G1 SDK order")
        return cls(
            root_pos_world_m=arrays["root_pos"],
            root_quat_world_wxyz=arrays["root_quat_wxyz"],
            joint_pos_rad=arrays["q"],
            fps=float(arrays["fps"]),
            frame_valid=arrays["frame_valid"],
            hand_joint_pos=arrays.get("hand_q"),
            hand_joint_names=tuple(str(n) for n in arrays.get("hand_joint_names", [])),
            hand_joint_units=tuple(str(u) for u in arrays.get("hand_joint_units", [])),
            hand_model=meta.get("hand_model", ""),
            source=meta.get("source", {}),
        )
