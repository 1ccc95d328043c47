#!/usr/bin/env python
"""One-off generator of ``schemas/robots/unitree_g1.yaml`` from Unitree's official G1 description files.

Run by hand (never at run time) when the official files change::

    python tools/extract_g1_description.py [--official-dir DIR] [--out schemas/robots/unitree_g1.yaml] [--check]

DIR defaults to ``$WBDATA_SHARED/robots/unitree_g1`` or ``<repo>/../shared/robots/unitree_g1``. It must hold
``g1_29dof_rev_1_0.urdf/.xml`` and ``g1_29dof_with_hand_rev_1_0.urdf/.xml``. ``--check`` writes nothing and exits 1
when the generated text differs from the file on disk.

What comes from where:
- links, joints, inertials, limits, geometry: the URDFs (full printed precision; numbers are written with
  ``repr`` so that ``float(yaml value) == float(URDF attribute)`` exactly).
- Dex3 hands: what ``g1_29dof_with_hand_rev_1_0.urdf`` adds or changes relative to ``g1_29dof_rev_1_0.urdf``.
- ``mjcf_position_limits_rad`` / ``mjcf_effort_limit_nm``: only on joints where the official MJCF's ``range`` /
  ``actuatorfrcrange`` is not the 6-significant-digit print of the URDF value (the MJCF is printed with %g).
- foot contact spheres: the four ``<sphere radius=0.005>`` collisions of each ankle_roll_link in the URDF, checked
  equal to the MJCF's four sphere geoms of the same body.
- the pelvis start height: the MJCF's ``<body name="pelvis" pos="0 0 0.793">``.
The script checks that the MJCF kinematics (body positions, joint axes) agree with the URDF to the MJCF's printing
precision, and stops (exit 2) on anything it does not understand rather than guessing.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
BASE = "g1_29dof_rev_1_0"
WITH_HAND = "g1_29dof_with_hand_rev_1_0"
SOURCE = {
    "repository": "unitreerobotics/unitree_ros",
    "path": "robots/g1_description",
    "commit": "d6f13aad60320ce1d60a07b82a76b5a553f2a0a9",
    "license": "BSD-3-Clause, Unitree Robotics (see the official directory's LICENSE)",
}
# The frames retargeting and labels refer to by role (role -> link or extra frame name).
FRAME_ROLES = {
    "pelvis": "pelvis",
    "torso": "torso_link",
    "head": "head_link",
    "imu_pelvis": "imu_in_pelvis",
    "imu_torso": "imu_in_torso",
    "camera_d435": "d435_link",
    "lidar_mid360": "mid360_link",
    "left_foot": "left_ankle_roll_link",
    "right_foot": "right_ankle_roll_link",
    "left_toe": "left_toe_link",
    "right_toe": "right_toe_link",
    "left_wrist": "left_wrist_yaw_link",
    "right_wrist": "right_wrist_yaw_link",
}
HAND_FRAME_ROLES = {"left_palm": "left_hand_palm_link", "right_palm": "right_hand_palm_link"}
# GMR's virtual toe bodies (docs/GMR_NOTES.md: "toe_link (0.1,0,-0.02 from ankle_roll)"); not in the official files.
TOE_OFFSET_M = (0.1, 0.0, -0.02)


class ExtractError(Exception):
    pass


def fnum(text: str | None, where: str) -> float:
    if text is None:
        raise ExtractError(f"{where}: missing number")
    try:
        value = float(text)
    except ValueError:
        raise ExtractError(f"{where}: not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ExtractError(f"{where}: not finite: {text!r}")
    return value


def fvec(text: str | None, n: int, where: str, default: tuple[float, ...] | None = None) -> tuple[float, ...]:
    if text is None and default is not None:
        return default
    parts = (text or "").split()
    if len(parts) != n:
        raise ExtractError(f"{where}: expected {n} numbers, got {text!r}")
    return tuple(fnum(p, where) for p in parts)


# ----------------------------------------------------------------------------------------------------- URDF parse


@dataclass
class UGeom:
    kind: str
    xyz: tuple[float, ...]
    rpy: tuple[float, ...]
    params: dict
    rgba: tuple[float, ...] | None = None


@dataclass
class ULink:
    name: str
    inertial: dict | None
    visuals: list[UGeom] = field(default_factory=list)
    collisions: list[UGeom] = field(default_factory=list)


@dataclass
class UJoint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, ...]
    rpy: tuple[float, ...]
    axis: tuple[float, ...] | None
    limit: dict | None
    dont_collapse: bool


def parse_origin(elem: ET.Element | None, where: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    zero = (0.0, 0.0, 0.0)
    if elem is None:
        return zero, zero
    return fvec(elem.get("xyz"), 3, f"{where} origin xyz", zero), fvec(elem.get("rpy"), 3, f"{where} origin rpy", zero)


def parse_geometry(elem: ET.Element, materials: dict, where: str) -> UGeom:
    xyz, rpy = parse_origin(elem.find("origin"), where)
    geometry = elem.find("geometry")
    if geometry is None or len(geometry) != 1:
        raise ExtractError(f"{where}: expected one geometry element")
    shape = geometry[0]
    if shape.tag == "mesh":
        filename = shape.get("filename", "")
        if not filename.startswith("meshes/") or shape.get("scale") is not None:
            raise ExtractError(f"{where}: unexpected mesh reference {shape.attrib}")
        params = {"file": filename[len("meshes/") :]}
    elif shape.tag == "sphere":
        params = {"radius_m": fnum(shape.get("radius"), f"{where} radius")}
    elif shape.tag == "cylinder":
        params = {
            "radius_m": fnum(shape.get("radius"), f"{where} radius"),
            "length_m": fnum(shape.get("length"), f"{where} length"),
        }
    elif shape.tag == "box":
        params = {"size_m": list(fvec(shape.get("size"), 3, f"{where} size"))}
    else:
        raise ExtractError(f"{where}: unsupported geometry {shape.tag}")
    rgba = None
    material = elem.find("material")
    if material is not None:
        color = material.find("color")
        rgba = fvec(color.get("rgba"), 4, f"{where} rgba") if color is not None else materials[material.get("name")]
    return UGeom(shape.tag, xyz, rpy, params, rgba)


def parse_urdf(path: Path) -> tuple[str, dict[str, ULink], dict[str, UJoint]]:
    root = ET.parse(path).getroot()
    materials = {}
    for m in root.findall("material"):
        color = m.find("color")
        if color is not None:
            materials[m.get("name")] = fvec(color.get("rgba"), 4, f"material {m.get('name')}")
    links: dict[str, ULink] = {}
    for elem in root.findall("link"):
        name = elem.get("name")
        where = f"{path.name} link {name}"
        inertial = None
        ie = elem.find("inertial")
        if ie is not None:
            xyz, rpy = parse_origin(ie.find("origin"), where + " inertial")
            if rpy != (0.0, 0.0, 0.0):
                raise ExtractError(f"{where}: rotated inertial frames are not in the schema")
            inertia = ie.find("inertia")
            inertial = {
                "mass_kg": fnum(ie.find("mass").get("value"), where + " mass"),
                "com_m": list(xyz),
                "inertia_kgm2": [
                    fnum(inertia.get(k), f"{where} {k}") for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
                ],
            }
        link = ULink(name, inertial)
        for i, v in enumerate(elem.findall("visual")):
            link.visuals.append(parse_geometry(v, materials, f"{where} visual {i}"))
        for i, c in enumerate(elem.findall("collision")):
            link.collisions.append(parse_geometry(c, materials, f"{where} collision {i}"))
        links[name] = link
    joints: dict[str, UJoint] = {}
    for elem in root.findall("joint"):
        name = elem.get("name")
        where = f"{path.name} joint {name}"
        jtype = elem.get("type")
        if jtype not in ("revolute", "fixed"):
            raise ExtractError(f"{where}: unsupported type {jtype}")
        xyz, rpy = parse_origin(elem.find("origin"), where)
        axis = limit = None
        if jtype == "revolute":
            axis = fvec(elem.find("axis").get("xyz"), 3, where + " axis")
            le = elem.find("limit")
            limit = {k: fnum(le.get(k), f"{where} {k}") for k in ("lower", "upper", "velocity", "effort")}
        joints[name] = UJoint(
            name,
            jtype,
            elem.find("parent").get("link"),
            elem.find("child").get("link"),
            xyz,
            rpy,
            axis,
            limit,
            elem.get("dont_collapse") == "true",
        )
    return root.get("name"), links, joints


# ----------------------------------------------------------------------------------------------------- MJCF parse


@dataclass
class MBody:
    name: str
    parent: str | None
    pos: tuple[float, ...]
    quat: tuple[float, ...]
    joint: dict | None
    spheres: list[tuple[tuple[float, ...], float]]


def parse_mjcf(path: Path) -> dict[str, MBody]:
    """Bodies of an MJCF file by name (parent-before-child order), with their hinge joint and sphere geoms."""
    root = ET.parse(path).getroot()
    compiler = root.find("compiler")
    if compiler is None or compiler.get("angle") != "radian":
        raise ExtractError(f"{path.name}: expected <compiler angle='radian'>")
    bodies: dict[str, MBody] = {}

    def visit(elem: ET.Element, parent: str | None) -> None:
        name = elem.get("name")
        where = f"{path.name} body {name}"
        joint = None
        je = elem.find("joint")
        if je is not None and je.get("type") != "free":
            joint = {
                "name": je.get("name"),
                "axis": fvec(je.get("axis"), 3, where + " axis"),
                "range": fvec(je.get("range"), 2, where + " range"),
                "actuatorfrcrange": fvec(je.get("actuatorfrcrange"), 2, where + " actuatorfrcrange"),
            }
        spheres = [
            (fvec(g.get("pos"), 3, where + " geom pos", (0.0, 0.0, 0.0)), fnum(g.get("size"), where + " size"))
            for g in elem.findall("geom")
            if g.get("type", "sphere") == "sphere"
        ]
        bodies[name] = MBody(
            name,
            parent,
            fvec(elem.get("pos"), 3, where + " pos", (0.0, 0.0, 0.0)),
            fvec(elem.get("quat"), 4, where + " quat", (1.0, 0.0, 0.0, 0.0)),
            joint,
            spheres,
        )
        for child in elem.findall("body"):
            visit(child, name)

    for worldbody in root.findall("worldbody"):
        for elem in worldbody.findall("body"):
            visit(elem, None)
    return bodies


def printed(value: float) -> float:
    """The value as MuJoCo's XML writer prints it (%g, 6 significant digits)."""
    return float(f"{value:.6g}")


def rpy_matrix(rpy: tuple[float, ...]) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw -> rotation matrix Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def quat_matrix(q: tuple[float, ...]) -> np.ndarray:
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def check_mjcf_kinematics(joints: dict[str, UJoint], bodies: dict[str, MBody], mjcf_name: str) -> None:
    """Zero-configuration body placements (relative to the root) and hinge axes agree with the URDF.

    MuJoCo fuses fixed-joint links into their parent body, so placements are compared in the root frame.
    Tolerance 5e-5 m / rad: the MJCF prints 6 significant digits and errors add up along a chain.
    """
    by_child = {j.child: j for j in joints.values()}
    urdf_pose: dict[str, tuple[np.ndarray, np.ndarray]] = {"pelvis": (np.eye(3), np.zeros(3))}

    def pose(link: str) -> tuple[np.ndarray, np.ndarray]:
        if link not in urdf_pose:
            j = by_child[link]
            rot, pos = pose(j.parent)
            urdf_pose[link] = (rot @ rpy_matrix(j.rpy), pos + rot @ np.array(j.xyz))
        return urdf_pose[link]

    mj_pose: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for body in bodies.values():
        if body.parent is None:
            mj_pose[body.name] = (np.eye(3), np.zeros(3))  # the root's own pos/quat is its start pose
            continue
        rot, pos = mj_pose[body.parent]
        mj_pose[body.name] = (rot @ quat_matrix(body.quat), pos + rot @ np.array(body.pos))
        if body.name not in by_child:
            raise ExtractError(f"{mjcf_name}: body {body.name} is not a URDF link")
        (ur, up), (mr, mp) = pose(body.name), mj_pose[body.name]
        if np.abs(ur - mr).max() > 5e-5 or np.abs(up - mp).max() > 5e-5:
            raise ExtractError(f"{mjcf_name}: body {body.name} placement differs from the URDF")
        joint = by_child[body.name]
        mj_joint = body.joint["name"] if body.joint else None
        if mj_joint != (joint.name if joint.type == "revolute" else None):
            raise ExtractError(f"{mjcf_name}: body {body.name} carries joint {mj_joint}, URDF says {joint.name}")
        if body.joint and tuple(printed(a) for a in joint.axis) != body.joint["axis"]:
            raise ExtractError(f"{mjcf_name}: joint {joint.name} axis differs from the URDF")
    missing = {j.name for j in joints.values() if j.type == "revolute"} - {
        b.joint["name"] for b in bodies.values() if b.joint
    }
    if missing:
        raise ExtractError(f"{mjcf_name}: joints {sorted(missing)} are missing")


def mjcf_overrides(joints: dict[str, UJoint], bodies: dict[str, MBody], mjcf_name: str) -> dict[str, dict]:
    """Per-joint MJCF range / force limit where it is not the 6-digit print of the URDF value."""
    overrides: dict[str, dict] = {}
    for joint in joints.values():
        if joint.type == "fixed":
            continue
        mj = bodies[joint.child].joint
        lo, hi = joint.limit["lower"], joint.limit["upper"]
        mlo, mhi = mj["range"]
        entry = {}
        if (printed(lo), printed(hi)) != (mlo, mhi):
            entry["mjcf_position_limits_rad"] = [lo if printed(lo) == mlo else mlo, hi if printed(hi) == mhi else mhi]
        flo, fhi = mj["actuatorfrcrange"]
        if flo != -fhi:
            raise ExtractError(f"{mjcf_name} joint {joint.name}: asymmetric actuatorfrcrange")
        if printed(joint.limit["effort"]) != fhi:
            entry["mjcf_effort_limit_nm"] = fhi
        if entry:
            overrides[joint.name] = entry
    return overrides


# ----------------------------------------------------------------------------------------------------- YAML writing


def yfloat(value: float) -> str:
    """repr() of a float in a form YAML 1.1 (PyYAML) reads back as the same float ('1e-07' -> '1.0e-07')."""
    text = repr(float(value))
    if "e" in text:
        mantissa, exponent = text.split("e")
        if "." not in mantissa:
            mantissa += ".0"
        text = f"{mantissa}e{exponent}"
    return text


def yval(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return yfloat(value)
    if isinstance(value, int):
        return yfloat(float(value))
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(yval(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {yval(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def geom_entry(g: UGeom) -> dict:
    entry = {"type": g.kind, **g.params}
    if g.xyz != (0.0, 0.0, 0.0) or g.rpy != (0.0, 0.0, 0.0):
        entry["origin"] = {"xyz_m": list(g.xyz), "rpy_rad": list(g.rpy)}
    if g.rgba is not None:
        entry["rgba"] = list(g.rgba)
    return entry


def link_lines(link: ULink, indent: str) -> list[str]:
    out = [f"{indent}- name: {link.name}"]
    if link.inertial is not None:
        out.append(f"{indent}  inertial: {yval(link.inertial)}")
    for key, geoms in (("visual", link.visuals), ("collision", link.collisions)):
        if geoms:
            out.append(f"{indent}  {key}:")
            out += [f"{indent}    - {yval(geom_entry(g))}" for g in geoms]
    return out


def joint_lines(joint: UJoint, overrides: dict, indent: str) -> list[str]:
    out = [
        f"{indent}- name: {joint.name}",
        f"{indent}  type: {joint.type}",
        f"{indent}  parent: {joint.parent}",
        f"{indent}  child: {joint.child}",
        f"{indent}  origin: {yval({'xyz_m': list(joint.xyz), 'rpy_rad': list(joint.rpy)})}",
    ]
    if joint.type == "revolute":
        out += [
            f"{indent}  axis: {yval(list(joint.axis))}",
            f"{indent}  position_limits_rad: {yval([joint.limit['lower'], joint.limit['upper']])}",
            f"{indent}  velocity_limit_rad_s: {yval(joint.limit['velocity'])}",
            f"{indent}  effort_limit_nm: {yval(joint.limit['effort'])}",
        ]
        for key, value in overrides.get(joint.name, {}).items():
            out.append(f"{indent}  {key}: {yval(value)}")
    if joint.dont_collapse:
        out.append(f"{indent}  dont_collapse: true")
    return out


def tree_lines(links: list[ULink], joints: list[UJoint], overrides: dict, indent: str) -> list[str]:
    """The ``links:`` and ``joints:`` sections at ``indent``."""
    out = [f"{indent}links:"]
    for link in links:
        out += link_lines(link, indent + "  ")
    out.append(f"{indent}joints:")
    for joint in joints:
        out += joint_lines(joint, overrides, indent + "  ")
    return out


HEADER = """\
# The Unitree G1 (29 DoF, rev 1.0) robot description in wbdata's own schema, with the Dex3 hands as an option.
# GENERATED by tools/extract_g1_description.py from Unitree's official URDF/MJCF (see `source`); do not edit by
# hand: fix the tool and re-run it. Loaded and validated by wbdata/robot/description.py; the URDF (pinocchio,
# placo) and MuJoCo (MjSpec) models are built from it (wbdata/robot/urdf.py, mjcf.py), and tests/robot/ hold it
# equal to the official files. Meshes are not embedded: geometry items of type mesh name a file in the official
# description's meshes/ directory, used only when the caller points at that directory ($WBDATA_ROBOTS).
#
# Conventions: metres, radians, seconds, kilograms, newton-metres. Numbers are the official files' values at full
# printed precision (a value here == float(the official attribute)).
#
# schema / version   wbdata.robot_description / 1.
# robot              the model name (the official URDF's robot name).
# source             provenance: repository, commit, license, sha256 of each official file read.
# floating_base      link: the root link of the kinematic tree (the free-flyer / MuJoCo free joint attaches here);
#                    joint: name of the MuJoCo free joint; default_height_m: the root's start height (official MJCF).
# links[]            name; inertial (absent for massless frames): mass_kg, com_m (xyz in the link frame),
#                    inertia_kgm2 = [ixx, ixy, ixz, iyy, iyz, izz] about the COM, axes of the link frame (URDF order);
#                    visual[] / collision[]: geometry items {type: sphere (radius_m) | cylinder (radius_m, length_m,
#                    along local z) | box (size_m, full edge lengths) | mesh (file), origin: {xyz_m, rpy_rad}
#                    (omitted = identity), rgba (visual colour)}.
# joints[]           name; type revolute | fixed; parent, child (link names); origin {xyz_m, rpy_rad}: child frame in
#                    the parent frame, URDF rpy = fixed-axis roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll);
#                    revolute only: axis (unit, child frame), position_limits_rad [lower, upper],
#                    velocity_limit_rad_s, effort_limit_nm (all from the URDF); mjcf_position_limits_rad /
#                    mjcf_effort_limit_nm: present only where the official MJCF disagrees with the URDF (the MuJoCo
#                    model uses these; the URDF model uses the URDF values); dont_collapse: as in the official URDF.
#                    Actuated joint order = depth-first over the tree, children in list order (= the Unitree SDK
#                    order of schemas/robots/unitree_g1_29dof_joints.yaml, and MuJoCo's qpos order).
# frames             roles: role -> frame name (a link or an extra frame) used by retargeting and labelling;
#                    extra[]: frames that are not official links {name, parent (link), origin}.
# foot_contacts      per side: link (the sole link), radius_m, sphere_centers_m[] (in that link's frame): the official
#                    foot collision spheres. The sole contact points, foot flat on the ground, are the centres
#                    lowered by radius_m along the link's z.
# hands              optional hand models (load_description(hands=NAME)): robot (model name with the hands),
#                    replaces_links / replaces_joints (removed from the base), links[], joints[], frames.roles.
"""


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def tree_order(links: dict[str, ULink], joints: dict[str, UJoint], root: str) -> tuple[list[str], list[str]]:
    """Links and joints in depth-first pre-order from ``root`` (a joint, then its child's subtree), children in file
    order; raises if the links and joints are not one connected tree."""
    children: dict[str, list[UJoint]] = {}
    for j in joints.values():
        children.setdefault(j.parent, []).append(j)
    link_order, joint_order = [root], []

    def visit(link: str) -> None:
        for j in children.get(link, []):
            joint_order.append(j.name)
            link_order.append(j.child)
            visit(j.child)

    visit(root)
    if sorted(link_order) != sorted(links) or sorted(joint_order) != sorted(joints):
        raise ExtractError("the URDF is not one connected tree")
    return link_order, joint_order


def generate(official_dir: Path) -> str:
    files = {f"{stem}{ext}": official_dir / f"{stem}{ext}" for stem in (BASE, WITH_HAND) for ext in (".urdf", ".xml")}
    for path in files.values():
        if not path.is_file():
            raise ExtractError(f"missing official file {path}")
    robot, links, joints = parse_urdf(files[f"{BASE}.urdf"])
    hand_robot, hlinks, hjoints = parse_urdf(files[f"{WITH_HAND}.urdf"])
    roots = set(links) - {j.child for j in joints.values()}
    if roots != {"pelvis"}:
        raise ExtractError(f"expected the tree root 'pelvis', found {sorted(roots)}")
    base_mjcf = parse_mjcf(files[f"{BASE}.xml"])
    hand_mjcf = parse_mjcf(files[f"{WITH_HAND}.xml"])
    check_mjcf_kinematics(joints, base_mjcf, f"{BASE}.xml")
    check_mjcf_kinematics(hjoints, hand_mjcf, f"{WITH_HAND}.xml")
    overrides = mjcf_overrides(joints, base_mjcf, f"{BASE}.xml")

    # Hands: what the with-hand URDF adds or changes; everything else must be identical in both files.
    changed = [n for n in links if n in hlinks and hlinks[n] != links[n]]
    if changed:
        raise ExtractError(f"with-hand URDF changes base links {changed}: not a pure hand addition")
    replaced_links = [n for n in links if n not in hlinks]
    replaced_joints = [n for n in joints if n not in hjoints or hjoints[n] != joints[n]]
    hand_links = [n for n in hlinks if n not in links]
    hand_joints = [n for n in hjoints if n not in joints or n in replaced_joints]
    hand_overrides = mjcf_overrides({n: hjoints[n] for n in hand_joints}, hand_mjcf, f"{WITH_HAND}.xml")
    if mjcf_overrides({n: hjoints[n] for n in joints if n in hjoints}, hand_mjcf, f"{WITH_HAND}.xml") != overrides:
        raise ExtractError("the with-hand MJCF changes the limits of body joints")

    # Feet: the URDF's sphere collisions, checked against the MJCF's sphere geoms.
    feet = {}
    for side in ("left", "right"):
        link = f"{side}_ankle_roll_link"
        spheres = [g for g in links[link].collisions if g.kind == "sphere"]
        radii = {g.params["radius_m"] for g in spheres}
        centers = [list(g.xyz) for g in spheres]
        mj = base_mjcf[link].spheres
        if len(spheres) < 3 or len(radii) != 1 or [list(p) for p, _ in mj] != centers or {r for _, r in mj} != radii:
            raise ExtractError(f"{link}: URDF and MJCF foot spheres disagree or are not 3+ equal spheres")
        feet[side] = {"link": link, "radius_m": radii.pop(), "sphere_centers_m": centers}
    pelvis = base_mjcf["pelvis"]
    if pelvis.pos[:2] != (0.0, 0.0):
        raise ExtractError("MJCF pelvis start position is not above the origin")

    link_order, joint_order = tree_order(links, joints, "pelvis")
    out = [HEADER.rstrip("\n"), "schema: wbdata.robot_description", "version: 1", f"robot: {robot}", "source:"]
    out += [f"  {k}: {v}" for k, v in SOURCE.items()]
    out.append("  sha256:")
    out += [f"    {name}: {sha256(path)}" for name, path in files.items()]
    out += [
        "floating_base:",
        "  link: pelvis",
        "  joint: floating_base_joint",
        f'  default_height_m: {yval(pelvis.pos[2])}  # {BASE}.xml <body name="pelvis" pos>',
    ]
    out += tree_lines([links[n] for n in link_order], [joints[n] for n in joint_order], overrides, "")
    out += ["frames:", "  roles:"]
    out += [f"    {role}: {name}" for role, name in FRAME_ROLES.items()]
    out += [
        "  extra:",
        f"    # GMR's virtual toe bodies, {list(TOE_OFFSET_M)} m from the ankle roll link (GMR's G1 model).",
    ]
    for side in ("left", "right"):
        origin = {"xyz_m": list(TOE_OFFSET_M), "rpy_rad": [0.0, 0.0, 0.0]}
        out.append(f"    - {{name: {side}_toe_link, parent: {side}_ankle_roll_link, origin: {yval(origin)}}}")
    out += [
        "foot_contacts:",
        f"  # The <sphere> collisions of each ankle_roll_link in {BASE}.urdf (identical <geom size=radius pos=centre>",
        f"  # sphere geoms in {BASE}.xml): heel pair at x = -0.05 m, toe pair at x = +0.12 m.",
    ]
    for side, foot in feet.items():
        out.append(f"  {side}: {yval(foot)}")
    out += [
        "hands:",
        "  dex3:",
        f"    # Unitree Dex3-1 hands: the difference between {WITH_HAND}.urdf and {BASE}.urdf.",
        f"    robot: {hand_robot}",
        f"    replaces_links: {yval(replaced_links)}",
        f"    replaces_joints: {yval(replaced_joints)}",
    ]
    out += tree_lines([hlinks[n] for n in hand_links], [hjoints[n] for n in hand_joints], hand_overrides, "    ")
    out += ["    frames:", "      roles:"]
    out += [f"        {role}: {name}" for role, name in HAND_FRAME_ROLES.items()]
    return "\n".join(out) + "\n"


def default_official_dir() -> Path:
    shared = Path(os.environ["WBDATA_SHARED"]) if os.environ.get("WBDATA_SHARED") else REPO.parent / "shared"
    return shared / "robots" / "unitree_g1"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--official-dir", type=Path, default=default_official_dir())
    parser.add_argument("--out", type=Path, default=REPO / "schemas" / "robots" / "unitree_g1.yaml")
    parser.add_argument("--check", action="store_true", help="exit 1 if --out differs from the generated text")
    args = parser.parse_args(argv)
    try:
        text = generate(args.official_dir)
    except (ExtractError, ET.ParseError, OSError) as exc:
        print(f"extract_g1_description: {exc}", file=sys.stderr)
        return 2
    if args.check:
        same = args.out.is_file() and args.out.read_text(encoding="utf-8") == text
        print(f"{args.out}: {'up to date' if same else 'differs from the official files; re-run without --check'}")
        return 0 if same else 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
