"""Retarget keypoints in a QA recording: the targets the IK tracked and the robot's distance to them.

For every target with a position weight > 0 (``RetargetTargets.pos_weight``), per frame:
``|p_robot_frame(t) - p_target(t)|`` in m, the robot frame origin from the forward kinematics of the logged motion
(the same measure as the quality report's ``keypoint_pos_err_m``, per target instead of averaged). Only frames with
``robot.frame_valid`` are sent. In 3D: the targets as points and one segment target -> robot frame per target.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from wbdata.motion import RobotMotion
from wbdata.qa import entities
from wbdata.qa.config import QaConfig
from wbdata.qa.errors import QaError
from wbdata.qa.segments import segments_array
from wbdata.qa.series import send_scalars
from wbdata.qa.timeline import TimeIndex
from wbdata.robot.model import FramePoses


def keypoint_position_errors_m(targets: Any, poses: FramePoses) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Names, (T, K) robot frame origins and (T, K) errors (m) of the K position targets.

    Args:
        targets: a ``wbdata.retarget.targets.RetargetTargets`` (frame_names, pos_world_m (T, N, 3), pos_weight (N,)).
        poses: the robot's frame poses over the same T frames.
    """
    names = tuple(targets.frame_names)
    target_pos = np.asarray(targets.pos_world_m, dtype=np.float64)
    if target_pos.shape[0] != poses.pos_world_m.shape[0]:
        raise QaError(f"targets have {target_pos.shape[0]} frames, the robot motion {poses.pos_world_m.shape[0]}")
    missing = [n for n in names if n not in poses.names]
    if missing:
        raise QaError(f"target frame '{missing[0]}' is not a frame of the robot model")
    keep = np.flatnonzero(np.asarray(targets.pos_weight) > 0)
    cols = [poses.index(names[k]) for k in keep]
    robot_pos = poses.pos_world_m[:, cols]
    errors = np.linalg.norm(robot_pos - target_pos[:, keep], axis=-1)
    return tuple(names[k] for k in keep), robot_pos, errors


def log_keypoints(
    rec: rr.RecordingStream, robot: RobotMotion, targets: Any, poses: FramePoses, index: TimeIndex, config: QaConfig
) -> dict[str, float]:
    """Log targets, error segments and per-target error series; returns the mean error per target (m)."""
    names, robot_pos, errors = keypoint_position_errors_m(targets, poses)
    valid = np.asarray(robot.frame_valid, bool)
    if not names or not valid.any():
        return {}
    target_pos = np.asarray(targets.pos_world_m, dtype=np.float64)[:, [targets.frame_names.index(n) for n in names]]
    style = config.style
    shown = index.subset(valid)
    count = np.full(len(shown), len(names))
    rec.log(
        entities.RETARGET_TARGETS,
        rr.Points3D.from_fields(
            radii=style.target_radius_m, colors=[style.target_rgba], labels=list(names), show_labels=False
        ),
        static=True,
    )
    rec.send_columns(
        entities.RETARGET_TARGETS,
        indexes=shown.columns(),
        columns=rr.Points3D.columns(positions=target_pos[valid].reshape(-1, 3)).partition(count),
    )
    segments = np.stack([target_pos[valid], robot_pos[valid]], axis=2)  # (T_valid, K, 2, 3)
    rec.log(
        entities.RETARGET_ERRORS,
        rr.LineStrips3D.from_fields(radii=style.error_radius_m, colors=[style.error_rgba]),
        static=True,
    )
    rec.send_columns(
        entities.RETARGET_ERRORS,
        indexes=shown.columns(),
        columns=rr.LineStrips3D.columns(strips=segments_array(segments.reshape(-1, 2, 3))).partition(count),
    )
    send_scalars(rec, entities.KEYPOINT_POS_ERR, index, errors, names, valid)
    return {name: float(errors[valid, k].mean()) for k, name in enumerate(names)}
