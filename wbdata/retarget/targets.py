"""RetargetTargets: the scaled human targets that the IK tracks, one entry per G1 frame.

This is the hand-over between the retarget stages: scaling (``wbdata.retarget.scaling``) produces it, foot locking
edits its foot positions, the IK (``wbdata.retarget.ik``) tracks it and the quality report
(``wbdata.retarget.quality``) measures the robot against it.

Frames and units: Z-up world, metres, wxyz quaternions. ``quat_world_wxyz[t, k]`` is the target orientation of the
G1 frame ``frame_names[k]`` itself (the config's rotation offset is already applied), so a robot that tracks the
targets exactly has ``R_world_frame == quat_wxyz_to_matrix(quat_world_wxyz[t, k])``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbdata.errors import MotionValidationError
from wbdata.motion import frozen_array


@dataclass(frozen=True)
class RetargetTargets:
    """Per-frame world poses that the G1 frames should reach.

    Attributes:
        frame_names: (K,) names of G1 frames (links of the embedded model), e.g. "pelvis", "left_ankle_roll_link".
        pos_world_m: (T, K, 3) target position of each frame's origin in the Z-up world, m.
        quat_world_wxyz: (T, K, 4) target orientation of each frame in the world, unit wxyz.
        pos_weight: (K,) position weight of each frame in the tracking: the final IK stage's GMR/mink-style cost,
            1/m (the task error in m is multiplied by it; QP weight = cost^2), >= 0; 0 = position not tracked.
        ori_weight: (K,) orientation weight likewise, 1/rad; 0 = orientation not tracked.
        fps: sample rate, Hz; sample t is at time t / fps.
        human_frame_names: (K,) the human joint each target was made from (provenance; "" when unknown).
    """

    frame_names: tuple[str, ...]
    pos_world_m: np.ndarray
    quat_world_wxyz: np.ndarray
    pos_weight: np.ndarray
    ori_weight: np.ndarray
    fps: float
    human_frame_names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        names = tuple(str(n) for n in self.frame_names)
        k = len(names)
        if k == 0:
            raise MotionValidationError("RetargetTargets.frame_names: no frame")
        if len(set(names)) != k:
            raise MotionValidationError(f"RetargetTargets.frame_names: duplicate names in {names}")
        pos = np.asarray(self.pos_world_m, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[1:] != (k, 3):
            raise MotionValidationError(f"RetargetTargets.pos_world_m: expected (T, {k}, 3), got {pos.shape}")
        quat = np.asarray(self.quat_world_wxyz, dtype=np.float64)
        if quat.shape != (pos.shape[0], k, 4):
            raise MotionValidationError(
                f"RetargetTargets.quat_world_wxyz: expected ({pos.shape[0]}, {k}, 4), got {quat.shape}"
            )
        for fname, arr in (("pos_world_m", pos), ("quat_world_wxyz", quat)):
            bad = ~np.isfinite(arr)
            if bad.any():
                frame, idx = (int(i) for i in np.argwhere(bad)[0][:2])
                raise MotionValidationError(
                    f"RetargetTargets.{fname}: non-finite value at frame {frame}, target {names[idx]}"
                )
        norm = np.linalg.norm(quat, axis=-1)
        if np.any(np.abs(norm - 1.0) > 1e-3):
            frame, idx = (int(i) for i in np.argwhere(np.abs(norm - 1.0) > 1e-3)[0])
            raise MotionValidationError(
                f"RetargetTargets.quat_world_wxyz: norm {norm[frame, idx]:.4f} at frame {frame}, target {names[idx]}"
            )
        weights = {}
        for fname in ("pos_weight", "ori_weight"):
            w = np.asarray(getattr(self, fname), dtype=np.float64)
            if w.shape != (k,) or not np.all(np.isfinite(w)) or np.any(w < 0):
                raise MotionValidationError(f"RetargetTargets.{fname}: expected ({k},) finite weights >= 0, got {w}")
            weights[fname] = w
        fps = float(self.fps)
        if not np.isfinite(fps) or fps <= 0:
            raise MotionValidationError(f"RetargetTargets.fps: expected a positive number, got {self.fps}")
        human = tuple(str(n) for n in self.human_frame_names) or ("",) * k
        if len(human) != k:
            raise MotionValidationError(f"RetargetTargets.human_frame_names: {len(human)} names for {k} targets")
        set_(self, "frame_names", names)
        set_(self, "pos_world_m", frozen_array(pos))
        set_(self, "quat_world_wxyz", frozen_array(quat / norm[..., None]))
        set_(self, "pos_weight", frozen_array(weights["pos_weight"]))
        set_(self, "ori_weight", frozen_array(weights["ori_weight"]))
        set_(self, "fps", fps)
        set_(self, "human_frame_names", human)

    @property
    def num_frames(self) -> int:
        return int(self.pos_world_m.shape[0])

    @property
    def num_targets(self) -> int:
        return len(self.frame_names)

    def index(self, frame_name: str) -> int:
        """Column of ``frame_name`` in the (T, K, ...) arrays; KeyError naming the known frames if absent."""
        try:
            return self.frame_names.index(frame_name)
        except ValueError:
            raise KeyError(f"RetargetTargets: no target for frame {frame_name!r}; have {self.frame_names}") from None

    def with_positions(self, pos_world_m: np.ndarray) -> RetargetTargets:
        """A copy with new (T, K, 3) positions (e.g. after foot locking), validated again."""
        return RetargetTargets(
            frame_names=self.frame_names,
            pos_world_m=pos_world_m,
            quat_world_wxyz=self.quat_world_wxyz,
            pos_weight=self.pos_weight,
            ori_weight=self.ori_weight,
            fps=self.fps,
            human_frame_names=self.human_frame_names,
        )
