"""The file contract of a robot description (``wbdata.robot_description`` version 1) and :func:`parse_description`.

Loading checks every key, type, number and tree invariant and raises :class:`~wbdata.errors.SchemaError` naming
the file and the bad key, e.g. ``joints[left_knee_joint].axis``. Hand models in the file's ``hands`` section are
composed in on request.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat

from wbdata.errors import SchemaError
from wbdata.schema import Contract, ContractT, named_entries, parse_contract

from .model import (
    SCHEMA_KIND,
    SCHEMA_VERSION,
    ExtraFrame,
    FootContacts,
    Geometry,
    Inertial,
    Joint,
    Link,
    Origin,
    RobotDescription,
)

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
