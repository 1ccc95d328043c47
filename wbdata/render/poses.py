"""World poses of a rig's cameras along a robot motion, from our forward kinematics (``wbdata.robot.model``).

The same mount the renderer gives MuJoCo, computed independently: camera pose = parent frame pose (FK of the
motion's root pose and joint angles) composed with the mount (``xyz_m``, ``quat_wxyz`` in the parent frame). The
camera frame is MuJoCo's (x right, y up, looking along -z). Batched over frames.
"""

from __future__ import annotations

import numpy as np

from wbdata.motion import RobotMotion
from wbdata.render.rig import Rig
from wbdata.robot.description import RobotDescription
from wbdata.robot.model import forward_kinematics
from wbdata.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix


def robot_for(motion: RobotMotion) -> tuple[RobotDescription, np.ndarray]:
    """The description that draws ``motion`` (the G1 with its hand model when the description composes it) and
    (T, J) joint angles in that description's actuated order, rad (the QA recording's mapping, one implementation)."""
    from wbdata.qa.robot import joint_positions_rad, robot_description_for

    description = robot_description_for(motion)
    return description, joint_positions_rad(motion, description)


def camera_pose_world(rig: Rig, motion: RobotMotion, camera: str) -> tuple[np.ndarray, np.ndarray]:
    """((T, 3) position m, (T, 4) wxyz orientation) of camera ``camera`` in the world at every motion frame."""
    mount = rig.camera(camera).mount
    description, q = robot_for(motion)
    poses = forward_kinematics(description, motion.root_pos_world_m, motion.root_quat_world_wxyz, q)
    parent = poses.index(mount.parent)
    rot = poses.rot_world[:, parent]
    pos = poses.pos_world_m[:, parent] + rot @ np.asarray(mount.xyz_m)
    return pos, matrix_to_quat_wxyz(rot @ quat_wxyz_to_matrix(np.asarray(mount.quat_wxyz)))
