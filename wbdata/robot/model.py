"""The pinocchio model of a robot description, configuration vectors, and batched forward kinematics.

- :func:`build_pinocchio_model`: pinocchio model with a free-flyer root, from the generated URDF (placo users:
  ``placo.RobotWrapper(str(urdf.urdf_path(description)))``).
- :func:`pinocchio_configuration`: (T, nq) pinocchio q from a root pose and joint positions in the description's
  actuated order. pinocchio's own joint order is *not* always that order (it sorts sibling joints by name, so the
  Dex3 finger joints come index, middle, thumb); the mapping is by name. Pinocchio's free-flyer quaternion is xyzw.
- :func:`forward_kinematics`: world poses of every frame for T configurations at once, in numpy (a loop over
  joints, vectorised over frames); equal to pinocchio's to ~1e-15.

World frame: Z up, metres; quaternions wxyz (scalar first) in every argument and result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbdata.robot.description import RobotDescription
from wbdata.robot.urdf import urdf_text
from wbdata.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix, quat_wxyz_to_xyzw


def build_pinocchio_model(description: RobotDescription) -> pin.Model:
    """pinocchio model (kinematics, inertia, limits; no geometry) with a free-flyer ``root_joint`` at the root link.

    Extra frames (virtual toes) are frames of the model. nq = 7 + number of actuated joints.
    """
    return pin.buildModelFromXML(urdf_text(description, geometry=False), pin.JointModelFreeFlyer())


def _batch(name: str, value, width: int) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name}: expected shape (T, {width}) or ({width},), got {np.shape(value)}")
    return arr


def _inputs(description: RobotDescription, root_pos_world_m, root_quat_world_wxyz, joint_pos_rad):
    n = len(description.actuated_joints)
    pos = _batch("root_pos_world_m", root_pos_world_m, 3)
    quat = _batch("root_quat_world_wxyz", root_quat_world_wxyz, 4)
    q = _batch("joint_pos_rad", joint_pos_rad, n)
    if not len(pos) == len(quat) == len(q):
        raise ValueError(f"frame counts differ: root_pos {len(pos)}, root_quat {len(quat)}, joint_pos {len(q)}")
    norm = np.linalg.norm(quat, axis=1, keepdims=True)
    if np.any(np.abs(norm - 1.0) > 1e-6):
        raise ValueError("root_quat_world_wxyz: quaternions must be unit norm")
    return pos, quat / norm, q


def pinocchio_configuration(
    model: pin.Model, description: RobotDescription, root_pos_world_m, root_quat_world_wxyz, joint_pos_rad
) -> np.ndarray:
    """(T, nq) pinocchio configurations (inputs (T, ...) or one frame; output always 2-D).

    Args:
        model: from :func:`build_pinocchio_model` of the same description.
        root_pos_world_m: (T, 3) root link position, m.
        root_quat_world_wxyz: (T, 4) root link orientation, unit wxyz.
        joint_pos_rad: (T, J) joint positions in ``description.actuated_joint_names`` order, rad.
    """
    pos, quat, q = _inputs(description, root_pos_world_m, root_quat_world_wxyz, joint_pos_rad)
    idx = np.array([model.joints[model.getJointId(name)].idx_q for name in description.actuated_joint_names])
    out = np.zeros((len(pos), model.nq))
    out[:, :3] = pos
    out[:, 3:7] = quat_wxyz_to_xyzw(quat)
    out[:, idx] = q
    return out


@dataclass(frozen=True)
class FramePoses:
    """World poses of named frames over T configurations.

    Attributes:
        names: (F,) frame names (links, then extra frames).
        pos_world_m: (T, F, 3) frame origins, m.
        rot_world: (T, F, 3, 3) frame orientations (columns = frame axes in the world).
    """

    names: tuple[str, ...]
    pos_world_m: np.ndarray
    rot_world: np.ndarray

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"frame '{name}' is not in these poses") from None

    def pos(self, name: str) -> np.ndarray:
        """(T, 3) world position of one frame, m."""
        return self.pos_world_m[:, self.index(name)]

    def quat_wxyz(self, name: str) -> np.ndarray:
        """(T, 4) world orientation of one frame, wxyz."""
        return matrix_to_quat_wxyz(self.rot_world[:, self.index(name)])


def _axis_rotation(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations by ``angle_rad`` (T,) about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle_rad)[:, None, None], np.cos(angle_rad)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def forward_kinematics(
    description: RobotDescription, root_pos_world_m, root_quat_world_wxyz, joint_pos_rad
) -> FramePoses:
    """World poses of every frame (``description.frame_names``) for T configurations.

    Args:
        root_pos_world_m: (T, 3) root link position, m (or (3,) for one frame).
        root_quat_world_wxyz: (T, 4) root link orientation, unit wxyz.
        joint_pos_rad: (T, J) joint positions in ``description.actuated_joint_names`` order, rad.

    Raises:
        ValueError: bad shapes, differing frame counts, or non-unit root quaternions.
    """
    pos, quat, q = _inputs(description, root_pos_world_m, root_quat_world_wxyz, joint_pos_rad)
    column = {name: i for i, name in enumerate(description.actuated_joint_names)}
    rot = {description.root_link: quat_wxyz_to_matrix(quat)}
    trans = {description.root_link: pos}

    def attach(parent: str, child: str, origin) -> None:
        rp = rot[parent]
        trans[child] = trans[parent] + rp @ np.asarray(origin.xyz_m)
        rot[child] = rp @ origin.rotation_matrix()

    for joint in description.tree_joints:
        attach(joint.parent, joint.child, joint.origin)
        if joint.type == "revolute":
            rot[joint.child] = rot[joint.child] @ _axis_rotation(np.asarray(joint.axis), q[:, column[joint.name]])
    for frame in description.extra_frames:
        attach(frame.parent, frame.name, frame.origin)
    names = description.frame_names
    return FramePoses(names, np.stack([trans[n] for n in names], axis=1), np.stack([rot[n] for n in names], axis=1))
