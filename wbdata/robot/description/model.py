"""The validated robot description: a kinematic tree of links and joints on a floating base, named frames and
foot contacts (frozen dataclasses), and :func:`model_hash`.

Frames and units: metres, radians, kilograms, N m; every pose is the child frame in the parent frame, with URDF
fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from wbdata.rotations import matrix_to_quat_wxyz, rpy_to_matrix

SCHEMA_KIND = "wbdata.robot_description"
SCHEMA_VERSION = 1
G1_DESCRIPTION = "robots/unitree_g1.yaml"
GEOMETRY_TYPES = ("sphere", "cylinder", "box", "mesh")
JOINT_TYPES = ("revolute", "fixed")

Vec3 = tuple[float, float, float]


@lru_cache(maxsize=1024)
def _rpy_matrix(rpy_rad: tuple[float, ...]) -> np.ndarray:
    """The read-only (3, 3) matrix of one roll-pitch-yaw (forward kinematics asks for each joint's on every call:
    through scipy ~0.2 ms each, ~20 ms per call for the G1)."""
    matrix = rpy_to_matrix(np.array(rpy_rad))
    matrix.flags.writeable = False
    return matrix


@dataclass(frozen=True)
class Origin:
    """A pose: ``xyz_m`` translation (m) and ``rpy_rad`` URDF roll-pitch-yaw (rad) of a child in its parent frame."""

    xyz_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)

    def rotation_matrix(self) -> np.ndarray:
        """(3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll) (read-only: computed once per origin)."""
        return _rpy_matrix(tuple(self.rpy_rad))

    def quat_wxyz(self) -> np.ndarray:
        """(4,) the rotation as a unit quaternion wxyz."""
        return matrix_to_quat_wxyz(self.rotation_matrix())


@dataclass(frozen=True)
class Inertial:
    """Rigid-body inertia of a link, in the link frame.

    Attributes:
        mass_kg: mass, kg (> 0).
        com_m: centre of mass in the link frame, m.
        inertia_kgm2: (ixx, ixy, ixz, iyy, iyz, izz) about the centre of mass, axes of the link frame, kg m^2.
    """

    mass_kg: float
    com_m: Vec3
    inertia_kgm2: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Geometry:
    """One visual or collision shape in its link's frame.

    ``type`` sphere uses ``radius_m``; cylinder ``radius_m`` and ``length_m`` (along local z); box ``size_m`` (full
    edge lengths, m); mesh ``mesh_file`` (a file name in the official description's ``meshes/`` directory).
    """

    type: str
    origin: Origin = Origin()
    radius_m: float | None = None
    length_m: float | None = None
    size_m: Vec3 | None = None
    mesh_file: str | None = None
    rgba: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Link:
    """A rigid link; ``inertial`` is None for massless frames (IMU, camera mounts)."""

    name: str
    inertial: Inertial | None
    visuals: tuple[Geometry, ...] = ()
    collisions: tuple[Geometry, ...] = ()


@dataclass(frozen=True)
class Joint:
    """A joint between two links.

    Attributes:
        name, type ('revolute' or 'fixed'), parent, child: link names.
        origin: child frame (at q = 0) in the parent frame.
        axis: unit rotation axis in the child frame (revolute only).
        position_limits_rad: (lower, upper), rad; velocity_limit_rad_s: rad/s; effort_limit_nm: N m (URDF values).
        mjcf_position_limits_rad, mjcf_effort_limit_nm: the official MJCF's values where they differ from the
            URDF's (used by the MuJoCo model), else None.
        dont_collapse: the official URDF's ``dont_collapse`` attribute (fixed joints).
    """

    name: str
    type: str
    parent: str
    child: str
    origin: Origin
    axis: Vec3 | None = None
    position_limits_rad: tuple[float, float] | None = None
    velocity_limit_rad_s: float | None = None
    effort_limit_nm: float | None = None
    mjcf_position_limits_rad: tuple[float, float] | None = None
    mjcf_effort_limit_nm: float | None = None
    dont_collapse: bool = False

    @property
    def mujoco_position_limits_rad(self) -> tuple[float, float] | None:
        """Position limits of the MuJoCo model (the MJCF's where it differs from the URDF), rad."""
        return self.mjcf_position_limits_rad or self.position_limits_rad

    @property
    def mujoco_effort_limit_nm(self) -> float | None:
        """Actuator force limit of the MuJoCo model, N m."""
        return self.effort_limit_nm if self.mjcf_effort_limit_nm is None else self.mjcf_effort_limit_nm


@dataclass(frozen=True)
class ExtraFrame:
    """A frame that is not an official link (e.g. GMR's virtual toe), fixed to ``parent`` at ``origin``."""

    name: str
    parent: str
    origin: Origin


@dataclass(frozen=True)
class FootContacts:
    """The foot collision spheres of one sole link.

    Attributes:
        link: the sole link (ankle roll link).
        radius_m: sphere radius, m.
        sphere_centers_m: (K, 3) sphere centres in the link frame, m.
    """

    link: str
    radius_m: float
    sphere_centers_m: tuple[Vec3, ...]

    @property
    def sole_points_m(self) -> tuple[Vec3, ...]:
        """(K, 3) contact points of a flat foot, in the link frame: the centres lowered by the radius along z."""
        return tuple((x, y, z - self.radius_m) for x, y, z in self.sphere_centers_m)


@dataclass(frozen=True)
class RobotDescription:
    """A validated robot: a kinematic tree of links and joints on a floating base, plus named frames and feet.

    Attributes:
        robot: model name (the official URDF's robot name; the hand model's when hands are composed in).
        hands: name of the composed hand model (e.g. 'dex3'), or None.
        root_link: the floating-base link (pelvis).
        root_joint: name of the MuJoCo free joint.
        default_height_m: start height of the root, m.
        links, joints: as the file lists them (a hand model's appended); see :attr:`tree_joints` for tree order.
        frame_roles: role -> frame name (a link or an extra frame).
        extra_frames: frames that are not links.
        feet: side ('left'/'right') -> foot contacts.
        source: provenance (repository, commit, sha256 of the official files); not part of :func:`model_hash`.
        path: the file it was loaded from.
    """

    robot: str
    hands: str | None
    root_link: str
    root_joint: str
    default_height_m: float
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    frame_roles: Mapping[str, str]
    extra_frames: tuple[ExtraFrame, ...]
    feet: Mapping[str, FootContacts]
    source: Mapping[str, Any]
    path: str

    def link(self, name: str) -> Link:
        """The link named ``name``; KeyError naming the robot otherwise."""
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"link '{name}' is not in robot '{self.robot}'")

    def joint(self, name: str) -> Joint:
        """The joint named ``name``; KeyError naming the robot otherwise."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"joint '{name}' is not in robot '{self.robot}'")

    def child_joints(self, link: str) -> tuple[Joint, ...]:
        """Joints whose parent is ``link``, in list order."""
        return tuple(j for j in self.joints if j.parent == link)

    def joint_path(self, base_link: str, end_link: str) -> tuple[Joint, ...]:
        """The joints from ``base_link`` down to ``end_link``, base first (fixed joints included).

        Raises KeyError when ``end_link`` is not below ``base_link``."""
        parent_joint = {j.child: j for j in self.joints}
        path = []
        link = end_link
        while link != base_link:
            if link not in parent_joint:
                raise KeyError(f"link '{end_link}' is not below '{base_link}' in robot '{self.robot}'")
            path.append(parent_joint[link])
            link = parent_joint[link].parent
        return tuple(reversed(path))

    @cached_property
    def tree_joints(self) -> tuple[Joint, ...]:
        """All joints in depth-first pre-order from the root, children in list order (MuJoCo's body order)."""
        out: list[Joint] = []

        def visit(link: str) -> None:
            for joint in self.child_joints(link):
                out.append(joint)
                visit(joint.child)

        visit(self.root_link)
        return tuple(out)

    @cached_property
    def actuated_joints(self) -> tuple[Joint, ...]:
        """Revolute joints in depth-first order: the Unitree SDK order for the 29 body joints (= MuJoCo qpos order).

        With hands, each hand's joints follow its arm (pinocchio orders the hand joints alphabetically instead;
        the model helpers map by name)."""
        return tuple(j for j in self.tree_joints if j.type == "revolute")

    @property
    def actuated_joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.actuated_joints)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame: the links, then the extra frames."""
        return tuple(link.name for link in self.links) + tuple(f.name for f in self.extra_frames)

    def frame(self, role: str) -> str:
        """The frame name of a role (e.g. 'left_foot' -> 'left_ankle_roll_link'); KeyError listing the roles."""
        try:
            return self.frame_roles[role]
        except KeyError:
            raise KeyError(
                f"no frame role '{role}' in robot '{self.robot}'; roles: {sorted(self.frame_roles)}"
            ) from None

    @cached_property
    def model_sha256(self) -> str:
        """:func:`model_hash` of this (immutable) description, computed once (~25 ms for the G1: recorded with
        every retargeted clip)."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def canonical(self) -> dict[str, Any]:
        """The model content as plain JSON-able data (floats everywhere, fixed key order); what model_hash hashes."""
        return {
            "schema": f"{SCHEMA_KIND}/{SCHEMA_VERSION}",
            "robot": self.robot,
            "hands": self.hands,
            "root_link": self.root_link,
            "root_joint": self.root_joint,
            "default_height_m": self.default_height_m,
            "links": [asdict(link) for link in self.links],
            "joints": [asdict(joint) for joint in self.joints],
            "frame_roles": dict(sorted(self.frame_roles.items())),
            "extra_frames": [asdict(f) for f in self.extra_frames],
            "feet": {side: asdict(foot) for side, foot in sorted(self.feet.items())},
        }


def model_hash(description: RobotDescription) -> str:
    """sha256 (hex) of the canonical model content: every number, name and limit the builders use.

    Independent of YAML formatting, comments, key order and int-vs-float spelling; excludes ``source`` provenance.
    Recorded with every artifact made with the robot model.
    """
    return description.model_sha256
