"""A MuJoCo model of a robot description, built with ``mujoco.MjSpec`` (no XML, no files needed).

Bodies are the moving links, as in the official MJCF: links on fixed joints are fused into their parent body
(``compiler.fusestatic``: their inertia is added to the parent's, their geometry moves onto it, so MuJoCo's
parent/child contact filtering is the official model's), and each such link keeps a site of its name at its
frame. Extra frames (the virtual toes) are sites too. So every description frame is a body or a site of the same
name. The root gets a free joint named ``description.root_joint`` and starts at ``default_height_m``; revolute
joints become hinges limited to the official MJCF's ranges (:attr:`Joint.mujoco_position_limits_rad`) with its
actuator force limits, and one motor each, in actuated-joint order. Inertials are explicit full tensors (MuJoCo
diagonalises them). Collision geometry: with the official directory (argument or ``$WBDATA_ROBOTS``) the
official one (meshes, which MuJoCo collides as convex hulls, and the primitive shapes), plus visual-only meshes in
group 1; without it, the embedded convex hulls of ``wbdata.robot.collision_geometry`` (meshes made from their
vertices, no files; they enclose the official hulls within a few mm) in place of the official meshes, and the
description's primitive shapes as they are (shoulder cylinders, foot spheres, the Dex3 thumb boxes).

qpos layout: [root xyz (m), root quat wxyz, actuated joints in ``description.actuated_joint_names`` order].
"""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import mujoco

from wbdata.robot.collision_geometry import CollisionHulls, g1_collision_hulls
from wbdata.robot.description import Geometry, Origin, RobotDescription
from wbdata.robot.urdf import mesh_path, resolve_mesh_dir

#: geom group of visual-only meshes (as in the official MJCF); collision geoms stay in group 0.
VISUAL_GROUP = 1
#: Radius of the frame sites (fixed links, extra frames), m; they have no physical effect.
SITE_SIZE_M = 0.005


_T = TypeVar("_T")


def _present(value: _T | None, what: str) -> _T:
    """``value``, which the description's contract requires for this geometry or joint type (else a clear error)."""
    if value is None:
        raise ValueError(f"robot description: {what} is missing")
    return value


def _place(element, origin: Origin) -> None:
    element.pos = list(origin.xyz_m)
    element.quat = list(origin.quat_wxyz())


def _add_geom(spec: mujoco.MjSpec, body, geom: Geometry, *, visual: bool, mesh_dir: Path | None, key: str) -> None:
    if geom.type == "mesh":
        if mesh_dir is None:
            return
        mesh_file = _present(geom.mesh_file, f"{key}: mesh_file")
        name = Path(mesh_file).stem
        if spec.mesh(name) is None:
            spec.add_mesh(name=name, file=str(mesh_path(mesh_dir, mesh_file)))
        g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)
    elif geom.type == "sphere":
        g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[_present(geom.radius_m, f"{key}: radius_m"), 0, 0])
    elif geom.type == "cylinder":
        radius, length = _present(geom.radius_m, f"{key}: radius_m"), _present(geom.length_m, f"{key}: length_m")
        g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, length / 2, 0])
    else:
        g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in _present(geom.size_m, f"{key}: size_m")])
    g.name = key
    _place(g, geom.origin)
    if geom.rgba is not None:
        g.rgba = list(geom.rgba)
    if visual:
        g.contype, g.conaffinity, g.group = 0, 0, VISUAL_GROUP


def _add_hulls(spec: mujoco.MjSpec, body, hulls, link_name: str) -> None:
    for i, hull in enumerate(hulls):
        name = f"{link_name}_hull_{i}"
        spec.add_mesh(name=name, uservert=hull.vertices_link_m.ravel().tolist())
        g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)
        g.name = f"{link_name}_collision_hull_{i}"


def embedded_hulls(description: RobotDescription) -> CollisionHulls | None:
    """The embedded hulls of ``description``'s robot (the G1's, with or without hands), or None."""
    hulls = g1_collision_hulls()
    names = {link.name for link in description.links}
    return hulls if set(hulls.bodies) <= names else None


def build_spec(
    description: RobotDescription, *, official_dir: str | Path | None = None, embedded_geometry: bool = False
) -> mujoco.MjSpec:
    """The MjSpec of ``description`` (compile with ``spec.compile()`` or use :func:`build_model`).

    Args:
        official_dir: official description directory for meshes (see ``urdf.resolve_mesh_dir``; None reads
            ``$WBDATA_ROBOTS``; without one, the embedded hulls, see the module docstring).
        embedded_geometry: the embedded hulls even when an official directory is configured (no meshes read).
    """
    mesh_dir = None if embedded_geometry else resolve_mesh_dir(official_dir)
    hulls = embedded_hulls(description) if mesh_dir is None else None
    spec = mujoco.MjSpec()
    spec.modelname = description.robot
    spec.compiler.degree = False
    spec.compiler.autolimits = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.fusestatic = True
    bodies = {}

    def add_body(parent, link_name: str, origin: Origin):
        body = parent.add_body(name=link_name)
        _place(body, origin)
        link = description.link(link_name)
        inertial = link.inertial
        if inertial is not None:
            ixx, ixy, ixz, iyy, iyz, izz = inertial.inertia_kgm2
            body.mass = inertial.mass_kg
            body.ipos = list(inertial.com_m)
            body.iquat = [1.0, 0.0, 0.0, 0.0]
            body.fullinertia = [ixx, iyy, izz, ixy, ixz, iyz]
            body.explicitinertial = True
        for i, geom in enumerate(link.visuals):
            _add_geom(spec, body, geom, visual=True, mesh_dir=mesh_dir, key=f"{link_name}_visual_{i}")
        for i, geom in enumerate(link.collisions):  # without mesh_dir, meshes are skipped: the hulls stand for them
            _add_geom(spec, body, geom, visual=False, mesh_dir=mesh_dir, key=f"{link_name}_collision_{i}")
        if hulls is not None:
            _add_hulls(spec, body, hulls.hulls_of(link_name), link_name)
        bodies[link_name] = body
        return body

    root = add_body(spec.worldbody, description.root_link, Origin((0.0, 0.0, description.default_height_m)))
    root.add_freejoint(name=description.root_joint)
    for joint in description.tree_joints:
        body = add_body(bodies[joint.parent], joint.child, joint.origin)
        if joint.type == "fixed":
            body.add_site(name=joint.child, size=[SITE_SIZE_M, 0, 0])
        else:
            effort = _present(joint.mujoco_effort_limit_nm, f"joint {joint.name}: effort limit")
            body.add_joint(
                name=joint.name,
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=list(_present(joint.axis, f"joint {joint.name}: axis")),
                range=list(_present(joint.mujoco_position_limits_rad, f"joint {joint.name}: position limits")),
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                actfrcrange=[-effort, effort],
                actfrclimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            )
    for frame in description.extra_frames:
        site = bodies[frame.parent].add_site(name=frame.name, size=[SITE_SIZE_M, 0, 0])
        _place(site, frame.origin)
    for name in description.actuated_joint_names:
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    return spec


def build_model(
    description: RobotDescription, *, official_dir: str | Path | None = None, embedded_geometry: bool = False
) -> mujoco.MjModel:
    """The compiled MuJoCo model of ``description`` (see :func:`build_spec`)."""
    return build_spec(description, official_dir=official_dir, embedded_geometry=embedded_geometry).compile()
