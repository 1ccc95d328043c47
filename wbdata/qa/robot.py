"""The G1 in a QA recording: its URDF driven by the RobotMotion, plus its kinematic tree from our forward kinematics.

- The model: the URDF that ``wbdata.robot.urdf`` generates from the embedded description (meshes when the official
  directory is given or ``$WBDATA_ROBOTS`` names it, the primitive shapes otherwise), loaded by Rerun's own URDF
  loader (``rerun.urdf.UrdfTree``). Its links are named transform frames (the URDF link names); the loader writes
  every joint at zero as a static transform.
- Per frame, per revolute joint: the joint's Transform3D at the motion's angle, computed by Rerun from the same
  URDF (``UrdfJoint.compute_transform_columns``, never clamped: the recording shows the motion as it is), sent as
  one column per joint. Rerun lets a temporal transform of a child frame on another entity override the static one.
- Per frame, the root: Transform3D world (the recording root's frame ``tf#/``) -> root link = the RobotMotion root
  pose.
- Per frame, every link / frame origin (points) and the parent -> child segments (lines) from
  ``wbdata.robot.model.forward_kinematics`` (batched over frames), so the robot is visible without meshes too.

With a hand model that the description composes (``dex3``), the hand's links are part of the URDF and driven by
``hand_joint_pos`` (mapped to URDF angles by the hand model); other hand models are only plotted as series.
Frames where ``frame_valid`` is False are drawn as well (the values are the motion's fill).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr

from wbdata.errors import SchemaError
from wbdata.motion import RobotMotion
from wbdata.qa import entities
from wbdata.qa.config import QaConfig
from wbdata.qa.errors import QaError
from wbdata.qa.segments import segments_array
from wbdata.qa.series import send_scalars
from wbdata.qa.timeline import TimeIndex
from wbdata.robot.description import RobotDescription, g1
from wbdata.robot.model import FramePoses, forward_kinematics
from wbdata.robot.urdf import resolve_mesh_dir, urdf_path
from wbdata.rotations import quat_wxyz_to_xyzw


@dataclass(frozen=True, eq=False)
class LoggedRobot:
    """What :func:`log_robot` wrote, for the other parts of the recording.

    Attributes:
        description: the robot description the URDF was made from (with the hand model when composed).
        urdf: path of the URDF file Rerun loaded.
        with_meshes: True when the URDF references the official meshes.
        poses: world poses of every description frame at every motion frame (forward kinematics).
    """

    description: RobotDescription
    urdf: Path
    with_meshes: bool
    poses: FramePoses


def robot_description_for(robot: RobotMotion) -> RobotDescription:
    """The G1 with the motion's hand model composed in when the description knows it, else the body alone."""
    if robot.hand_model and robot.hand_joint_pos is not None:
        try:
            return g1(robot.hand_model)
        except SchemaError:
            # The description composes only the hands it has links for (dex3); other hands are plotted, not drawn.
            pass
    return g1()


def joint_positions_rad(robot: RobotMotion, description: RobotDescription) -> np.ndarray:
    """(T, J) joint angles in ``description.actuated_joint_names`` order, rad (hand joints mapped by name)."""
    values = dict(zip(robot.joint_names, robot.joint_pos_rad.T))
    if description.hands is not None:
        from wbdata.robot.hands import hand_model

        model = hand_model(robot.hand_model)
        if tuple(robot.hand_joint_names) != model.joint_names:
            raise QaError(f"hand_joint_names of the robot motion are not those of hand model '{model.name}'")
        values.update(zip(model.joint_names, model.urdf_angles_rad(robot.hand_joint_pos).T))
    missing = [n for n in description.actuated_joint_names if n not in values]
    if missing:
        raise QaError(f"robot motion has no values for joint '{missing[0]}' of robot '{description.robot}'")
    return np.stack([values[n] for n in description.actuated_joint_names], axis=1)


def kinematic_segments(description: RobotDescription) -> np.ndarray:
    """(B, 2) frame indices (parent, child) of every joint and extra frame, in ``description.frame_names`` order."""
    index = {name: i for i, name in enumerate(description.frame_names)}
    pairs = [(index[j.parent], index[j.child]) for j in description.tree_joints]
    pairs += [(index[f.parent], index[f.name]) for f in description.extra_frames]
    return np.array(pairs, dtype=np.int64)


def _log_urdf(
    rec: rr.RecordingStream,
    urdf: Path,
    robot: RobotMotion,
    q_rad: np.ndarray,
    description: RobotDescription,
    index: TimeIndex,
) -> None:
    tree = rr.urdf.UrdfTree.from_file_path(
        urdf, entities.ROBOT_MODEL_PREFIX, static_transform_entity_path=entities.ROBOT_TF_STATIC
    )
    tree.log_urdf_to_recording(rec)
    column = {name: k for k, name in enumerate(description.actuated_joint_names)}
    for joint in tree.joints():
        if joint.joint_type == "fixed":
            continue
        if joint.name not in column:
            raise QaError(
                f"{urdf}: joint '{joint.name}' ({joint.joint_type}) is not an actuated joint of the description"
            )
        transforms = joint.compute_transform_columns(q_rad[:, column[joint.name]], clamp=False)
        rec.send_columns(f"{entities.ROBOT_JOINTS}/{joint.name}", indexes=index.columns(), columns=transforms)
    num = len(index)
    root = rr.Transform3D.columns(
        translation=robot.root_pos_world_m,
        quaternion=quat_wxyz_to_xyzw(robot.root_quat_world_wxyz),
        parent_frame=[entities.WORLD_FRAME] * num,
        child_frame=[tree.root_link().name] * num,
    )
    rec.send_columns(entities.ROBOT_ROOT_TRANSFORM, indexes=index.columns(), columns=root)


def _log_tree(
    rec: rr.RecordingStream, poses: FramePoses, description: RobotDescription, index: TimeIndex, config: QaConfig
) -> None:
    style = config.style
    num_frames, num_links = poses.pos_world_m.shape[:2]
    rec.log(
        entities.ROBOT_LINKS,
        rr.Points3D.from_fields(
            radii=style.robot_link_radius_m, colors=[style.robot_link_rgba], labels=list(poses.names), show_labels=False
        ),
        static=True,
    )
    points = rr.Points3D.columns(positions=poses.pos_world_m.reshape(-1, 3))
    rec.send_columns(
        entities.ROBOT_LINKS, indexes=index.columns(), columns=points.partition(np.full(num_frames, num_links))
    )
    pairs = kinematic_segments(description)
    strips = poses.pos_world_m[:, pairs]  # (T, B, 2, 3)
    rec.log(
        entities.ROBOT_BONES,
        rr.LineStrips3D.from_fields(radii=style.robot_bone_radius_m, colors=[style.robot_bone_rgba]),
        static=True,
    )
    lines = rr.LineStrips3D.columns(strips=segments_array(strips.reshape(-1, 2, 3)))
    rec.send_columns(
        entities.ROBOT_BONES, indexes=index.columns(), columns=lines.partition(np.full(num_frames, len(pairs)))
    )


def log_robot(
    rec: rr.RecordingStream,
    robot: RobotMotion,
    index: TimeIndex,
    config: QaConfig,
    *,
    official_dir: str | Path | None = None,
) -> LoggedRobot:
    """Log the robot model, its joint and root transforms, its kinematic tree and its root/hand series.

    Args:
        index: the motion's T sample times.
        official_dir: official G1 directory with ``meshes/`` (None reads ``$WBDATA_ROBOTS``; unset: primitives).

    Raises:
        QaError: the official directory has no meshes, or the motion's joints do not fit the description.
    """
    if len(index) != robot.num_frames:
        raise QaError(f"time index has {len(index)} samples, the robot motion {robot.num_frames} frames")
    description = robot_description_for(robot)
    try:
        with_meshes = resolve_mesh_dir(official_dir) is not None
        urdf = urdf_path(description, official_dir=official_dir)
    except FileNotFoundError as exc:
        raise QaError(f"robot meshes: {exc}") from None
    q_rad = joint_positions_rad(robot, description)
    poses = forward_kinematics(description, robot.root_pos_world_m, robot.root_quat_world_wxyz, q_rad)
    _log_urdf(rec, urdf, robot, q_rad, description, index)
    _log_tree(rec, poses, description, index, config)
    send_scalars(rec, entities.ROBOT_ROOT_POS, index, robot.root_pos_world_m, ("x", "y", "z"))
    if robot.hand_joint_pos is not None:
        send_scalars(rec, entities.ROBOT_HAND_Q, index, robot.hand_joint_pos, robot.hand_joint_names)
    return LoggedRobot(description, urdf, with_meshes, poses)
