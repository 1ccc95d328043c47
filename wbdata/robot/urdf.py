"""URDF text from a robot description, for pinocchio (``buildModelFromXML``) and placo (``RobotWrapper``).

Geometry: by default only the primitive shapes (the G1's foot spheres, shoulder cylinders, Dex3 thumb boxes);
with the official description directory (argument or ``$WBDATA_ROBOTS``) also the mesh visuals and collisions,
referenced by absolute path. Numbers are written with ``repr`` so a parser reads back the exact floats.
The root link carries no joint: attach a free-flyer when building (``pin.JointModelFreeFlyer()``; placo adds its
own floating base).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

from wbdata.io import atomic_write_bytes
from wbdata.robot.description import Geometry, Joint, Link, Origin, RobotDescription

#: Environment variable naming the official robot description directory (for meshes).
ROBOTS_ENV = "WBDATA_ROBOTS"
#: The G1's sub-directory when $WBDATA_ROBOTS names a directory of several robots (like ../shared/robots).
G1_SUBDIR = "unitree_g1"


def resolve_mesh_dir(official_dir: str | Path | None = None) -> Path | None:
    """The official ``meshes/`` directory, or None when no official directory is configured.

    Args:
        official_dir: the official G1 description directory (holding ``meshes/``) or a directory of robots holding
            ``unitree_g1/meshes/``; None reads ``$WBDATA_ROBOTS`` (unset or empty -> None).

    Raises:
        FileNotFoundError: a directory is configured but holds no ``meshes/`` directory.
    """
    if official_dir is None:
        official_dir = os.environ.get(ROBOTS_ENV) or None
        if official_dir is None:
            return None
    base = Path(official_dir).expanduser().resolve()
    for candidate in (base / "meshes", base / G1_SUBDIR / "meshes"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"{base}: no meshes/ (or {G1_SUBDIR}/meshes/) directory in the official robot directory")


def mesh_path(mesh_dir: Path, mesh_file: str) -> Path:
    """The path of a mesh named by the description; FileNotFoundError naming it when it is missing."""
    path = mesh_dir / mesh_file
    if not path.is_file():
        raise FileNotFoundError(f"{path}: mesh file named by the robot description is missing")
    return path


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def _origin(origin: Origin) -> str:
    return f'<origin xyz="{_vec(origin.xyz_m)}" rpy="{_vec(origin.rpy_rad)}"/>'


def _shape(geom: Geometry, mesh_dir: Path | None) -> str | None:
    """The ``<geometry>`` child of one shape; None for a mesh without a mesh directory."""
    if geom.type == "sphere":
        return f'<sphere radius="{_num(geom.radius_m)}"/>'
    if geom.type == "cylinder":
        return f'<cylinder radius="{_num(geom.radius_m)}" length="{_num(geom.length_m)}"/>'
    if geom.type == "box":
        return f'<box size="{_vec(geom.size_m)}"/>'
    if mesh_dir is None:
        return None
    return f"<mesh filename={quoteattr(str(mesh_path(mesh_dir, geom.mesh_file)))}/>"


def _link(link: Link, mesh_dir: Path | None, geometry: bool) -> list[str]:
    out = [f"  <link name={quoteattr(link.name)}>"]
    if link.inertial is not None:
        ixx, ixy, ixz, iyy, iyz, izz = (_num(v) for v in link.inertial.inertia_kgm2)
        out += [
            "    <inertial>",
            f'      <origin xyz="{_vec(link.inertial.com_m)}" rpy="0.0 0.0 0.0"/>',
            f'      <mass value="{_num(link.inertial.mass_kg)}"/>',
            f'      <inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>',
            "    </inertial>",
        ]
    if geometry:
        for tag, geoms in (("visual", link.visuals), ("collision", link.collisions)):
            for geom in geoms:
                shape = _shape(geom, mesh_dir)
                if shape is None:
                    continue
                out += [f"    <{tag}>", f"      {_origin(geom.origin)}", f"      <geometry>{shape}</geometry>"]
                if tag == "visual" and geom.rgba is not None:
                    rgba = _vec(geom.rgba)
                    out.append(
                        f'      <material name="rgba_{rgba.replace(" ", "_")}"><color rgba="{rgba}"/></material>'
                    )
                out.append(f"    </{tag}>")
    out.append("  </link>")
    return out


def _joint(joint: Joint) -> list[str]:
    collapse = ' dont_collapse="true"' if joint.dont_collapse else ""
    out = [
        f"  <joint name={quoteattr(joint.name)} type={quoteattr(joint.type)}{collapse}>",
        f"    {_origin(joint.origin)}",
        f"    <parent link={quoteattr(joint.parent)}/>",
        f"    <child link={quoteattr(joint.child)}/>",
    ]
    if joint.type == "revolute":
        lower, upper = joint.position_limits_rad
        out += [
            f'    <axis xyz="{_vec(joint.axis)}"/>',
            f'    <limit lower="{_num(lower)}" upper="{_num(upper)}" effort="{_num(joint.effort_limit_nm)}"'
            f' velocity="{_num(joint.velocity_limit_rad_s)}"/>',
        ]
    out.append("  </joint>")
    return out


def urdf_text(description: RobotDescription, *, official_dir: str | Path | None = None, geometry: bool = True) -> str:
    """The URDF of ``description``.

    Args:
        official_dir: official description directory for mesh geometry (see :func:`resolve_mesh_dir`; None reads
            ``$WBDATA_ROBOTS``, and without it only primitive shapes are written).
        geometry: False writes no visual/collision geometry at all (kinematics and inertia only).

    Extra frames (e.g. the virtual toes) are written as massless links on fixed joints, so pinocchio and placo
    expose them as frames.
    """
    mesh_dir = resolve_mesh_dir(official_dir) if geometry else None
    out = [
        '<?xml version="1.0"?>',
        f"<!-- Generated by wbdata.robot.urdf from {Path(description.path).name} (robot {description.robot}). -->",
        f"<robot name={quoteattr(description.robot)}>",
    ]
    for link in description.links:
        out += _link(link, mesh_dir, geometry)
    for joint in description.joints:
        out += _joint(joint)
    for frame in description.extra_frames:
        out.append(f"  <link name={quoteattr(frame.name)}/>")
        out += _joint(Joint(f"{frame.name}_joint", "fixed", frame.parent, frame.name, frame.origin))
    out.append("</robot>")
    return "\n".join(out) + "\n"


def default_cache_dir() -> Path:
    """``$WBDATA_CACHE/robots`` or ``~/.cache/wbdata/robots``."""
    root = os.environ.get("WBDATA_CACHE") or Path.home() / ".cache" / "wbdata"
    return Path(root) / "robots"


def urdf_path(
    description: RobotDescription,
    *,
    official_dir: str | Path | None = None,
    geometry: bool = True,
    cache_dir: str | Path | None = None,
) -> Path:
    """Write :func:`urdf_text` to a content-addressed file (once) and return its absolute path (placo needs a path).

    The file name holds the sha256 of the text, so a changed description or mesh directory gives a new file and
    concurrent writers produce the same bytes (written atomically).
    """
    text = urdf_text(description, official_dir=official_dir, geometry=geometry)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    path = Path(cache_dir or default_cache_dir()).resolve() / f"{description.robot}-{digest}.urdf"
    if not path.is_file():
        atomic_write_bytes(path, text.encode("utf-8"))
    return path
