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
from typing import Any, Mapping

import numpy as np

from wbdata.rotations import matrix_to_quat_wxyz, rpy_to_matrix
from wbdata.schema import SchemaChecker, load_yaml, schemas_root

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


class _Ctx(SchemaChecker):
    """The file being validated, for error messages."""

    def vector(self, value: Any, key: str, n: int) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise self.fail(key, f"expected a list of {n} numbers, found {value!r}")
        return tuple(self.number(v, f"{key}[{i}]") for i, v in enumerate(value))

    def name(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, found {value!r}")
        return value


def _origin(ctx: _Ctx, value: Any, key: str) -> Origin:
    value = ctx.mapping(value, key, {"xyz_m", "rpy_rad"})
    return Origin(ctx.vector(value["xyz_m"], f"{key}.xyz_m", 3), ctx.vector(value["rpy_rad"], f"{key}.rpy_rad", 3))


def _inertial(ctx: _Ctx, value: Any, key: str) -> Inertial:
    value = ctx.mapping(value, key, {"mass_kg", "com_m", "inertia_kgm2"})
    mass = ctx.number(value["mass_kg"], f"{key}.mass_kg", positive=True)
    com = ctx.vector(value["com_m"], f"{key}.com_m", 3)
    ixx, ixy, ixz, iyy, iyz, izz = ctx.vector(value["inertia_kgm2"], f"{key}.inertia_kgm2", 6)
    # Positive definite (Sylvester's criterion on the symmetric 3x3 tensor).
    minors = (
        ixx,
        ixx * iyy - ixy * ixy,
        ixx * (iyy * izz - iyz * iyz) - ixy * (ixy * izz - iyz * ixz) + ixz * (ixy * iyz - iyy * ixz),
    )
    if min(minors) <= 0:
        raise ctx.fail(f"{key}.inertia_kgm2", "inertia tensor is not positive definite")
    return Inertial(mass, com, (ixx, ixy, ixz, iyy, iyz, izz))


_GEOMETRY_KEYS = {"sphere": {"radius_m"}, "cylinder": {"radius_m", "length_m"}, "box": {"size_m"}, "mesh": {"file"}}


def _geometry(ctx: _Ctx, value: Any, key: str) -> Geometry:
    if not isinstance(value, dict) or value.get("type") not in GEOMETRY_TYPES:
        found = value.get("type") if isinstance(value, dict) else value
        raise ctx.fail(f"{key}.type", f"expected one of {', '.join(GEOMETRY_TYPES)}, found {found!r}")
    kind = value["type"]
    value = ctx.mapping(value, key, {"type"} | _GEOMETRY_KEYS[kind], {"origin", "rgba"})
    fields: dict[str, Any] = {}
    if "origin" in value:
        fields["origin"] = _origin(ctx, value["origin"], f"{key}.origin")
    if "rgba" in value:
        rgba = ctx.vector(value["rgba"], f"{key}.rgba", 4)
        if not all(0.0 <= c <= 1.0 for c in rgba):
            raise ctx.fail(f"{key}.rgba", "components must lie in [0, 1]")
        fields["rgba"] = rgba
    for dim in ("radius_m", "length_m"):
        if dim in value:
            fields[dim] = ctx.number(value[dim], f"{key}.{dim}", positive=True)
    if kind == "box":
        fields["size_m"] = ctx.vector(value["size_m"], f"{key}.size_m", 3)
        if min(fields["size_m"]) <= 0:
            raise ctx.fail(f"{key}.size_m", "edge lengths must be > 0")
    if kind == "mesh":
        file = ctx.name(value["file"], f"{key}.file")
        if Path(file).name != file:
            raise ctx.fail(
                f"{key}.file", f"expected a bare file name in the official meshes/ directory, found {file!r}"
            )
        fields["mesh_file"] = file
    return Geometry(kind, **fields)


def _link(ctx: _Ctx, value: Any, key: str) -> Link:
    value = ctx.mapping(value, key, {"name"}, {"inertial", "visual", "collision"})
    geoms = {}
    for part in ("visual", "collision"):
        items = value.get(part, [])
        if not isinstance(items, list):
            raise ctx.fail(f"{key}.{part}", "expected a list of geometry items")
        geoms[part] = tuple(_geometry(ctx, g, f"{key}.{part}[{i}]") for i, g in enumerate(items))
    inertial = _inertial(ctx, value["inertial"], f"{key}.inertial") if "inertial" in value else None
    return Link(ctx.name(value["name"], f"{key}.name"), inertial, geoms["visual"], geoms["collision"])


_REVOLUTE_KEYS = {"axis", "position_limits_rad", "velocity_limit_rad_s", "effort_limit_nm"}
_MJCF_KEYS = {"mjcf_position_limits_rad", "mjcf_effort_limit_nm"}


def _limits(ctx: _Ctx, value: Any, key: str) -> tuple[float, float]:
    lower, upper = ctx.vector(value, key, 2)
    if not lower < upper:
        raise ctx.fail(key, f"expected lower < upper, found [{lower}, {upper}]")
    return lower, upper


def _joint(ctx: _Ctx, value: Any, key: str) -> Joint:
    if not isinstance(value, dict) or value.get("type") not in JOINT_TYPES:
        found = value.get("type") if isinstance(value, dict) else value
        raise ctx.fail(f"{key}.type", f"expected one of {', '.join(JOINT_TYPES)}, found {found!r}")
    common = {"name", "type", "parent", "child", "origin"}
    if value["type"] == "fixed":
        value = ctx.mapping(value, key, common, {"dont_collapse"})
        extra: dict[str, Any] = {}
    else:
        value = ctx.mapping(value, key, common | _REVOLUTE_KEYS, _MJCF_KEYS)
        axis = ctx.vector(value["axis"], f"{key}.axis", 3)
        if abs(math.sqrt(sum(a * a for a in axis)) - 1.0) > 1e-9:
            raise ctx.fail(f"{key}.axis", f"expected a unit vector, found {list(axis)}")
        extra = {
            "axis": axis,
            "position_limits_rad": _limits(ctx, value["position_limits_rad"], f"{key}.position_limits_rad"),
            "velocity_limit_rad_s": ctx.number(
                value["velocity_limit_rad_s"], f"{key}.velocity_limit_rad_s", positive=True
            ),
            "effort_limit_nm": ctx.number(value["effort_limit_nm"], f"{key}.effort_limit_nm", positive=True),
        }
        if "mjcf_position_limits_rad" in value:
            extra["mjcf_position_limits_rad"] = _limits(
                ctx, value["mjcf_position_limits_rad"], f"{key}.mjcf_position_limits_rad"
            )
        if "mjcf_effort_limit_nm" in value:
            extra["mjcf_effort_limit_nm"] = ctx.number(
                value["mjcf_effort_limit_nm"], f"{key}.mjcf_effort_limit_nm", positive=True
            )
    if "dont_collapse" in value:
        if not isinstance(value["dont_collapse"], bool):
            raise ctx.fail(f"{key}.dont_collapse", "expected true or false")
        extra["dont_collapse"] = value["dont_collapse"]
    return Joint(
        ctx.name(value["name"], f"{key}.name"),
        value["type"],
        ctx.name(value["parent"], f"{key}.parent"),
        ctx.name(value["child"], f"{key}.child"),
        _origin(ctx, value["origin"], f"{key}.origin"),
        **extra,
    )


def _parts(ctx: _Ctx, data: dict[str, Any], prefix: str) -> tuple[list[Link], list[Joint]]:
    links = [_link(ctx, v, k) for k, v in ctx.items(data["links"], f"{prefix}links")]
    joints = [_joint(ctx, v, k) for k, v in ctx.items(data["joints"], f"{prefix}joints")]
    return links, joints


def _check_tree(ctx: _Ctx, root: str, links: list[Link], joints: list[Joint]) -> None:
    """Unique names; every joint connects known links; every link but the root has exactly one parent joint and is
    reachable from the root (so the graph is one tree)."""
    names: set[str] = set()
    for link in links:
        if link.name in names:
            raise ctx.fail(f"links[{link.name}]", "duplicate link name")
        names.add(link.name)
    if root not in names:
        raise ctx.fail("floating_base.link", f"unknown link '{root}'")
    parent_of: dict[str, str] = {}
    joint_names: set[str] = set()
    for joint in joints:
        key = f"joints[{joint.name}]"
        if joint.name in joint_names:
            raise ctx.fail(key, "duplicate joint name")
        joint_names.add(joint.name)
        for end in ("parent", "child"):
            if getattr(joint, end) not in names:
                raise ctx.fail(f"{key}.{end}", f"unknown link '{getattr(joint, end)}'")
        if joint.child == root:
            raise ctx.fail(f"{key}.child", f"the root link '{root}' cannot be a child")
        if joint.child in parent_of:
            raise ctx.fail(f"{key}.child", f"link '{joint.child}' already has parent joint '{parent_of[joint.child]}'")
        parent_of[joint.child] = joint.name
    orphans = sorted(names - {root} - parent_of.keys())
    if orphans:
        raise ctx.fail(f"links[{orphans[0]}]", "no joint has this link as its child (disconnected from the tree)")
    by_name = {j.name: j for j in joints}
    for link in sorted(names - {root}):
        seen, cur = {link}, link
        while cur != root:
            cur = by_name[parent_of[cur]].parent
            if cur in seen:
                raise ctx.fail(f"joints[{parent_of[link]}]", f"kinematic loop through link '{link}'")
            seen.add(cur)


def _frames(ctx: _Ctx, value: Any, key: str, link_names: set[str]) -> tuple[dict[str, str], list[ExtraFrame]]:
    value = ctx.mapping(value, key, {"roles"}, {"extra"})
    extra = []
    for ekey, entry in ctx.items(value.get("extra", []), f"{key}.extra"):
        entry = ctx.mapping(entry, ekey, {"name", "parent", "origin"})
        name, parent = ctx.name(entry["name"], f"{ekey}.name"), ctx.name(entry["parent"], f"{ekey}.parent")
        if name in link_names or name in {f.name for f in extra}:
            raise ctx.fail(f"{ekey}.name", f"frame '{name}' already exists")
        if parent not in link_names:
            raise ctx.fail(f"{ekey}.parent", f"unknown link '{parent}'")
        extra.append(ExtraFrame(name, parent, _origin(ctx, entry["origin"], f"{ekey}.origin")))
    roles = value["roles"]
    if not isinstance(roles, dict):
        raise ctx.fail(f"{key}.roles", "expected a mapping role -> frame name")
    return {str(r): ctx.name(f, f"{key}.roles.{r}") for r, f in roles.items()}, extra


def _check_roles(ctx: _Ctx, roles: dict[str, str], frame_names: set[str], key: str) -> None:
    for role, frame in roles.items():
        if frame not in frame_names:
            raise ctx.fail(f"{key}.{role}", f"unknown frame '{frame}'")


def _feet(ctx: _Ctx, value: Any, link_names: set[str]) -> dict[str, FootContacts]:
    value = ctx.mapping(value, "foot_contacts", {"left", "right"})
    feet = {}
    for side in ("left", "right"):
        key = f"foot_contacts.{side}"
        foot = ctx.mapping(value[side], key, {"link", "radius_m", "sphere_centers_m"})
        link = ctx.name(foot["link"], f"{key}.link")
        if link not in link_names:
            raise ctx.fail(f"{key}.link", f"unknown link '{link}'")
        centers = foot["sphere_centers_m"]
        if not isinstance(centers, list) or len(centers) < 3:
            raise ctx.fail(f"{key}.sphere_centers_m", "expected a list of at least 3 points")
        feet[side] = FootContacts(
            link,
            ctx.number(foot["radius_m"], f"{key}.radius_m", positive=True),
            tuple(ctx.vector(c, f"{key}.sphere_centers_m[{i}]", 3) for i, c in enumerate(centers)),
        )
    return feet


def parse_description(data: dict[str, Any], source: str | Path, hands: str | None = None) -> RobotDescription:
    """Validate a parsed ``wbdata.robot_description`` mapping; compose hand model ``hands`` if given.

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    ctx = _Ctx(source)
    data = ctx.mapping(
        data,
        "",
        {"schema", "version", "robot", "floating_base", "links", "joints", "frames", "foot_contacts"},
        {"source", "hands"},
    )
    if data["schema"] != SCHEMA_KIND:
        raise ctx.fail("schema", f"expected '{SCHEMA_KIND}', found {data['schema']!r}")
    if data["version"] != SCHEMA_VERSION or isinstance(data["version"], bool):
        raise ctx.fail("version", f"expected {SCHEMA_VERSION}, found {data['version']!r}")
    base = ctx.mapping(data["floating_base"], "floating_base", {"link", "joint", "default_height_m"})
    root = ctx.name(base["link"], "floating_base.link")
    links, joints = _parts(ctx, data, "")
    _check_tree(ctx, root, links, joints)
    link_names = {link.name for link in links}
    roles, extra = _frames(ctx, data["frames"], "frames", link_names)
    feet = _feet(ctx, data["foot_contacts"], link_names)
    robot = ctx.name(data["robot"], "robot")
    source_meta = data.get("source", {})
    if not isinstance(source_meta, dict):
        raise ctx.fail("source", "expected a mapping")

    if hands is not None:
        sections = data.get("hands", {})
        if not isinstance(sections, dict) or hands not in sections:
            known = sorted(sections) if isinstance(sections, dict) else []
            raise ctx.fail(f"hands.{hands}", f"no such hand model; available: {known}")
        hkey = f"hands.{hands}"
        section = ctx.mapping(
            sections[hands], hkey, {"robot", "replaces_links", "replaces_joints", "links", "joints"}, {"frames"}
        )
        robot = ctx.name(section["robot"], f"{hkey}.robot")
        drop = {}
        for part, names in (("links", link_names), ("joints", {j.name for j in joints})):
            listed = section[f"replaces_{part}"]
            if not isinstance(listed, list) or any(n not in names for n in listed):
                raise ctx.fail(f"{hkey}.replaces_{part}", f"expected a list of existing {part[:-1]} names")
            drop[part] = set(listed)
        hand_links, hand_joints = _parts(ctx, section, f"{hkey}.")
        links = [link for link in links if link.name not in drop["links"]] + hand_links
        joints = [j for j in joints if j.name not in drop["joints"]] + hand_joints
        _check_tree(ctx, root, links, joints)
        link_names = {link.name for link in links}
        for f in extra:
            if f.parent not in link_names:
                raise ctx.fail(f"{hkey}.replaces_links", f"removes link '{f.parent}', parent of frame '{f.name}'")
        for side, foot in feet.items():
            if foot.link not in link_names:
                raise ctx.fail(f"{hkey}.replaces_links", f"removes the {side} foot link '{foot.link}'")
        if "frames" in section:
            hand_roles, hand_extra = _frames(ctx, section["frames"], f"{hkey}.frames", link_names)
            roles, extra = {**roles, **hand_roles}, extra + hand_extra
    _check_roles(ctx, roles, link_names | {f.name for f in extra}, "frames.roles")

    return RobotDescription(
        robot=robot,
        hands=hands,
        root_link=root,
        root_joint=ctx.name(base["joint"], "floating_base.joint"),
        default_height_m=ctx.number(base["default_height_m"], "floating_base.default_height_m", nonnegative=True),
        links=tuple(links),
        joints=tuple(joints),
        frame_roles=MappingProxyType(roles),
        extra_frames=tuple(extra),
        feet=MappingProxyType(feet),
        source=MappingProxyType(source_meta),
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
