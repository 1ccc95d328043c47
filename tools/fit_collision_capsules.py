#!/usr/bin/env python
"""Generator of ``schemas/robots/unitree_g1_collision.yaml``: capsules enclosing the G1's official collision shapes.

Run by hand (never at run time) when the official meshes or the description change::

    python tools/fit_collision_capsules.py [--official-dir DIR] [--out schemas/robots/unitree_g1_collision.yaml]
                                           [--check]

DIR defaults to ``$WBDATA_SHARED/robots/unitree_g1`` or ``<repo>/../shared/robots/unitree_g1`` (holding meshes/).
``--check`` writes nothing and exits 1 when the generated text differs from the file on disk. Deterministic: no
random numbers, fixed starts and iteration counts.

Per rigid body with collision geometry in the description (the links on fixed joints fused into their parent's, as
MuJoCo fuses them: head_link and logo_link into torso_link, pelvis_contour_link into pelvis; capsules in the body
link's frame):
- a mesh is replaced by its convex hull (what MuJoCo and coal collide); a cylinder by its two rim circles (as
  circumscribed polygons); spheres are kept as zero-length capsules (the foot contact spheres, unchanged).
- K = 1, 2, 3 capsules are fitted, minimising the capsules' summed volume subject to enclosing the shape: one
  capsule encloses the hull when it encloses the hull's vertices (both are convex); several capsules must cover
  the hull's surface, sampled every ``SURFACE_SPACING_M``, and are widened by ``COVER_MARGIN_M`` (more than the
  sagitta of the sampling at the smallest radius) so the gaps between samples are covered too. A link takes the
  smallest K whose next K saves less than ``MIN_SAVING`` of the volume (or a fixed K from ``CAPSULES_PER_LINK``);
  several are tried only where one capsule is more than ``POOR_RATIO`` times the shape's volume.
- measured and written with the fit: the hull volume, the capsules' union volume (grid of ``VOLUME_GRID_M``),
  their ratio, and the max excess: the largest distance from a point of the union's surface to the hull, m.
The file's ``mesh_distance_check`` (agreement with the official meshes over random poses) is measured by
tests/robot/test_collision_geometry.py; the tool keeps the values of the existing file (the test checks them).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from wbdata.robot.collision_geometry import COLLISION_KIND  # noqa: E402
from wbdata.robot.description import g1  # noqa: E402

OUT = REPO / "schemas" / "robots" / "unitree_g1_collision.yaml"
#: Surface sampling of a hull for multi-capsule fits, m: coarse for the fit, fine for the final radii (each capsule
#: grown to cover the fine samples nearest to it), and the radius margin covering the gaps between fine samples.
FIT_SPACING_M = 0.006
SURFACE_SPACING_M = 0.002
COVER_MARGIN_M = 5e-4
#: Several capsules are tried only for links whose single capsule is this much larger than the hull, and a further
#: capsule is taken only when it cuts the summed volume by at least MIN_SAVING.
POOR_RATIO = 1.8
MIN_SAVING = 0.2
MAX_CAPSULES = 3
#: Assign / refit rounds of a multi-capsule fit.
LLOYD_ROUNDS = 3
#: Links whose capsule count is fixed rather than chosen by MIN_SAVING (none: every link is chosen by the rule).
CAPSULES_PER_LINK: dict[str, int] = {}
#: The single-capsule fit's working subset (points), its growth per round (farthest points) and its rounds.
ACTIVE_START = 300
ACTIVE_GROWTH = 64
ACTIVE_ROUNDS = 3
#: Grid spacing of the union-volume estimate, m.
VOLUME_GRID_M = 0.002
#: Sides of the polygon standing for a cylinder's rim circle (circumscribed, so it encloses the circle).
CYLINDER_SIDES = 64
#: Default measured agreement with the official meshes (replaced by the existing file's values when present).
DEFAULT_CHECK = {"max_underestimate_m": 0.0, "near_m": 0.05, "samples": 2000, "seed": 0}


def default_official_dir() -> Path:
    shared = Path(os.environ.get("WBDATA_SHARED") or REPO.parent / "shared")
    return shared / "robots" / "unitree_g1"


def read_stl(path: Path) -> np.ndarray:
    """(F, 3, 3) triangles of a binary STL file, m."""
    data = path.read_bytes()
    count = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
    if len(data) != 84 + 50 * count:
        raise SystemExit(f"{path}: not a binary STL ({len(data)} bytes for {count} triangles)")
    records = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), offset=84)
    return records["v"].astype(np.float64)


def rotation_matrix(rpy) -> np.ndarray:
    from wbdata.rotations import rpy_to_matrix

    return rpy_to_matrix(np.asarray(rpy, dtype=np.float64))


@dataclass
class Shape:
    """The official collision shape of one rigid body, in its link's frame: convex parts or spheres."""

    hulls: list[ConvexHull]  # one per mesh (its convex hull) or cylinder; empty for spheres only
    spheres: list[tuple[np.ndarray, float]]
    volume_m3: float  # the parts' summed volume
    sources: list[dict]


def rigid_bodies(description) -> dict[str, list[str]]:
    """Body link -> the links with collision geometry fused into it by fixed joints (itself first), tree order."""
    parent_joint = {j.child: j for j in description.joints}
    out: dict[str, list[str]] = {}
    for link in description.links:
        if not link.collisions:
            continue
        body = link.name
        while body in parent_joint and parent_joint[body].type == "fixed":
            body = parent_joint[body].parent
        out.setdefault(body, []).append(link.name)
    return out


def _link_in_body(description, body: str, link: str) -> tuple[np.ndarray, np.ndarray]:
    """(rotation, translation) of ``link``'s frame in ``body``'s frame (a chain of fixed joints)."""
    rot, pos = np.eye(3), np.zeros(3)
    for joint in description.joint_path(body, link):
        r, p = rotation_matrix(joint.origin.rpy_rad), np.asarray(joint.origin.xyz_m)
        rot, pos = rot @ r, rot @ p + pos
    return rot, pos


def body_shape(description, body: str, members: list[str], mesh_dir: Path) -> Shape:
    hulls, spheres, sources = [], [], []
    volume = 0.0
    for member in members:
        body_rot, body_pos = _link_in_body(description, body, member)
        for geom in description.link(member).collisions:
            rot = body_rot @ rotation_matrix(geom.origin.rpy_rad)
            pos = body_rot @ np.asarray(geom.origin.xyz_m) + body_pos
            if geom.type == "mesh":
                path = mesh_dir / geom.mesh_file
                digest = hashlib.sha256(path.read_bytes()).hexdigest()
                sources.append({"link": member, "type": "mesh", "file": geom.mesh_file, "sha256": digest})
                hulls.append(ConvexHull(read_stl(path).reshape(-1, 3) @ rot.T + pos))
            elif geom.type == "cylinder":
                sources.append({"link": member, "type": "cylinder"})
                angle = np.arange(CYLINDER_SIDES) * 2 * np.pi / CYLINDER_SIDES
                rim = geom.radius_m / np.cos(np.pi / CYLINDER_SIDES)
                circle = np.stack([rim * np.cos(angle), rim * np.sin(angle), np.zeros_like(angle)], axis=1)
                rims = np.concatenate([circle + [0.0, 0.0, z] for z in (-geom.length_m / 2, geom.length_m / 2)])
                hulls.append(ConvexHull(rims @ rot.T + pos))
            elif geom.type == "sphere":
                sources.append({"link": member, "type": "sphere"})
                spheres.append((pos, float(geom.radius_m)))
                volume += 4 / 3 * np.pi * geom.radius_m**3
            else:
                raise SystemExit(f"collision geometry of type {geom.type} is not supported by the fit")
    if hulls and spheres:
        raise SystemExit(f"{body}: a body mixing spheres with other shapes is not supported by the fit")
    return Shape(hulls, spheres, volume + sum(float(h.volume) for h in hulls), sources)


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance of each point to segment [a, b], m."""
    d = b - a
    length2 = float(d @ d)
    s = np.zeros(len(points)) if length2 < 1e-18 else np.clip((points - a) @ d / length2, 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * d), axis=1)


def capsule_volume(radius: float, length: float) -> float:
    return float(np.pi * radius**2 * length + 4 / 3 * np.pi * radius**3)


def fit_one(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The minimum-volume capsule (a, b, radius) enclosing ``points``: Nelder-Mead from fixed PCA starts on a
    working subset of the points, grown by the farthest points of the last fit (an active set); the radius is then
    the exact max over all points."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    axis = vt[0]
    proj = (points - centre) @ axis
    lo, hi = float(proj.min()), float(proj.max())
    work = points[:: max(1, len(points) // ACTIVE_START)]

    def volume(x: np.ndarray) -> float:
        a, b = x[:3], x[3:]
        r = float(segment_distances(work, a, b).max())
        return capsule_volume(r, float(np.linalg.norm(b - a)))

    options = {"xatol": 1e-6, "fatol": 1e-12, "maxiter": 2000, "adaptive": True}
    starts = [np.concatenate([centre + axis * lo * (1 - k), centre + axis * hi * (1 - k)]) for k in (0.2, 0.6)]
    for _ in range(ACTIVE_ROUNDS):
        best = None
        for x0 in starts:
            result = minimize(volume, x0, method="Nelder-Mead", options=options)
            if best is None or result.fun < best.fun - 1e-15:
                best = result
        assert best is not None
        starts = [best.x]  # the next round restarts from the best (Nelder-Mead stalls on the max() kinks)
        far = np.argsort(-segment_distances(points, best.x[:3], best.x[3:]), kind="stable")[:ACTIVE_GROWTH]
        work = np.unique(np.concatenate([work, points[far]]), axis=0)
    a, b = best.x[:3].copy(), best.x[3:].copy()
    return a, b, float(segment_distances(points, a, b).max())


def surface_samples(hull: ConvexHull, spacing: float) -> np.ndarray:
    """(N, 3) points on the hull's surface, no two neighbours farther apart than about ``spacing``; vertices too."""
    out = [hull.points[hull.vertices]]
    for tri in hull.points[hull.simplices]:
        n = int(np.ceil(max(np.linalg.norm(tri[1] - tri[0]), np.linalg.norm(tri[2] - tri[0])) / spacing))
        if n < 1:
            continue
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u, v = i[keep] / n, j[keep] / n
        out.append(tri[0] + u[:, None] * (tri[1] - tri[0]) + v[:, None] * (tri[2] - tri[0]))
    return np.unique(np.round(np.concatenate(out), 12), axis=0)


def fit_many(points: np.ndarray, k: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """k capsules covering ``points``: equal slabs across the first or the second principal axis (the better), then
    assign-to-best-capsule / refit rounds."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    best, best_volume = None, np.inf
    for axis in vt[:2]:
        proj = (points - centre) @ axis
        edges = np.quantile(proj, np.linspace(0, 1, k + 1))
        labels = np.clip(np.searchsorted(edges, proj, side="right") - 1, 0, k - 1)
        for _ in range(LLOYD_ROUNDS):
            capsules = [fit_one(hull_vertices(points[labels == j])) for j in range(k) if np.any(labels == j)]
            volume = sum(capsule_volume(r, float(np.linalg.norm(b - a))) for a, b, r in capsules)
            if volume < best_volume - 1e-12:
                best, best_volume = capsules, volume
            # Each point goes to the capsule it pushes out least (distance beyond that capsule's surface).
            excess = np.stack([segment_distances(points, a, b) - r for a, b, r in capsules], axis=1)
            new_labels = np.argmin(excess, axis=1)
            if np.array_equal(new_labels, labels):
                break
            labels = new_labels
    assert best is not None
    return best


def hull_vertices(points: np.ndarray) -> np.ndarray:
    """The vertices of the points' convex hull (a capsule encloses the points iff it encloses these)."""
    return points[ConvexHull(points).vertices] if len(points) > 4 else points


def union_volume(capsules) -> float:
    """Volume of the union of the capsules (grid count over their bounding box), m^3."""
    lo = np.min([np.minimum(a, b) - r for a, b, r in capsules], axis=0)
    hi = np.max([np.maximum(a, b) + r for a, b, r in capsules], axis=0)
    axes = [np.arange(lo[i] + VOLUME_GRID_M / 2, hi[i], VOLUME_GRID_M) for i in range(3)]
    count = 0
    for x in axes[0]:
        y, z = np.meshgrid(axes[1], axes[2], indexing="ij")
        pts = np.stack([np.full(y.size, x), y.ravel(), z.ravel()], axis=1)
        inside = np.zeros(len(pts), dtype=bool)
        for a, b, r in capsules:
            inside |= segment_distances(pts, a, b) <= r
        count += int(inside.sum())
    return count * VOLUME_GRID_M**3


def capsule_surface_samples(a: np.ndarray, b: np.ndarray, r: float, count: int = 40) -> np.ndarray:
    """(N, 3) points on a capsule's surface (two hemispheres and the cylinder between)."""
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    theta, phi = np.meshgrid(np.linspace(0, np.pi / 2, count // 2), np.linspace(0, 2 * np.pi, count, endpoint=False))
    ring = np.cos(phi)[..., None] * x + np.sin(phi)[..., None] * y
    caps = [
        a + r * (np.sin(theta)[..., None] * ring - np.cos(theta)[..., None] * z),
        b + r * (np.sin(theta)[..., None] * ring + np.cos(theta)[..., None] * z),
    ]
    s = np.linspace(0, 1, max(2, int(np.ceil(length / (2 * np.pi * r / count)))))
    body = a + s[:, None, None] * d + r * ring[None, :, 0]
    return np.concatenate([c.reshape(-1, 3) for c in caps] + [body.reshape(-1, 3)])


def distance_to_hull(points: np.ndarray, hull: ConvexHull) -> np.ndarray:
    """(N,) distance of each point to the convex hull (0 inside), m: to the nearest hull triangle when outside."""
    eq = hull.equations
    outside = (points @ eq[:, :3].T + eq[:, 3]).max(axis=1) > 0
    out = np.zeros(len(points))
    tris = hull.points[hull.simplices]
    for i in np.flatnonzero(outside):
        out[i] = np.min(point_triangle_distances(points[i], tris))
    return out


def point_triangle_distances(p: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(F,) distance of point p to each triangle (F, 3, 3): the plane when the projection is inside, else edges."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    n = np.cross(b - a, c - a)
    n_norm = np.linalg.norm(n, axis=1)
    n_unit = n / np.maximum(n_norm, 1e-30)[:, None]
    h = np.einsum("ij,ij->i", p - a, n_unit)
    proj = p - h[:, None] * n_unit
    inside = np.ones(len(tris), dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(v - u, proj - u), n) >= 0
    edge = np.full(len(tris), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        d = v - u
        s = np.clip(np.einsum("ij,ij->i", p - u, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-30), 0, 1)
        edge = np.minimum(edge, np.linalg.norm(p - (u + s[:, None] * d), axis=1))
    return np.where(inside & (n_norm > 1e-30), np.abs(h), edge)


def max_excess(capsules, hulls: list[ConvexHull]) -> float:
    """Largest distance from a point of the capsules' union surface to the nearest hull, m."""
    samples = []
    for i, (a, b, r) in enumerate(capsules):
        pts = capsule_surface_samples(a, b, r)
        others = [c for j, c in enumerate(capsules) if j != i]
        keep = np.ones(len(pts), dtype=bool)
        for oa, ob, orad in others:
            keep &= segment_distances(pts, oa, ob) > orad
        samples.append(pts[keep])
    points = np.concatenate(samples)
    return float(np.min([distance_to_hull(points, hull) for hull in hulls], axis=0).max())


def cover(capsules, points: np.ndarray):
    """The capsules with each radius grown to cover the points that lie least outside it."""
    excess = np.stack([segment_distances(points, a, b) - r for a, b, r in capsules], axis=1)
    owner = np.argmin(excess, axis=1)
    out = []
    for j, (a, b, r) in enumerate(capsules):
        mine = excess[owner == j, j]
        out.append((a, b, r + max(0.0, float(mine.max())) if mine.size else r))
    return out


def check_cover(capsules, points: np.ndarray) -> float:
    """Largest distance of a point outside the capsules' union, m (0 when all are covered)."""
    gap = np.min(np.stack([segment_distances(points, a, b) - r for a, b, r in capsules], axis=1), axis=1)
    return float(max(0.0, gap.max()))


def all_vertices(shape: Shape) -> np.ndarray:
    return np.concatenate([h.points[h.vertices] for h in shape.hulls])


def all_surface_samples(shape: Shape, spacing: float) -> np.ndarray:
    return np.concatenate([surface_samples(h, spacing) for h in shape.hulls])


def fit_body(name: str, shape: Shape, max_capsules: int = MAX_CAPSULES):
    """(capsules, report line fields) for one rigid body."""
    if not shape.hulls:
        capsules = [(c.copy(), c.copy(), r) for c, r in shape.spheres]
        return capsules, {"k": len(capsules), "volume": shape.volume_m3, "ratio": 1.0, "excess": 0.0}
    candidates = {1: [fit_one(all_vertices(shape))]}
    a, b, r = candidates[1][0]
    single_ratio = capsule_volume(r, float(np.linalg.norm(b - a))) / shape.volume_m3
    k = CAPSULES_PER_LINK.get(name)
    if single_ratio > POOR_RATIO or (k or 1) > 1:
        coarse = all_surface_samples(shape, FIT_SPACING_M)
        fine = all_surface_samples(shape, SURFACE_SPACING_M)
        for j in range(2, max_capsules + 1):
            candidates[j] = [(a, b, r + COVER_MARGIN_M) for a, b, r in cover(fit_many(coarse, j), fine)]
    summed = {j: sum(capsule_volume(r, float(np.linalg.norm(b - a))) for a, b, r in c) for j, c in candidates.items()}
    if k is None:
        k = 1
        while k + 1 in summed and summed[k + 1] < (1 - MIN_SAVING) * summed[k]:
            k += 1
    capsules = candidates[k]
    if k > 1:
        gap = check_cover(capsules, all_surface_samples(shape, SURFACE_SPACING_M / 2))
        if gap > 0.0:
            raise SystemExit(f"{name}: the capsules leave a point of the hull {gap:.3g} m outside")
    volume = summed[1] if k == 1 else union_volume(capsules)
    fields = {
        "k": k,
        "volume": volume,
        "ratio": volume / shape.volume_m3,
        "excess": max_excess(capsules, shape.hulls),
        "summed": summed,
    }
    return capsules, fields


def _yaml_float(x: float) -> str:
    """A float as YAML 1.1 reads it back as a float (``3e-06`` would be a string: write ``3.0e-06``)."""
    text = repr(float(x) + 0.0)
    if "e" in text and "." not in text:
        text = text.replace("e", ".0e")
    return text


def _num(x: float) -> str:
    return _yaml_float(float(f"{x:.6g}"))


def _vec(v) -> str:
    # Rounded to 1 um; radii are rounded up and widened by 1 um, more than the end points move (0.87 um).
    return "[" + ", ".join(_yaml_float(round(float(x), 6)) for x in v) + "]"


def generate(official_dir: Path, check_values: dict, max_capsules: int = MAX_CAPSULES) -> str:
    description = g1()
    mesh_dir = official_dir / "meshes"
    lines = [
        "# The G1's embedded collision geometry: capsules enclosing each link's official collision shape (the convex",
        "# hull of its mesh, its cylinder, or its spheres). GENERATED by tools/fit_collision_capsules.py from the",
        "# official meshes (file + sha256 per link); do not edit by hand: fix the tool and re-run it. Loaded by",
        "# wbdata/robot/collision_geometry.py: the cheap conservative bound (the IK avoidance's pair filter); the exact",
        "# embedded geometry is the convex hulls of schemas/robots/unitree_g1_collision_hulls.npz.",
        "#",
        "# Units: metres. links[]: link (the link of a rigid body: links on fixed joints are fused in, as MuJoCo fuses",
        "# them; capsules are in this link's frame), source[] (the official shapes enclosed, per description link),",
        "# fit {hull_volume_m3: the shapes' summed volume; capsule_volume_m3: the capsules' union volume (grid",
        "# estimate); volume_ratio: their ratio; max_excess_m: largest distance from the union's surface to the shape},",
        "# capsules[] {point_a_m, point_b_m: segment end points, radius_m} (a sphere: point_a_m == point_b_m).",
        "# Every hull point is inside the union (the tool checks it), so capsule separation implies mesh separation.",
        "# mesh_distance_check: over `samples` seeded random poses (joints uniform in their limits), for link pairs",
        "# whose official-mesh distance is below near_m, the capsule distance is never larger than the mesh",
        "# distance (+1e-6) and at most max_underestimate_m smaller (measured by tests/robot/test_collision_geometry.py).",
        f"schema: {COLLISION_KIND}",
        "version: 1",
        f"robot: {description.robot}",
        "tool: tools/fit_collision_capsules.py",
        "mesh_distance_check: {"
        + ", ".join(f"{k}: {check_values[k]}" for k in ("max_underestimate_m", "near_m", "samples", "seed"))
        + "}",
        "links:",
    ]
    print(f"{'link':28s} {'K':>2s} {'hull cm3':>9s} {'union cm3':>9s} {'ratio':>6s} {'excess mm':>9s}  summed K=1..3")
    for body, members in rigid_bodies(description).items():
        shape = body_shape(description, body, members, mesh_dir)
        capsules, f = fit_body(body, shape, max_capsules)
        summed = " ".join(f"{v * 1e6:.1f}" for v in f.get("summed", {}).values())
        print(
            f"{body:28s} {f['k']:2d} {shape.volume_m3 * 1e6:9.1f} {f['volume'] * 1e6:9.1f} {f['ratio']:6.2f} "
            f"{f['excess'] * 1e3:9.1f}  {summed}"
        )
        lines.append(f"  - link: {body}")
        lines.append("    source:")
        for source in shape.sources:
            lines.append("      - {" + ", ".join(f"{k}: {v}" for k, v in source.items()) + "}")
        lines.append(
            f"    fit: {{hull_volume_m3: {_num(shape.volume_m3)}, capsule_volume_m3: {_num(f['volume'])}, "
            f"volume_ratio: {_num(f['ratio'])}, max_excess_m: {_num(f['excess'])}}}"
        )
        lines.append("    capsules:")
        for a, b, r in capsules:
            radius = round(np.ceil(r * 1e6) / 1e6 + 1e-6, 6) if shape.hulls else r
            lines.append(f"      - {{point_a_m: {_vec(a)}, point_b_m: {_vec(b)}, radius_m: {_yaml_float(radius)}}}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--official-dir", type=Path, default=default_official_dir())
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--check", action="store_true", help="exit 1 when the generated text differs from --out")
    parser.add_argument("--max-capsules", type=int, default=MAX_CAPSULES, help="most capsules per link (a quick look)")
    args = parser.parse_args(argv)
    check_values = dict(DEFAULT_CHECK)
    if args.out.is_file():
        existing = yaml.safe_load(args.out.read_text(encoding="utf-8")) or {}
        check_values.update(existing.get("mesh_distance_check") or {})
    text = generate(args.official_dir, check_values, args.max_capsules)
    if args.check:
        same = args.out.is_file() and args.out.read_text(encoding="utf-8") == text
        print("up to date" if same else f"{args.out} differs from the generated text")
        return 0 if same else 1
    tmp = args.out.with_suffix(".yaml.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
