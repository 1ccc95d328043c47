"""Measuring a retargeted clip: tracking error, foot artifacts, self-collision, limits, jitter, speed.

:func:`quality_report` measures a RobotMotion against the scaled human targets it tracked and the human foot
contacts, and flags the clip ``ok`` / ``suspect`` / ``reject`` with the thresholds of
``schemas/retarget/quality.yaml`` (every flag becomes a readable reason). Measurements:

- keypoint position error, m: |robot frame origin - target| for targets with ``pos_weight > 0``, robot frames from
  ``wbdata.robot.model.forward_kinematics``; per frame the mean over targets; mean / p95 / max over frames.
  Orientation error, rad: angle of R_target^T R_robot for targets with ``ori_weight > 0``, likewise.
- foot skating, m/s: horizontal speed of each robot sole centre (mean of the description's foot contact spheres)
  in the frames where that human foot is planted.
- ground penetration / float, m: the lowest point of the foot contact spheres below / above z = 0 while planted;
  penetration also over all frames (a swing foot under the floor is an artifact too).
- self-penetration: frames where two non-adjacent bodies overlap deeper than a threshold (``collision.py``,
  MuJoCo on the official collision meshes when the official directory is given, else on the embedded convex hulls that
  enclose them within ~2 mm; every ``self_collision_stride``-th frame).
- joint-limit hits: fraction of frames with any joint within epsilon of a position limit.
- jitter: mean |jerk| of q, rad/s^3 (third finite difference).
- IK non-convergence: fraction of frames; frames, solve_seconds (the IK loop), frames_per_second.

Only frames with ``robot.frame_valid`` are measured (finite differences need both neighbours valid).
Frames and units: Z-up world (z = 0 is the floor of the RobotMotion), metres, radians, seconds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.errors import MotionValidationError
from wbdata.motion import RobotMotion
from wbdata.retarget.collision import self_collision_checker
from wbdata.retarget.contacts import check_contacts
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.description import RobotDescription, g1
from wbdata.robot.model import FramePoses, forward_kinematics
from wbdata.rotations import quat_wxyz_to_matrix, rotation_angle_rad

from .params import QualityParams, quality_params
from .report import QualityReport, Stats, judge


def keypoint_errors(targets: RetargetTargets, poses: FramePoses, valid: np.ndarray):
    """Per-frame mean position (m) and orientation (rad) errors over weighted targets, and per-target means."""
    for name in targets.frame_names:
        if name not in poses.names:
            raise MotionValidationError(f"RetargetTargets.frame_names: {name!r} is not a frame of the robot model")
    cols = np.array([poses.index(n) for n in targets.frame_names])
    pos_k = np.flatnonzero(targets.pos_weight > 0)
    ori_k = np.flatnonzero(targets.ori_weight > 0)
    pos_err = np.linalg.norm(poses.pos_world_m[valid][:, cols[pos_k]] - targets.pos_world_m[valid][:, pos_k], axis=-1)
    target_rot = quat_wxyz_to_matrix(targets.quat_world_wxyz[valid][:, ori_k])
    ori_err = rotation_angle_rad(target_rot, poses.rot_world[valid][:, cols[ori_k]])
    by_pos = (
        {targets.frame_names[k]: float(np.mean(pos_err[:, i])) for i, k in enumerate(pos_k)} if len(pos_err) else {}
    )
    by_ori = (
        {targets.frame_names[k]: float(np.mean(ori_err[:, i])) for i, k in enumerate(ori_k)} if len(ori_err) else {}
    )
    per_frame_pos = pos_err.mean(axis=1) if pos_k.size else np.empty(0)
    per_frame_ori = ori_err.mean(axis=1) if ori_k.size else np.empty(0)
    return per_frame_pos, per_frame_ori, by_pos, by_ori


def sole_spheres_world_m(description: RobotDescription, poses: FramePoses) -> tuple[np.ndarray, float]:
    """(T, 2, S, 3) world centres of the foot contact spheres [left, right], and their radius, m."""
    centres = []
    radius = None
    for side in ("left", "right"):
        foot = description.feet[side]
        if radius is not None and foot.radius_m != radius:
            raise ValueError("the two feet have different contact sphere radii")  # a description invariant
        radius = foot.radius_m
        k = poses.index(foot.link)
        local = np.asarray(foot.sphere_centers_m)  # (S, 3) in the sole link frame
        centres.append(poses.pos_world_m[:, k, None] + np.einsum("tij,sj->tsi", poses.rot_world[:, k], local))
    return np.stack(centres, axis=1), float(radius)


def foot_measures(
    description: RobotDescription, poses: FramePoses, planted: np.ndarray, valid: np.ndarray, fps: float
) -> dict[str, Any]:
    """Skating speed, penetration and float of the robot soles (see the module docstring)."""
    centres, radius = sole_spheres_world_m(description, poses)
    lowest_m = centres[..., 2].min(axis=2) - radius  # (T, 2)
    sole_xy = centres[..., :2].mean(axis=2)  # (T, 2, 2)
    speed = np.linalg.norm(np.gradient(sole_xy, 1.0 / fps, axis=0), axis=-1)  # (T, 2)
    # A finite difference is trusted only where the frame and its neighbours are valid.
    diff_ok = valid & np.concatenate([[True], valid[:-1]]) & np.concatenate([valid[1:], [True]])
    sample = planted & valid[:, None]
    return {
        "foot_skating_m_s": Stats.of(speed[planted & diff_ok[:, None]]),
        "ground_penetration_m": Stats.of(np.maximum(0.0, -lowest_m[sample])),
        "ground_float_m": Stats.of(np.maximum(0.0, lowest_m[sample])),
        "ground_penetration_any_frame_max_m": float(np.max(np.maximum(0.0, -lowest_m[valid]))) if valid.any() else None,
    }


def joint_limit_hits(description: RobotDescription, q_rad: np.ndarray, epsilon_rad: float):
    """Fraction of frames with any joint within ``epsilon_rad`` of a limit, and the fraction per joint."""
    if len(q_rad) == 0:
        return None, {}
    limits = np.array([j.position_limits_rad for j in description.actuated_joints])
    near = (q_rad <= limits[:, 0] + epsilon_rad) | (q_rad >= limits[:, 1] - epsilon_rad)
    per_joint = near.mean(axis=0)
    names = description.actuated_joint_names
    return float(near.any(axis=1).mean()), {names[j]: float(per_joint[j]) for j in np.flatnonzero(per_joint)}


def mean_abs_jerk_rad_s3(q_rad: np.ndarray, fps: float, valid: np.ndarray) -> float | None:
    """Mean |third finite difference| * fps^3 over frames (windows of 4 valid frames) and joints, rad/s^3."""
    if len(q_rad) < 4:
        return None
    jerk = np.abs(np.diff(q_rad, n=3, axis=0)) * fps**3
    ok = valid[:-3] & valid[1:-2] & valid[2:-1] & valid[3:]
    return float(jerk[ok].mean()) if ok.any() else None


def quality_report(
    targets: RetargetTargets,
    robot: RobotMotion,
    contacts: np.ndarray,
    *,
    solve_seconds: float,
    ik_converged: np.ndarray,
    params: QualityParams | Mapping[str, Any] | None = None,
    official_dir: str | Path | None = None,
) -> QualityReport:
    """Measure a retargeted clip and flag it ok / suspect / reject.

    Args:
        targets: the scaled human targets the IK tracked (T frames, same fps as ``robot``).
        robot: the retargeted motion (T frames, the body's 29 joints).
        contacts: (T, 2) bool, True where the human foot [left, right] is planted.
        solve_seconds: wall time of the IK loop, s (>= 0).
        ik_converged: (T,) bool, True where the IK converged.
        params: :class:`QualityParams`, overrides ``{"measure": {...}, "thresholds": {...}}``, or None.
        official_dir: official G1 directory with the collision meshes; None reads ``$WBDATA_ROBOTS``. Without one
            the self-collision check runs on the embedded hulls (the report says which geometry it used).

    Raises:
        MotionValidationError: frame counts / shapes disagree, or a target frame is not a robot frame.
        SchemaError: bad params.
    """
    p = quality_params(params)
    num_frames = robot.num_frames
    if targets.num_frames != num_frames:
        raise MotionValidationError(f"targets have {targets.num_frames} frames, the robot motion {num_frames}")
    if not math.isclose(targets.fps, robot.fps, rel_tol=1e-9):
        raise MotionValidationError(f"targets fps {targets.fps} differs from the robot motion fps {robot.fps}")
    planted = check_contacts(contacts, num_frames)
    converged = np.asarray(ik_converged)
    if converged.shape != (num_frames,) or converged.dtype != bool:
        raise MotionValidationError(
            f"ik_converged: expected ({num_frames},) bool, got {converged.shape} {converged.dtype}"
        )
    solve_seconds = float(solve_seconds)
    if not np.isfinite(solve_seconds) or solve_seconds < 0:
        raise MotionValidationError(f"solve_seconds: expected a finite number >= 0, got {solve_seconds}")

    description = g1()
    valid = np.asarray(robot.frame_valid)
    poses = forward_kinematics(description, robot.root_pos_world_m, robot.root_quat_world_wxyz, robot.joint_pos_rad)
    pos_err, ori_err, by_pos, by_ori = keypoint_errors(targets, poses, valid)
    feet = foot_measures(description, poses, planted, valid, robot.fps)
    hit_fraction, hits_by_joint = joint_limit_hits(
        description, robot.joint_pos_rad[valid], p.measure.joint_limit_epsilon_rad
    )

    checker = self_collision_checker(official_dir)
    frames = np.flatnonzero(valid)
    pen = checker.penetration(
        robot.root_pos_world_m[frames],
        robot.root_quat_world_wxyz[frames],
        robot.joint_pos_rad[frames],
        stride=p.measure.self_collision_stride,
    )
    threshold = p.measure.self_penetration_depth_m
    collision: dict[str, Any] = dict(
        self_penetration_frames=int(pen.frames_deeper_than(threshold).sum()),
        self_penetration_frames_checked=len(pen.frame_indices),
        self_penetration_max_depth_m=float(pen.depth_m.max()) if len(pen.depth_m) else None,
        self_penetration_pairs=pen.pair_counts(threshold),
        self_collision_note=checker.note,
        self_collision_geometry=checker.geometry,
    )

    fields = dict(
        frames=num_frames,
        fps=robot.fps,
        solve_seconds=solve_seconds,
        frames_per_second=num_frames / solve_seconds if solve_seconds > 0 else None,
        keypoint_pos_err_m=Stats.of(pos_err),
        keypoint_ori_err_rad=Stats.of(ori_err),
        keypoint_pos_err_by_target_m=by_pos,
        keypoint_ori_err_by_target_rad=by_ori,
        contact_fraction=float(planted.mean()),
        **feet,
        **collision,
        self_collision_stride=p.measure.self_collision_stride,
        joint_limit_hit_fraction=hit_fraction,
        joint_limit_hits_by_joint=hits_by_joint,
        jitter_mean_abs_jerk_rad_s3=mean_abs_jerk_rad_s3(robot.joint_pos_rad, robot.fps, valid),
        ik_nonconverged_fraction=float(1.0 - converged.mean()),
    )
    unjudged = QualityReport(verdict="ok", reasons=[], **fields)
    verdict, reasons = judge(unjudged.metrics(), p.thresholds)
    if not valid.any():
        verdict, reasons = "reject", ["reject: no valid frame to measure"]
    return dataclasses.replace(unjudged, verdict=verdict, reasons=reasons)
