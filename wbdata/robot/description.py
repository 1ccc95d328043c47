"""The embedded robot description (``schemas/robots/unitree_g1.yaml``): load, validate, compose hands, hash.

The YAML is wbdata's own schema (``wbdata.robot_description`` version 1, documented at the top of the file).
Loading checks every key, type, number and tree invariant and raises :class:`~wbdata.errors.SchemaError` naming
the file and the bad key, e.g. ``joints[left_knee_joint].axis``. The result is a frozen :class:`RobotDescription`;
the URDF / MuJoCo / pinocchio builders (``urdf.py``, ``mjcf.py``, ``model.py``) read nothing else.

Frames and units: metres, radians, kilograms, N m; every pose is the child frame in the parent frame, with URDF
fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Literal, Mapping

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat

from wbdata.errors import SchemaError
from wbdata.rotations import matrix_to_quat_wxyz, rpy_to_matrix
from wbdata.schema import Contract, ContractT, load_yaml, named_entries, parse_contract, schemas_root

SCHEMA_KIND = "wbdata.robot_description"
SCHEMA_VERSION = 1
G1_DESCRIPTION = "robots/unitree_g1.yaml"
GEOMETRY_TYPES = ("sphere", "cylinder", "box", "mesh")
JOINT_TYPES = ("revolute", "fixed")

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Origin:
    """A pose: ``xyz_m`` translation (m) and ``rpy_rad`` URDF roll-pitch-yaw (rad) of a child in its parent frame."""

    xyz_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)

    def rotation_matrix(self) -> np.ndarray:
        """(3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll)."""
        return rpy_to_matrix(np.array(self.rpy_rad))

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
    text = json.dumps(description.canonical(), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------------------------------- validation


Name = Annotated[str, Field(min_length=1)]
Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Limits = Annotated[list[float], Field(min_length=2, max_length=2)]


class OriginFile(Contract):
    xyz_m: Vector3
    rpy_rad: Vector3

    def build(self) -> Origin:
        return Origin(tuple(self.xyz_m), tuple(self.rpy_rad))  # type: ignore[arg-type]


class InertialFile(Contract):
    mass_kg: PositiveFloat
    com_m: Vector3
    inertia_kgm2: Annotated[list[float], Field(min_length=6, max_length=6)]


class _GeometryFile(Contract):
    origin: OriginFile | None = None
    rgba: Annotated[list[Annotated[float, Field(ge=0.0, le=1.0)]], Field(min_length=4, max_length=4)] | None = None


class SphereFile(_GeometryFile):
    type: Literal["sphere"]
    radius_m: PositiveFloat


class CylinderFile(_GeometryFile):
    type: Literal["cylinder"]
    radius_m: PositiveFloat
    length_m: PositiveFloat


class BoxFile(_GeometryFile):
    type: Literal["box"]
    size_m: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]


class MeshFile(_GeometryFile):
    type: Literal["mesh"]
    file: Name


GEOMETRY_FILES: Mapping[str, type[_GeometryFile]] = MappingProxyType(
    {"sphere": SphereFile, "cylinder": CylinderFile, "box": BoxFile, "mesh": MeshFile}
)


class LinkFile(Contract):
    name: Name
    inertial: InertialFile | None = None
    visual: list[Any] = []
    collision: list[Any] = []


class FixedJointFile(Contract):
    name: Name
    type: Literal["fixed"]
    parent: Name
    child: Name
    origin: OriginFile
    dont_collapse: bool = False


class RevoluteJointFile(FixedJointFile):
    type: Literal["revolute"]  # type: ignore[assignment]
    axis: Vector3
    position_limits_rad: Limits
    velocity_limit_rad_s: PositiveFloat
    effort_limit_nm: PositiveFloat
    mjcf_position_limits_rad: Limits | None = None
    mjcf_effort_limit_nm: PositiveFloat | None = None


JOINT_FILES: Mapping[str, type[FixedJointFile]] = MappingProxyType(
    {"revolute": RevoluteJointFile, "fixed": FixedJointFile}
)


class ExtraFrameFile(Contract):
    name: Name
    parent: Name
    origin: OriginFile


class FramesFile(Contract):
    roles: dict[str, Name]
    extra: list[Any] = []


class FloatingBaseFile(Contract):
    link: Name
    joint: Name
    default_height_m: NonNegativeFloat


class FootFile(Contract):
    link: Name
    radius_m: PositiveFloat
    sphere_centers_m: Annotated[list[Vector3], Field(min_length=3)]


class FootContactsFile(Contract):
    left: FootFile
    right: FootFile


class HandSectionFile(Contract):
    robot: Name
    replaces_links: list[str]
    replaces_joints: list[str]
    links: list[Any]
    joints: list[Any]
    frames: FramesFile | None = None


class DescriptionFile(Contract):
    """A ``wbdata.robot_description`` file without its envelope. Links, joints, extra frames and hand sections are
    validated entry by entry (their errors name the entry: ``joints[left_knee_joint].axis``)."""

    robot: Name
    floating_base: FloatingBaseFile
    links: list[Any]
    joints: list[Any]
    frames: FramesFile
    foot_contacts: FootContactsFile
    source: dict[str, Any] = {}
    hands: dict[str, Any] = {}


class _Parser:
    """Entry-by-entry validation and the checks across entries, for one source file."""

    def __init__(self, source: str | Path):
        self.source = str(source)

    def fail(self, key: str, reason: str) -> SchemaError:
        return SchemaError(self.source, key, reason)

    def typed(self, files: Mapping[str, type[ContractT]], value: Any, key: str) -> ContractT:
        """``value`` validated by the model its ``type`` names."""
        kind = value.get("type") if isinstance(value, dict) else value
        if kind not in files:
            raise self.fail(f"{key}.type", f"expected one of {', '.join(files)}, found {kind!r}")
        return parse_contract(files[kind], value, self.source, prefix=key)

    def geometry(self, value: Any, key: str) -> Geometry:
        geom = self.typed(GEOMETRY_FILES, value, key)
        fields: dict[str, Any] = {}
        if geom.origin is not None:
            fields["origin"] = geom.origin.build()
        if geom.rgba is not None:
            fields["rgba"] = tuple(geom.rgba)
        for dim in ("radius_m", "length_m"):
            if hasattr(geom, dim):
                fields[dim] = getattr(geom, dim)
        if isinstance(geom, BoxFile):
            fields["size_m"] = tuple(geom.size_m)
        if isinstance(geom, MeshFile):
            if Path(geom.file).name != geom.file:
                raise self.fail(
                    f"{key}.file", f"expected a bare file name in the official meshes/ directory, found {geom.file!r}"
                )
            fields["mesh_file"] = geom.file
        return Geometry(geom.type, **fields)

    def inertial(self, value: InertialFile, key: str) -> Inertial:
        ixx, ixy, ixz, iyy, iyz, izz = value.inertia_kgm2
        # Positive definite (Sylvester's criterion on the symmetric 3x3 tensor).
        minors = (
            ixx,
            ixx * iyy - ixy * ixy,
            ixx * (iyy * izz - iyz * iyz) - ixy * (ixy * izz - iyz * ixz) + ixz * (ixy * iyz - iyy * ixz),
        )
        if min(minors) <= 0:
            raise self.fail(f"{key}.inertia_kgm2", "inertia tensor is not positive definite")
        return Inertial(value.mass_kg, tuple(value.com_m), (ixx, ixy, ixz, iyy, iyz, izz))  # type: ignore[arg-type]

    def link(self, value: Any, key: str) -> Link:
        link = parse_contract(LinkFile, value, self.source, prefix=key)
        return Link(
            link.name,
            None if link.inertial is None else self.inertial(link.inertial, f"{key}.inertial"),
            tuple(self.geometry(g, f"{key}.visual[{i}]") for i, g in enumerate(link.visual)),
            tuple(self.geometry(g, f"{key}.collision[{i}]") for i, g in enumerate(link.collision)),
        )

    def limits(self, value: list[float], key: str) -> tuple[float, float]:
        lower, upper = value
        if not lower < upper:
            raise self.fail(key, f"expected lower < upper, found [{lower}, {upper}]")
        return lower, upper

    def joint(self, value: Any, key: str) -> Joint:
        joint = self.typed(JOINT_FILES, value, key)
        extra: dict[str, Any] = {"dont_collapse": joint.dont_collapse}
        if isinstance(joint, RevoluteJointFile):
            if abs(math.sqrt(sum(a * a for a in joint.axis)) - 1.0) > 1e-9:
                raise self.fail(f"{key}.axis", f"expected a unit vector, found {joint.axis}")
            extra |= {
                "axis": tuple(joint.axis),
                "position_limits_rad": self.limits(joint.position_limits_rad, f"{key}.position_limits_rad"),
                "velocity_limit_rad_s": joint.velocity_limit_rad_s,
                "effort_limit_nm": joint.effort_limit_nm,
                "mjcf_effort_limit_nm": joint.mjcf_effort_limit_nm,
            }
            if joint.mjcf_position_limits_rad is not None:
                extra["mjcf_position_limits_rad"] = self.limits(
                    joint.mjcf_position_limits_rad, f"{key}.mjcf_position_limits_rad"
                )
        return Joint(joint.name, joint.type, joint.parent, joint.child, joint.origin.build(), **extra)

    def parts(self, links: list[Any], joints: list[Any], prefix: str) -> tuple[list[Link], list[Joint]]:
        return (
            [self.link(v, k) for k, v in named_entries(links, self.source, f"{prefix}links")],
            [self.joint(v, k) for k, v in named_entries(joints, self.source, f"{prefix}joints")],
        )

    def check_tree(self, root: str, links: list[Link], joints: list[Joint]) -> None:
        """Unique names; every joint connects known links; every link but the root has exactly one parent joint
        and is reachable from the root (so the graph is one tree)."""
        names: set[str] = set()
        for link in links:
            if link.name in names:
                raise self.fail(f"links[{link.name}]", "duplicate link name")
            names.add(link.name)
        if root not in names:
            raise self.fail("floating_base.link", f"unknown link '{root}'")
        parent_of: dict[str, str] = {}
        joint_names: set[str] = set()
        for joint in joints:
            key = f"joints[{joint.name}]"
            if joint.name in joint_names:
                raise self.fail(key, "duplicate joint name")
            joint_names.add(joint.name)
            for end in ("parent", "child"):
                if getattr(joint, end) not in names:
                    raise self.fail(f"{key}.{end}", f"unknown link '{getattr(joint, end)}'")
            if joint.child == root:
                raise self.fail(f"{key}.child", f"the root link '{root}' cannot be a child")
            if joint.child in parent_of:
                raise self.fail(
                    f"{key}.child", f"link '{joint.child}' already has parent joint '{parent_of[joint.child]}'"
                )
            parent_of[joint.child] = joint.name
        orphans = sorted(names - {root} - parent_of.keys())
        if orphans:
            raise self.fail(f"links[{orphans[0]}]", "no joint has this link as its child (disconnected from the tree)")
        by_name = {j.name: j for j in joints}
        for link in sorted(names - {root}):
            seen, cur = {link}, link
            while cur != root:
                cur = by_name[parent_of[cur]].parent
                if cur in seen:
                    raise self.fail(f"joints[{parent_of[link]}]", f"kinematic loop through link '{link}'")
                seen.add(cur)

    def frames(self, value: FramesFile, key: str, link_names: set[str]) -> tuple[dict[str, str], list[ExtraFrame]]:
        extra: list[ExtraFrame] = []
        for ekey, raw in named_entries(value.extra, self.source, f"{key}.extra"):
            entry = parse_contract(ExtraFrameFile, raw, self.source, prefix=ekey)
            if entry.name in link_names or entry.name in {f.name for f in extra}:
                raise self.fail(f"{ekey}.name", f"frame '{entry.name}' already exists")
            if entry.parent not in link_names:
                raise self.fail(f"{ekey}.parent", f"unknown link '{entry.parent}'")
            extra.append(ExtraFrame(entry.name, entry.parent, entry.origin.build()))
        return dict(value.roles), extra

    def feet(self, value: FootContactsFile, link_names: set[str]) -> dict[str, FootContacts]:
        feet = {}
        for side in ("left", "right"):
            foot: FootFile = getattr(value, side)
            if foot.link not in link_names:
                raise self.fail(f"foot_contacts.{side}.link", f"unknown link '{foot.link}'")
            feet[side] = FootContacts(foot.link, foot.radius_m, tuple(tuple(c) for c in foot.sphere_centers_m))  # type: ignore[misc]
        return feet


def parse_description(data: dict[str, Any], source: str | Path, hands: str | None = None) -> RobotDescription:
    """Validate a parsed ``wbdata.robot_description`` mapping; compose hand model ``hands`` if given.

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    p = _Parser(source)
    if not isinstance(data, dict):
        raise p.fail("<root>", "expected a mapping")
    for key in ("schema", "version"):
        if key not in data:
            raise p.fail(key, "missing")
    if data["schema"] != SCHEMA_KIND:
        raise p.fail("schema", f"expected '{SCHEMA_KIND}', found {data['schema']!r}")
    if data["version"] != SCHEMA_VERSION or isinstance(data["version"], bool):
        raise p.fail("version", f"expected {SCHEMA_VERSION}, found {data['version']!r}")
    file = parse_contract(DescriptionFile, {k: v for k, v in data.items() if k not in ("schema", "version")}, source)
    root = file.floating_base.link
    links, joints = p.parts(file.links, file.joints, "")
    p.check_tree(root, links, joints)
    link_names = {link.name for link in links}
    roles, extra = p.frames(file.frames, "frames", link_names)
    feet = p.feet(file.foot_contacts, link_names)
    robot = file.robot

    if hands is not None:
        if hands not in file.hands:
            raise p.fail(f"hands.{hands}", f"no such hand model; available: {sorted(file.hands)}")
        hkey = f"hands.{hands}"
        section = parse_contract(HandSectionFile, file.hands[hands], source, prefix=hkey)
        robot = section.robot
        drop = {}
        for part, names in (("links", link_names), ("joints", {j.name for j in joints})):
            listed = getattr(section, f"replaces_{part}")
            if any(n not in names for n in listed):
                raise p.fail(f"{hkey}.replaces_{part}", f"expected a list of existing {part[:-1]} names")
            drop[part] = set(listed)
        hand_links, hand_joints = p.parts(section.links, section.joints, f"{hkey}.")
        links = [link for link in links if link.name not in drop["links"]] + hand_links
        joints = [j for j in joints if j.name not in drop["joints"]] + hand_joints
        p.check_tree(root, links, joints)
        link_names = {link.name for link in links}
        for f in extra:
            if f.parent not in link_names:
                raise p.fail(f"{hkey}.replaces_links", f"removes link '{f.parent}', parent of frame '{f.name}'")
        for side, foot in feet.items():
            if foot.link not in link_names:
                raise p.fail(f"{hkey}.replaces_links", f"removes the {side} foot link '{foot.link}'")
        if section.frames is not None:
            hand_roles, hand_extra = p.frames(section.frames, f"{hkey}.frames", link_names)
            roles, extra = {**roles, **hand_roles}, extra + hand_extra
    frame_names = link_names | {f.name for f in extra}
    for role, frame in roles.items():
        if frame not in frame_names:
            raise p.fail(f"frames.roles.{role}", f"unknown frame '{frame}'")

    return RobotDescription(
        robot=robot,
        hands=hands,
        root_link=root,
        root_joint=file.floating_base.joint,
        default_height_m=file.floating_base.default_height_m,
        links=tuple(links),
        joints=tuple(joints),
        frame_roles=MappingProxyType(roles),
        extra_frames=tuple(extra),
        feet=MappingProxyType(feet),
        source=MappingProxyType(file.source),
        path=str(source),
    )


def load_description(path: str | Path | None = None, *, hands: str | None = None) -> RobotDescription:
    """Load and validate a robot description file (default: the packaged G1, ``schemas/robots/unitree_g1.yaml``).

    Args:
        path: a ``wbdata.robot_description`` YAML file; None for the packaged G1.
        hands: name of a hand model in the file's ``hands`` section to compose in (e.g. ``"dex3"``), or None.
    """
    if path is None:
        return g1(hands)
    return parse_description(load_yaml(path), path, hands)


@lru_cache(maxsize=None)
def g1(hands: str | None = None) -> RobotDescription:
    """The packaged Unitree G1 29-DoF description (cached; the result is immutable). ``hands='dex3'`` adds Dex3."""
    path = schemas_root() / G1_DESCRIPTION
    return parse_description(load_yaml(path), path, hands)
