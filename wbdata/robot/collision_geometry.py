"""The G1's embedded collision geometry: capsules per link (``schemas/robots/unitree_g1_collision.yaml``) and the
signed distance between capsules.

The capsules are fitted to the official collision geometry by ``tools/fit_collision_capsules.py`` so that each
link's capsules ENCLOSE its official collision shape (the convex hull of its mesh, or its primitive): capsule
separation implies official-geometry separation, so the self-collision check and the IK avoidance run on a fresh
install with no robot files. A sphere is a capsule of zero length. Capsules belong to rigid bodies, named by the
body's link (links on fixed joints are fused into their parent, as MuJoCo fuses them: ``head_link`` and
``logo_link`` into ``torso_link``, ``pelvis_contour_link`` into ``pelvis``), in that link's frame.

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
    spans = norm > 1e-9 * np.linalg.norm(d1, axis=1, keepdims=True) * np.linalg.norm(d2, axis=1, keepdims=True)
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
    parallel = denom <= 1e-12 * np.maximum(a * e, _EPS_M)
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
