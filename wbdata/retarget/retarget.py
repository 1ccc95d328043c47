"""Retarget a HumanMotion to the Unitree G1: the whole pipeline, one pure function.

:func:`retarget_motion` runs, in order:

1. config: the one given, or the packaged config whose ``applies_to`` matches ``human.source`` (format, skeleton);
2. targets: the human joints scaled per body group and offset (``scaling.human_targets``), low-passed with zero
   phase (the config's ``target_filter``: mocap noise would otherwise become joint jitter);
3. feet: contacts detected on the foot targets (``contacts.detect_foot_contacts``); the ground estimated from them
   (``ground.estimate_ground_height_m``, the level of the planted foot targets); every target shifted vertically so
   that this level becomes the height the G1's foot frame has when its sole is flat on z = 0; the planted foot
   targets pinned (``foot_lock.lock_feet``, at exactly that height) and, if the config says so, their orientation
   targets flattened to their heading while planted (blended with the lock's weights);
4. IK over all frames (``ik.PlacoRetargetSolver``, one per thread and config reused across clips: placo, limits always on, warm-started, self-collision avoidance on
   the embedded convex hulls unless the config's ``solver.self_collision`` is off);
5. smoothing of the joint trajectory inside the position and velocity limits (``smoothing.smooth_joint_trajectory``),
   and of the root with the same low-pass (so the feet stay where the IK put them);
6. fingers, when the human has hands and a hand model is asked for (``hands.finger_angles``);
7. the quality report (``quality.quality_report``) of the final motion against the targets it tracked.

The RobotMotion's ``source`` records the config (name, content hash, path), the robot model hash, the group scales,
the ground estimate and vertical shift, and the human's own source; nothing time-dependent, so the same input gives
an identical file. Frames and units: Z-up world with the floor at z = 0, metres, radians, wxyz quaternions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from wbdata import __version__
from wbdata.errors import MotionValidationError
from wbdata.motion import HumanMotion, RobotMotion
from wbdata.retarget.config import RetargetConfig, resolve_config
from wbdata.retarget.contacts import detect_foot_contacts
from wbdata.retarget.foot_lock import lock_feet, lock_weights
from wbdata.retarget.ground import estimate_ground_height_m
from wbdata.retarget.ik import IkResult, joint_limits, reusable_solver
from wbdata.retarget.quality import QualityReport, quality_report
from wbdata.retarget.result import RetargetResult
from wbdata.retarget.scaling import group_scales, human_targets
from wbdata.retarget.smoothing import lowpass_zero_phase, smooth_joint_trajectory, smoothing_params
from wbdata.retarget.targets import RetargetTargets
from wbdata.robot.description import RobotDescription, g1, model_hash
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import quat_continuous_wxyz

RETARGET_VERSION = 1


def planted_frame_height_m(description: RobotDescription, frame: str, side: str) -> float:
    """Height above the floor of ``frame`` when the ``side`` foot stands flat on it (zero pose), m.

    The floor is the lowest point of that foot's contact spheres (``description.feet[side]``).
    """
    n = len(description.actuated_joint_names)
    poses = forward_kinematics(description, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros((1, n)))
    foot = description.feet[side]
    k = poses.index(foot.link)
    sole_m = poses.pos_world_m[0, k][:, None] + poses.rot_world[0, k] @ np.asarray(foot.sole_points_m).T  # (3, S)
    return float(poses.pos(frame)[0, 2] - sole_m[2].min())


def flatten_planted_orientations(quat_wxyz: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """(T, 4) orientations turned towards their heading-only (yaw) rotation by ``weight`` (T,) in [0, 1].

    weight 1 keeps only the heading (sole parallel to the ground), 0 leaves the orientation; in between, the
    geodesic interpolation (slerp).
    """
    rot = Rotation.from_quat(quat_wxyz, scalar_first=True)
    matrices = rot.as_matrix()
    yaw = np.arctan2(matrices[:, 1, 0], matrices[:, 0, 0])
    flat = Rotation.from_euler("z", yaw[:, None])
    partial = Rotation.from_rotvec((rot.inv() * flat).as_rotvec() * np.asarray(weight)[:, None])
    return (rot * partial).as_quat(scalar_first=True, canonical=True)


def ground_targets(
    targets: RetargetTargets, config: RetargetConfig, description: RobotDescription, contacts: np.ndarray
) -> tuple[RetargetTargets, dict[str, float]]:
    """Targets on the robot's floor with the planted feet locked (step 3 of the module docstring).

    Returns the new targets and the figures recorded in the source (ground estimate and vertical shift, m).
    """
    feet = [targets.index(config.feet.left_frame), targets.index(config.feet.right_frame)]
    foot_pos = targets.pos_world_m[:, feet]
    ground_m = estimate_ground_height_m(foot_pos, contacts)
    planted_m = [
        planted_frame_height_m(description, config.feet.left_frame, "left"),
        planted_frame_height_m(description, config.feet.right_frame, "right"),
    ]
    if abs(planted_m[0] - planted_m[1]) > 1e-9:
        raise MotionValidationError(
            f"feet frames {config.feet.left_frame} / {config.feet.right_frame} stand at "
            f"different heights ({planted_m[0]:.4f} / {planted_m[1]:.4f} m)"
        )
    shift_m = planted_m[0] - ground_m
    pos = targets.pos_world_m + np.array([0.0, 0.0, shift_m])
    pos[:, feet] = lock_feet(pos[:, feet], contacts, targets.fps, ground_height_m=planted_m[0])
    quat = np.array(targets.quat_world_wxyz)
    if config.feet.flatten_in_contact:
        blend_frames = int(round(config.feet.flatten_blend_s * targets.fps))
        for side, k in enumerate(feet):
            weight, _ = lock_weights(contacts[:, side], blend_frames)
            quat[:, k] = flatten_planted_orientations(quat[:, k], weight)
    grounded = RetargetTargets(
        frame_names=targets.frame_names,
        pos_world_m=pos,
        quat_world_wxyz=quat,
        pos_weight=targets.pos_weight,
        ori_weight=targets.ori_weight,
        fps=targets.fps,
        human_frame_names=targets.human_frame_names,
    )
    return grounded, {"ground_height_m": ground_m, "vertical_shift_m": shift_m, "planted_foot_height_m": planted_m[0]}


def lowpass_quat_wxyz(quat_wxyz: np.ndarray, fps: float, cutoff_hz: float, order: int) -> np.ndarray:
    """(T, ..., 4) zero-phase low-pass of unit quaternions: of their sign-continuous components, renormalised.

    For rotations that change little within the filter's window (here: below the cutoff) this equals filtering on
    the rotation manifold to second order.
    """
    quat = quat_continuous_wxyz(quat_wxyz)
    flat = lowpass_zero_phase(quat.reshape(len(quat), -1), fps, cutoff_hz, order).reshape(quat.shape)
    return flat / np.linalg.norm(flat, axis=-1, keepdims=True)


def filter_targets(targets: RetargetTargets, cutoff_hz: float, order: int) -> RetargetTargets:
    """Targets low-passed (zero phase) in position and orientation; unchanged when ``cutoff_hz`` is 0."""
    if cutoff_hz <= 0:
        return targets
    num = targets.num_frames
    pos = lowpass_zero_phase(targets.pos_world_m.reshape(num, -1), targets.fps, cutoff_hz, order)
    quat = lowpass_quat_wxyz(targets.quat_world_wxyz, targets.fps, cutoff_hz, order)
    return RetargetTargets(
        frame_names=targets.frame_names,
        pos_world_m=pos.reshape(targets.pos_world_m.shape),
        quat_world_wxyz=quat,
        pos_weight=targets.pos_weight,
        ori_weight=targets.ori_weight,
        fps=targets.fps,
        human_frame_names=targets.human_frame_names,
    )


def smooth_robot_trajectory(
    ik: IkResult, fps: float, description: RobotDescription, velocity_limit_scale: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Root position, root orientation and joints smoothed with one filter (``smoothing`` params of artifacts.yaml).

    The joints go through ``smooth_joint_trajectory`` (inside the position and scaled velocity limits); the root
    through the same zero-phase low-pass. Filtering the joints alone would move the feet against an unfiltered
    pelvis, i.e. make planted feet skate (measured on cmu_01_01: sole speed p95 0.07 -> 0.5 m/s).
    """
    lower, upper, velocity = joint_limits(description)
    q = smooth_joint_trajectory(ik.joint_pos_rad, fps, lower, upper, velocity * velocity_limit_scale)
    p = smoothing_params()
    root_pos = lowpass_zero_phase(ik.root_pos_world_m, fps, p.cutoff_hz, p.filter_order)
    root_quat = lowpass_quat_wxyz(ik.root_quat_world_wxyz, fps, p.cutoff_hz, p.filter_order)
    return root_pos, root_quat, q


def _hands(human: HumanMotion, hand_model: Any) -> dict[str, Any]:
    """RobotMotion hand fields (empty when there is nothing to retarget)."""
    if hand_model is None or not human.has_hands:
        return {}
    from wbdata.retarget.hands import finger_angles
    from wbdata.robot.hands import HandModel
    from wbdata.robot.hands import hand_model as load_hand_model

    model = hand_model if isinstance(hand_model, HandModel) else load_hand_model(str(hand_model))
    values, _valid = finger_angles(
        human.hand_joint_pos_world_m, human.hand_joint_quat_world_wxyz, human.hand_active, model
    )
    return {
        "hand_joint_pos": values,
        "hand_joint_names": model.joint_names,
        "hand_joint_units": tuple(j.unit for j in model.joints),
        "hand_model": model.name,
    }


def retarget_targets(
    human: HumanMotion, config: RetargetConfig | str | None = None, description: RobotDescription | None = None
) -> tuple[RetargetTargets, np.ndarray, RetargetConfig, dict[str, Any]]:
    """Steps 1-3: the final targets, the (T, 2) foot contacts, the config used and the figures for the source."""
    config = resolve_config(config, human.source)
    description = description or g1()
    raw = filter_targets(
        human_targets(human, config, description), config.target_filter.cutoff_hz, config.target_filter.order
    )
    feet = [raw.index(config.feet.left_frame), raw.index(config.feet.right_frame)]
    contacts = detect_foot_contacts(raw.pos_world_m[:, feet], human.fps)
    targets, ground = ground_targets(raw, config, description, contacts)
    info = {"group_scales": group_scales(config, human, description), **ground}
    return targets, contacts, config, info


def retarget_human(
    human: HumanMotion,
    config: RetargetConfig | str | Path | None = None,
    *,
    hand_model: Any = None,
    official_dir: str | Path | None = None,
) -> RetargetResult:
    """Retarget ``human`` to the G1 (see the module docstring for the steps); the whole result.

    Args:
        human: the motion (SMPL-24 canonical frames, Z-up world).
        config: a RetargetConfig, a packaged config name or a config file path; None chooses by
            ``human.source["format"]`` / ``["skeleton"]``.
        hand_model: a hand model name (``schemas/hands/``) or ``wbdata.robot.hands.HandModel`` to retarget the
            fingers to; None for no fingers (also when the human has no hands).
        official_dir: the official G1 description directory (collision meshes) for the quality report's
            self-collision check; None reads ``$WBDATA_ROBOTS``.

    Returns:
        A :class:`RetargetResult`: the RobotMotion (29 joints in SDK order, root = pelvis,
        ``frame_valid`` = the human's), its quality report, the targets the IK tracked, the (T, 2) foot contacts
        and the resolved config.

    Raises:
        SchemaError: bad or unmatched config. RetargetError: the IK failed. MotionValidationError: bad input arrays.
    """
    description = g1()
    targets, contacts, config, info = retarget_targets(human, config, description)
    ik: IkResult = reusable_solver(config, human.fps).solve(targets)
    root_pos, root_quat, q = smooth_robot_trajectory(ik, human.fps, description, config.solver.velocity_limit_scale)
    source = {
        "retarget": {
            "version": RETARGET_VERSION,
            "wbdata_version": __version__,
            "config": config.name,
            "config_sha256": config.sha256,
            "config_path": config.path,
            "robot": description.robot,
            "robot_model_hash": model_hash(description),
            "group_scales": {k: float(v) for k, v in sorted(info["group_scales"].items())},
            "ground_height_m": float(info["ground_height_m"]),
            "vertical_shift_m": float(info["vertical_shift_m"]),
            "planted_foot_height_m": float(info["planted_foot_height_m"]),
            # Only when on, so that outputs without the option are byte-identical to those from before it.
            **({"self_collision_avoidance": True} if config.solver.self_collision.enabled else {}),
        },
        "human": human.source,
    }
    robot = RobotMotion(
        root_pos_world_m=root_pos,
        root_quat_world_wxyz=root_quat,
        joint_pos_rad=q,
        fps=human.fps,
        frame_valid=human.frame_valid,
        source=source,
        **_hands(human, hand_model),
    )
    report = quality_report(
        targets, robot, contacts, solve_seconds=ik.solve_seconds, ik_converged=ik.converged, official_dir=official_dir
    )
    return RetargetResult(motion=robot, report=report, targets=targets, contacts=contacts, config=config)


def retarget_motion(
    human: HumanMotion,
    config: RetargetConfig | str | Path | None = None,
    *,
    hand_model: Any = None,
    official_dir: str | Path | None = None,
) -> tuple[RobotMotion, QualityReport]:
    """The (RobotMotion, QualityReport) of :func:`retarget_human` (arguments as there)."""
    result = retarget_human(human, config, hand_model=hand_model, official_dir=official_dir)
    return result.motion, result.report
