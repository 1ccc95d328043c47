"""The G1's embedded collision geometry: convex hulls per official collision mesh
(``schemas/robots/unitree_g1_collision_hulls.npz``, the exact geometry), capsules per rigid body
(``schemas/robots/unitree_g1_collision.yaml``, a cheap conservative bound) and the signed distance between capsules.

Both ENCLOSE the official collision shapes, so separation on them implies separation of the official meshes, and
both run on a fresh install with no robot files. The hulls (``tools/fit_collision_hulls.py``) are each mesh's
convex hull reduced to 84-404 vertices, at most ``margin_m`` (<= 2 mm) outside it; MuJoCo (``wbdata.robot.mjcf``)
and coal (:func:`coal_convex`) collide them as convex shapes. The capsules (``tools/fit_collision_capsules.py``)
read near pairs up to ~8 cm closer, but their distance is a few vectorised lines of numpy. A sphere is a capsule of
zero length. Both belong to rigid bodies, named by the body's link (links on fixed joints are fused into their
parent, as MuJoCo fuses them: ``head_link`` and ``logo_link`` into ``torso_link``, ``pelvis_contour_link`` into
``pelvis``), in that link's frame.

Units: metres. A signed distance is negative when the capsules overlap (its magnitude is the overlap depth along
the line between the segments' closest points).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_contract, schemas_root

G1_COLLISION = "robots/unitree_g1_collision.yaml"
COLLISION_KIND = "wbdata.robot_collision"
G1_COLLISION_HULLS = "robots/unitree_g1_collision_hulls.npz"
HULLS_KIND = "wbdata.robot_collision_hulls"
HULLS_VERSION = 1
#: The arrays of a hulls file, and the shape of each (V: all vertices, H: hulls).
_HULL_ARRAYS = {
    "kind": (),
    "version": (),
    "robot": (),
    "tool": (),
    "body": ("H",),
    "link": ("H",),
    "mesh_file": ("H",),
    "mesh_sha256": ("H",),
    "official_vertex_count": ("H",),
    "vertex_offset": ("H+1",),
    "vertices_link_m": ("V", 3),
    "excess_m": ("H",),
    "check_near_m": (),
    "check_samples": (),
    "check_seed": (),
    "check_tolerance_m": (),
    "check_median_m": (),
    "check_p95_m": (),
    "check_max_m": (),
}

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1)]
Sha256 = Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]

#: Below this length (m) a segment is treated as a point (a sphere), and below this separation (m) of the two
#: closest points the witness direction is chosen, not computed.
_EPS_M = 1e-9


class CapsuleFile(Contract):
    point_a_m: Vector3
    point_b_m: Vector3
    radius_m: PositiveFloat


class SourceShapeFile(Contract):
    """One official collision shape a body's capsules enclose (as the robot description names it)."""

    link: Name
    type: Annotated[str, Field(pattern="^(mesh|sphere|cylinder)$")]
    file: Name | None = None
    sha256: Sha256 | None = None


class FitFile(Contract):
    """What the fit tool measured for one link (see the YAML header)."""

    hull_volume_m3: PositiveFloat
    capsule_volume_m3: PositiveFloat
    volume_ratio: PositiveFloat
    max_excess_m: NonNegativeFloat


class LinkCapsulesFile(Contract):
    link: Name
    source: Annotated[list[SourceShapeFile], Field(min_length=1)]
    fit: FitFile
    capsules: Annotated[list[CapsuleFile], Field(min_length=1)]


class MeshDistanceCheckFile(Contract):
    """The measured agreement with the official geometry (tests/robot/test_collision_geometry.py)."""

    max_underestimate_m: NonNegativeFloat
    near_m: PositiveFloat
    samples: Annotated[int, Field(gt=0)]
    seed: int


class CollisionFile(Contract):
    robot: Name
    tool: Name
    mesh_distance_check: MeshDistanceCheckFile
    links: Annotated[list[LinkCapsulesFile], Field(min_length=1)]


@dataclass(frozen=True)
class CollisionCapsules:
    """Capsules of a robot's links (C capsules; a link may have several).

    Attributes:
        robot: the robot model name.
        link_names: (C,) the link each capsule belongs to (a description link name), grouped by link.
        point_a_link_m, point_b_link_m: (C, 3) segment end points in the capsule's link frame, m (read-only).
        radius_m: (C,) capsule radii, m (read-only).
        max_underestimate_m: the measured bound on how much smaller a link-pair capsule distance is than the
            official-mesh distance, for pairs within ``near_m`` (never larger: capsules enclose the meshes).
        near_m: the distance range over which ``max_underestimate_m`` was measured, m.
        path: the file loaded.
    """

    robot: str
    link_names: tuple[str, ...]
    point_a_link_m: np.ndarray
    point_b_link_m: np.ndarray
    radius_m: np.ndarray
    max_underestimate_m: float
    near_m: float
    path: str

    @property
    def links(self) -> tuple[str, ...]:
        """The links with capsules, in file order."""
        return tuple(dict.fromkeys(self.link_names))

    def capsules_of(self, link: str) -> np.ndarray:
        """(k,) int indices of ``link``'s capsules (empty for a link without collision geometry)."""
        return np.flatnonzero(np.asarray(self.link_names) == link)

    def __len__(self) -> int:
        return len(self.link_names)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def load_collision_capsules(path: str | Path) -> CollisionCapsules:
    """Load and validate a ``wbdata.robot_collision`` file (absolute, or relative to ``schemas/``).

    Raises:
        SchemaError: naming the file and the bad key (including a link listed twice).
    """
    path = Path(path)
    if not path.is_absolute():
        path = schemas_root() / path
    data = load_contract(CollisionFile, path, kind=COLLISION_KIND)
    seen: set[str] = set()
    names, a, b, r = [], [], [], []
    for i, entry in enumerate(data.links):
        if entry.link in seen:
            raise SchemaError(path, f"links[{i}].link", f"link '{entry.link}' is listed twice")
        seen.add(entry.link)
        for capsule in entry.capsules:
            names.append(entry.link)
            a.append(capsule.point_a_m)
            b.append(capsule.point_b_m)
            r.append(capsule.radius_m)
    check = data.mesh_distance_check
    return CollisionCapsules(
        robot=data.robot,
        link_names=tuple(names),
        point_a_link_m=_readonly(np.array(a, dtype=np.float64)),
        point_b_link_m=_readonly(np.array(b, dtype=np.float64)),
        radius_m=_readonly(np.array(r, dtype=np.float64)),
        max_underestimate_m=check.max_underestimate_m,
        near_m=check.near_m,
        path=str(path),
    )


@lru_cache(maxsize=1)
def g1_collision_capsules() -> CollisionCapsules:
    """The packaged G1 capsules (``schemas/robots/unitree_g1_collision.yaml``; cached, immutable)."""
    return load_collision_capsules(G1_COLLISION)


def capsules_world_m(
    capsules: CollisionCapsules, link_pos_world_m: np.ndarray, link_rot_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World end points of every capsule.

    Args:
        link_pos_world_m: (..., C, 3) position of each capsule's link frame, m.
        link_rot_world: (..., C, 3, 3) rotation of each capsule's link frame (link -> world).

    Returns:
        point_a_world_m, point_b_world_m: (..., C, 3), m.
    """
    pos = np.asarray(link_pos_world_m, dtype=np.float64)
    rot = np.asarray(link_rot_world, dtype=np.float64)
    a = pos + np.einsum("...ij,...j->...i", rot, capsules.point_a_link_m)
    b = pos + np.einsum("...ij,...j->...i", rot, capsules.point_b_link_m)
    return a, b


def _common_perpendicular(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """(P, 3) unit vectors perpendicular to both rows of ``d1`` and ``d2`` where they span a plane, else to the one
    that is not zero, else (1, 0, 0)."""
    n = np.cross(d1, d2)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    d = np.where(np.linalg.norm(d1, axis=1, keepdims=True) > _EPS_M, d1, d2)
    axis = np.where(
        np.abs(d[:, :1]) < 0.9 * np.linalg.norm(d, axis=1, keepdims=True), [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]
    )
    m = np.cross(d, axis)
    m_norm = np.linalg.norm(m, axis=1, keepdims=True)
    fallback = np.where(m_norm > _EPS_M, m / np.maximum(m_norm, _EPS_M), [[1.0, 0.0, 0.0]])
    l1, l2 = np.linalg.norm(d1, axis=1, keepdims=True), np.linalg.norm(d2, axis=1, keepdims=True)
    spans = (norm > 1e-9 * l1 * l2) & (l1 > _EPS_M) & (l2 > _EPS_M)  # a shorter segment is a point
    return np.where(spans & (norm > 0), n / np.where(norm > 0, norm, 1.0), fallback)


def closest_points_segments(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest points of segment pairs [p0, p1] and [q0, q1] (vectorised; Ericson, Real-Time Collision Detection
    5.1.9, with the degenerate cases: a point segment, parallel segments).

    Args:
        p0, p1, q0, q1: (P, 3) end points, m.

    Returns:
        c_p, c_q: (P, 3) the closest point on each segment of each pair, m.
    """
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    p_point = a <= _EPS_M**2
    q_point = e <= _EPS_M**2
    a_safe = np.where(p_point, 1.0, a)
    e_safe = np.where(q_point, 1.0, e)
    denom = a * e - b * b
    # General case: s on the infinite lines (0 when parallel: any s is as good), clamped; then t for that s.
    parallel = denom <= 1e-12 * a * e  # relative: the segments may be micrometres long
    s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / e_safe
    # t outside [0, 1]: clamp it and recompute s for the clamped t.
    t_low, t_high = t < 0.0, t > 1.0
    s = np.where(t_low, np.clip(-c / a_safe, 0.0, 1.0), s)
    s = np.where(t_high, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    # Degenerate segments: a point against a segment (or a point).
    s = np.where(q_point, np.clip(-c / a_safe, 0.0, 1.0), s)
    t = np.where(q_point, 0.0, t)
    t = np.where(p_point & ~q_point, np.clip(f / e_safe, 0.0, 1.0), t)
    s = np.where(p_point, 0.0, s)
    return p0 + s[:, None] * d1, q0 + t[:, None] * d2


def capsule_distances_m(
    a0_w: np.ndarray,
    a1_w: np.ndarray,
    ra: np.ndarray,
    b0_w: np.ndarray,
    b1_w: np.ndarray,
    rb: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distances between capsule pairs (segment [a0, a1] radius ra, against [b0, b1] radius rb).

    Args:
        a0_w, a1_w, b0_w, b1_w: (P, 3) segment end points in one frame (world), m.
        ra, rb: (P,) or scalar radii, m.

    Returns:
        distance_m: (P,) |c_b - c_a| - ra - rb for the segments' closest points c_a, c_b; negative = overlap depth.
        witness_a_w, witness_b_w: (P, 3) the points of each capsule's surface on the line c_a -> c_b
            (c_a + ra n, c_b - rb n with n the unit c_a -> c_b; when the segments meet, n is a common
            perpendicular of the two segments). ``witness_b - witness_a = distance_m * n``; d distance / d(witness_b - witness_a) = n.
    """
    a0, a1, b0, b1 = (np.atleast_2d(np.asarray(x, dtype=np.float64)) for x in (a0_w, a1_w, b0_w, b1_w))
    n_pairs = max(len(a0), len(b0))
    a0, a1, b0, b1 = (np.broadcast_to(x, (n_pairs, 3)) for x in (a0, a1, b0, b1))
    ra = np.broadcast_to(np.asarray(ra, dtype=np.float64), (n_pairs,))
    rb = np.broadcast_to(np.asarray(rb, dtype=np.float64), (n_pairs,))
    ca, cb = closest_points_segments(a0, a1, b0, b1)
    delta = cb - ca
    length = np.linalg.norm(delta, axis=1)
    touching = length <= _EPS_M
    n = np.where(
        touching[:, None], _common_perpendicular(a1 - a0, b1 - b0), delta / np.maximum(length, _EPS_M)[:, None]
    )
    return length - ra - rb, ca + ra[:, None] * n, cb - rb[:, None] * n


@dataclass(frozen=True)
class CollisionHull:
    """One official collision mesh's embedded convex hull.

    Attributes:
        body: the rigid body's link (links on fixed joints fused into their parent, as MuJoCo fuses them).
        link: the description link whose mesh it is (``body`` itself, or a link fused into it).
        mesh_file: the official mesh file; mesh_sha256: its sha256.
        vertices_link_m: (V, 3) vertices in the BODY link's frame, m (read-only; their convex hull is the shape).
        margin_m: how far the hull reaches outside the official mesh's convex hull at most, m (it encloses it: a
            distance between embedded hulls is never larger than between the official ones, at most the two
            margins smaller).
    """

    body: str
    link: str
    mesh_file: str
    mesh_sha256: str
    vertices_link_m: np.ndarray
    margin_m: float


@dataclass(frozen=True)
class CollisionHulls:
    """The embedded convex hulls of a robot (one per official collision mesh; a body may have several).

    Attributes:
        robot: the robot model name; hulls: in file order (grouped by body); path: the file loaded.
        check: the measured agreement with the official meshes (tests/robot/test_collision_geometry.py): over
            ``check_samples`` seeded random poses (``check_seed``), for body pairs whose official-mesh distance is
            below ``check_near_m``, the embedded distance is never larger and at most ``check_tolerance_m``
            smaller (``check_median_m``, ``check_p95_m``, ``check_max_m`` as measured), m.
    """

    robot: str
    hulls: tuple[CollisionHull, ...]
    path: str
    check: dict[str, float]

    @property
    def bodies(self) -> tuple[str, ...]:
        """The bodies with hulls, in file order."""
        return tuple(dict.fromkeys(h.body for h in self.hulls))

    def hulls_of(self, body: str) -> tuple[CollisionHull, ...]:
        """The hulls of ``body`` (empty for a body without collision meshes)."""
        return tuple(h for h in self.hulls if h.body == body)

    @property
    def max_margin_m(self) -> float:
        return max(h.margin_m for h in self.hulls)

    def __len__(self) -> int:
        return len(self.hulls)


def load_collision_hulls(path: str | Path) -> CollisionHulls:
    """Load and validate a ``wbdata.robot_collision_hulls`` file (npz of plain arrays, read with
    ``allow_pickle=False``; absolute, or relative to ``schemas/``).

    Raises:
        SchemaError: naming the file and the bad array.
    """
    path = Path(path)
    if not path.is_absolute():
        path = schemas_root() / path
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError) as err:
        raise SchemaError(path, "", f"not a readable npz of plain arrays: {err}") from err
    for key, shape in _HULL_ARRAYS.items():
        if key not in arrays:
            raise SchemaError(path, key, "missing")
        if arrays[key].ndim != len(shape):
            raise SchemaError(path, key, f"expected {len(shape)} dimensions, got shape {arrays[key].shape}")
    if str(arrays["kind"]) != HULLS_KIND or int(arrays["version"]) != HULLS_VERSION:
        raise SchemaError(path, "kind", f"expected {HULLS_KIND} version {HULLS_VERSION}")
    count = len(arrays["body"])
    offsets, vertices = arrays["vertex_offset"], np.asarray(arrays["vertices_link_m"], dtype=np.float64)
    for key, shape in _HULL_ARRAYS.items():
        if shape == ("H",) and len(arrays[key]) != count:
            raise SchemaError(path, key, f"expected {count} entries (one per hull), got {len(arrays[key])}")
    if (
        len(offsets) != count + 1
        or offsets[0] != 0
        or offsets[-1] != len(vertices)
        or np.any(np.diff(offsets) < 4)
        or vertices.shape[1:] != (3,)
        or not np.all(np.isfinite(vertices))
    ):
        raise SchemaError(path, "vertex_offset", "offsets must run from 0 to the vertex count, >= 4 vertices each")
    margins = np.asarray(arrays["excess_m"], dtype=np.float64)
    if np.any(~np.isfinite(margins) | (margins < 0)):
        raise SchemaError(path, "excess_m", "expected finite, non-negative margins")
    hulls = tuple(
        CollisionHull(
            body=str(arrays["body"][i]),
            link=str(arrays["link"][i]),
            mesh_file=str(arrays["mesh_file"][i]),
            mesh_sha256=str(arrays["mesh_sha256"][i]),
            vertices_link_m=_readonly(vertices[offsets[i] : offsets[i + 1]].copy()),
            margin_m=float(margins[i]),
        )
        for i in range(count)
    )
    check = {k: float(arrays[k]) for k in _HULL_ARRAYS if k.startswith("check_")}
    return CollisionHulls(robot=str(arrays["robot"]), hulls=hulls, path=str(path), check=check)


@lru_cache(maxsize=1)
def g1_collision_hulls() -> CollisionHulls:
    """The packaged G1 hulls (``schemas/robots/unitree_g1_collision_hulls.npz``; cached, immutable)."""
    return load_collision_hulls(G1_COLLISION_HULLS)


def coal_convex(hull_vertices_link_m: np.ndarray):
    """A coal convex shape (``coal.ConvexBase``) of the points' convex hull (qhull via coal, "Qt"), for placo/coal
    distance queries (a real hull: not ``buildConvexRepresentation``, whose support hill-climbs a non-convex mesh).

    Args:
        hull_vertices_link_m: (V, 3) points (a :class:`CollisionHull`'s vertices), m.
    """
    import coal  # imported on use: only the IK needs it

    points = coal.StdVec_Vec3s()
    points.extend(list(np.asarray(hull_vertices_link_m, dtype=np.float64)))
    return coal.Convex.convexHull(points, False, "Qt")


def body_collision_shapes(description, hulls: CollisionHulls, bodies) -> dict[str, list[tuple[object, np.ndarray]]]:
    """The exact collision shapes of each of ``bodies`` for coal: its embedded hulls and the description's primitive
    shapes of that link (shoulder cylinders, foot spheres, boxes), each as (coal shape, (4, 4) pose in the body
    link's frame, m). Meshes of the description are left out: the hulls stand for them.

    Args:
        description: the robot description (a ``wbdata.robot.description.RobotDescription``).
        bodies: body link names (as in :attr:`CollisionHulls.bodies`).
    """
    import coal

    from wbdata.rotations import quat_wxyz_to_matrix

    shapes: dict[str, list[tuple[object, np.ndarray]]] = {}
    for body in bodies:
        entries = [(coal_convex(h.vertices_link_m), np.eye(4)) for h in hulls.hulls_of(body)]
        for geom in description.link(body).collisions:
            if geom.type == "mesh":
                continue
            if geom.type == "sphere":
                shape = coal.Sphere(float(geom.radius_m))
            elif geom.type == "cylinder":
                shape = coal.Cylinder(float(geom.radius_m), float(geom.length_m))
            else:
                shape = coal.Box(*(float(s) for s in geom.size_m))
            pose = np.eye(4)
            pose[:3, :3] = quat_wxyz_to_matrix(np.asarray(geom.origin.quat_wxyz()))
            pose[:3, 3] = geom.origin.xyz_m
            entries.append((shape, pose))
        shapes[body] = entries
    return shapes
