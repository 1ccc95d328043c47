#!/usr/bin/env python
"""Generator of ``schemas/robots/unitree_g1_collision_hulls.npz``: small convex hulls enclosing the G1's official
collision meshes.

Run by hand (never at run time) when the official meshes or the description change::

    python tools/fit_collision_hulls.py [--official-dir DIR] [--out schemas/robots/unitree_g1_collision_hulls.npz]
                                        [--check]

DIR defaults to ``$WBDATA_SHARED/robots/unitree_g1`` or ``<repo>/../shared/robots/unitree_g1`` (holding meshes/).
``--check`` writes nothing and exits 1 when the generated arrays differ from the file on disk. Deterministic: no
random numbers (qhull and the greedy choices below have no randomness).

Per collision mesh of every rigid body (bodies as in tools/fit_collision_capsules.py: links on fixed joints fused
into their parent, vertices in the body link's frame; the primitive shapes, shoulder cylinders and foot spheres, are
not hulled: the embedded model keeps them as the description states them):
1. the qhull convex hull of the mesh (what MuJoCo and coal collide);
2. a subset of its vertices, greedy: an initial tetrahedron of extreme vertices, then one at a time the hull vertex
   farthest outside the subset's face planes;
3. enclosure: each face plane of the subset's hull pushed out to the official hull vertex farthest outside it
   (+ ``ROUND_M`` for the float32 rounding of the stored vertices): that polytope contains every official hull
   vertex, hence the official hull.
   The subset grows until this polytope is within ``TARGET_EXCESS_M`` of the official hull (or has ``MAX_SUBSET``
   subset vertices); its vertices are stored. ``excess_m`` = the largest distance from one of them to the official hull: the
   embedded hull lies inside the official hull grown by ``excess_m``, so a pair's embedded distance is never
   larger than the official one and at most the two excesses smaller.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from fit_collision_capsules import (  # noqa: E402
    _link_in_body,
    default_official_dir,
    distance_to_hull,
    read_stl,
    rigid_bodies,
    rotation_matrix,
)

from wbdata.robot.collision_geometry import HULLS_KIND, HULLS_VERSION  # noqa: E402
from wbdata.robot.description import g1  # noqa: E402

OUT = REPO / "schemas" / "robots" / "unitree_g1_collision_hulls.npz"
#: Target of each hull's excess over the official hull, m: the subset grows until its enclosing polytope is within it.
TARGET_EXCESS_M = 0.002
#: The subset's fewest and most vertices, and how many are added between checks.
MIN_SUBSET = 24
MAX_SUBSET = 128
SUBSET_STEP = 8
#: Added to the push-out for the float32 rounding of the stored vertices, m.
ROUND_M = 1e-6
#: The measured agreement with the official meshes (tests/robot/test_collision_geometry.py measures it; the tool
#: keeps the existing file's values): over ``check_samples`` seeded random poses, for body pairs whose official
#: distance is below ``check_near_m``, the embedded distance is never larger and at most ``check_tolerance_m``
#: smaller (median, p95, max as measured); no official overlap is missed.
DEFAULT_CHECK = {
    "check_near_m": 0.05,
    "check_samples": 2000,
    "check_seed": 0,
    "check_tolerance_m": 0.0035,
    "check_median_m": 0.0,
    "check_p95_m": 0.0,
    "check_max_m": 0.0,
}
#: Face planes closer than this (unit normal and offset, rounded) are one plane.
PLANE_DECIMALS = 9


def _initial_tetrahedron(vertices: np.ndarray) -> list[int]:
    """Indices of 4 extreme vertices spanning a volume: farthest from the centroid, farthest from it, farthest from
    their line, farthest from their plane."""
    first = int(np.argmax(np.linalg.norm(vertices - vertices.mean(axis=0), axis=1)))
    second = int(np.argmax(np.linalg.norm(vertices - vertices[first], axis=1)))
    a, b = vertices[first], vertices[second]
    u = (b - a) / np.linalg.norm(b - a)
    w = vertices - a
    third = int(np.argmax(np.linalg.norm(w - np.outer(w @ u, u), axis=1)))
    n = np.cross(u, vertices[third] - a)
    fourth = int(np.argmax(np.abs(w @ (n / np.linalg.norm(n)))))
    return [first, second, third, fourth]


def enclose(vertices: np.ndarray, chosen: list[int]) -> tuple[np.ndarray, float]:
    """(vertices (V, 3) of the chosen subset's face planes pushed out to contain all ``vertices``, the push-out m)."""
    sub = ConvexHull(vertices[chosen])
    planes = np.unique(np.round(sub.equations, PLANE_DECIMALS), axis=0)
    # each plane pushed out to its farthest official vertex (the planes already supporting the hull stay)
    push = np.maximum(0.0, (vertices @ planes[:, :3].T + planes[:, 3]).max(axis=0)) + ROUND_M
    planes[:, 3] -= push
    outer = ConvexHull(HalfspaceIntersection(planes, vertices[chosen].mean(axis=0)).intersections)
    return outer.points[outer.vertices], float(push.max())


def reduce_hull(hull: ConvexHull) -> tuple[np.ndarray, float, int]:
    """(enclosing vertices (V, 3), their excess over the official hull m, subset size) for one official hull: the
    smallest checked subset (every ``SUBSET_STEP`` vertices from ``MIN_SUBSET`` to ``MAX_SUBSET``) whose enclosing
    polytope is within ``TARGET_EXCESS_M`` of the hull, else the largest (see the module docstring)."""
    vertices = hull.points[hull.vertices]
    chosen = _initial_tetrahedron(vertices)
    while True:
        if len(chosen) >= MIN_SUBSET and (len(chosen) - MIN_SUBSET) % SUBSET_STEP == 0:
            outer, _ = enclose(vertices, chosen)
            # the distance to a convex set is convex: its max over the polytope is at a vertex
            excess = float(distance_to_hull(outer, hull).max())
            if excess <= TARGET_EXCESS_M or len(chosen) >= MAX_SUBSET:
                return outer, excess, len(chosen)
        sub = ConvexHull(vertices[chosen])
        violation = (vertices @ sub.equations[:, :3].T + sub.equations[:, 3]).max(axis=1)
        violation[chosen] = -np.inf
        chosen.append(int(np.argmax(violation)))


def body_meshes(description, body: str, members: list[str], mesh_dir: Path):
    """[(member link, mesh file, sha256, official hull in the body frame)] of one rigid body's collision meshes."""
    out = []
    for member in members:
        body_rot, body_pos = _link_in_body(description, body, member)
        for geom in description.link(member).collisions:
            if geom.type != "mesh":
                continue
            rot = body_rot @ rotation_matrix(geom.origin.rpy_rad)
            pos = body_rot @ np.asarray(geom.origin.xyz_m) + body_pos
            path = mesh_dir / geom.mesh_file
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
            out.append((member, geom.mesh_file, digest, ConvexHull(read_stl(path).reshape(-1, 3) @ rot.T + pos)))
    return out


def generate(official_dir: Path, check: dict | None = None, verbose: bool = True) -> dict[str, np.ndarray]:
    """The file's arrays (see wbdata/robot/collision_geometry.py ``load_collision_hulls``); ``check``: the measured
    agreement to write (default: ``DEFAULT_CHECK``)."""
    description = g1()
    mesh_dir = official_dir / "meshes"
    bodies, members_, files, digests, excess, official_counts, offsets = [], [], [], [], [], [], [0]
    chunks = []
    if verbose:
        print(f"{'body':24s} {'mesh':28s} {'official V':>10s} {'subset':>6s} {'stored V':>8s} {'excess mm':>9s}")
    for body, members in rigid_bodies(description).items():
        for member, file, digest, hull in body_meshes(description, body, members, mesh_dir):
            vertices, _, subset = reduce_hull(hull)
            stored = vertices.astype(np.float32)
            ex = float(distance_to_hull(stored.astype(np.float64), hull).max())
            planes = ConvexHull(stored.astype(np.float64)).equations
            if np.max(hull.points[hull.vertices] @ planes[:, :3].T + planes[:, 3]) > 0.0:
                raise SystemExit(f"{body} ({file}): the stored hull does not enclose the official hull")
            bodies.append(body)
            members_.append(member)
            files.append(file)
            digests.append(digest)
            excess.append(ex)
            official_counts.append(len(hull.vertices))
            chunks.append(stored)
            offsets.append(offsets[-1] + len(stored))
            if verbose:
                print(f"{body:24s} {file:28s} {len(hull.vertices):10d} {subset:6d} {len(stored):8d} {ex * 1e3:9.2f}")
    return {
        "kind": np.array(HULLS_KIND),
        "version": np.array(HULLS_VERSION),
        "robot": np.array(description.robot),
        "tool": np.array("tools/fit_collision_hulls.py"),
        "body": np.array(bodies),
        "link": np.array(members_),
        "mesh_file": np.array(files),
        "mesh_sha256": np.array(digests),
        "official_vertex_count": np.array(official_counts, dtype=np.int64),
        "vertex_offset": np.array(offsets, dtype=np.int64),
        "vertices_link_m": np.concatenate(chunks),
        "excess_m": np.array(excess, dtype=np.float64),
        **{k: np.array(v) for k, v in {**DEFAULT_CHECK, **(check or {})}.items()},
    }


def same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def write(arrays: dict[str, np.ndarray], out: Path) -> None:
    """Write the arrays (compressed npz) to a temporary name, then rename it onto ``out``."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    tmp = out.with_suffix(".npz.tmp")
    tmp.write_bytes(buffer.getvalue())
    tmp.replace(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--official-dir", type=Path, default=default_official_dir())
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--check", action="store_true", help="exit 1 when the generated arrays differ from --out")
    args = parser.parse_args(argv)
    check = None
    if args.out.is_file():
        with np.load(args.out, allow_pickle=False) as existing:
            check = {k: existing[k].item() for k in DEFAULT_CHECK if k in existing.files}
    arrays = generate(args.official_dir, check)
    if args.check:
        if not args.out.is_file():
            print(f"{args.out} is missing")
            return 1
        with np.load(args.out, allow_pickle=False) as existing:
            ok = same(arrays, dict(existing))
        print("up to date" if ok else f"{args.out} differs from the generated arrays")
        return 0 if ok else 1
    write(arrays, args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
