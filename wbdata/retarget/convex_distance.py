"""Distances between the robot's convex collision shapes, compiled: GJK and EPA on the shapes the IK's avoidance holds.

The shapes are the objects of the placo robot's (pinocchio) collision model that ``wbdata.retarget.avoidance``
builds (the embedded convex hulls, the description's spheres, cylinders and boxes), read back into arrays. The
distance of two of them is the GJK algorithm's (Gilbert, Johnson and Keerthi; the closest point of a simplex to
the origin as in Ericson, "Real-Time Collision Detection", 5.1): their exact separation, to a relative 1e-7 (coal's
default 1e-6), with the two nearest points; a polytope's support point climbs its hull's edges. Where two shapes
overlap, the expanding polytope algorithm (EPA) from GJK's last tetrahedron gives the penetration depth and the
deepest points, as coal does; where it does not settle, the IK takes placo's step. A sphere is its centre inflated
by its radius. The tests hold every figure to coal's (2e-6 m).

Why by hand: coal computes the same distances, but from Python each costs ~6.5 us through pinocchio (with reading
the result back), and the IK asks ~10-15 a step; here they run inside the compiled step (``wbdata.retarget.qp_step``),
~2.6 us each for near pairs, a search warm started from the pair's last one, and far fewer for the pairs an early
stop or a carried bound settles (``benchmarks/convex_distance.py``).

Units: metres; poses are world frame (rotation matrices, positions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

#: Shape kinds.
POLYTOPE, SPHERE, CYLINDER, BOX = 0, 1, 2, 3

#: GJK stops when the gap between the distance and its lower bound is below this fraction of it.
_RELATIVE_TOLERANCE = 1e-7
_MAX_ITERATIONS = 128


@dataclass(frozen=True)
class ConvexShapes:
    """Convex shapes fixed on the joints of a kinematic tree (``wbdata.retarget.qp_step.KinematicTree``).

    Attributes:
        kind: (S,) POLYTOPE, SPHERE, CYLINDER or BOX.
        joint: (S,) the pinocchio id of the joint each is attached to.
        rotation, translation_m: (S, 3, 3), (S, 3) its pose in the joint's frame.
        size_m: (S, 3) sphere (radius, 0, 0), cylinder along z (radius, half length, 0), box (half extents).
        vertex_offset: (S + 1,) a polytope's vertices are ``vertices_m[vertex_offset[s]:vertex_offset[s + 1]]``.
        vertices_m: (V, 3) the polytopes' vertices in their shapes' frames (their hulls' vertices).
        neighbor_offset, neighbors: the vertices joined to vertex v by a hull edge are
            ``neighbors[neighbor_offset[v]:neighbor_offset[v + 1]]`` (indices into ``vertices_m``).
        bound_center_m, bound_radius_m: (S, 3), (S,) a sphere enclosing each shape, in its frame.
        names: (S,) the collision objects' names.
    """

    kind: np.ndarray
    joint: np.ndarray
    rotation: np.ndarray
    translation_m: np.ndarray
    size_m: np.ndarray
    vertex_offset: np.ndarray
    vertices_m: np.ndarray
    neighbor_offset: np.ndarray
    neighbors: np.ndarray
    bound_center_m: np.ndarray
    bound_radius_m: np.ndarray
    names: tuple[str, ...]

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays, in the order the compiled functions take them: (kind, joint, rotation, translation_m, size_m,
        vertex_offset, neighbor_offset, neighbors, vertices_m, bound_center_m, bound_radius_m)."""
        return (
            self.kind,
            self.joint,
            self.rotation,
            self.translation_m,
            self.size_m,
            self.vertex_offset,
            self.neighbor_offset,
            self.neighbors,
            self.vertices_m,
            self.bound_center_m,
            self.bound_radius_m,
        )

    @classmethod
    def of_geometry_model(cls, geometry_model: pin.GeometryModel) -> ConvexShapes:
        """The objects of a pinocchio geometry model (coal ConvexBase, Sphere, Cylinder, Box geometries).

        Raises:
            ValueError: an object of another geometry type (names it).
        """
        import coal  # (pinocchio's geometry library: its shapes are read here)

        kinds, sizes, vertices, offsets, centers, radii = [], [], [], [0], [], []
        adjacency: list[list[int]] = []
        for g in geometry_model.geometryObjects:
            shape = g.geometry
            size = np.zeros(3)
            points = np.zeros((0, 3))
            center = np.zeros(3)
            if isinstance(shape, coal.ConvexBase):
                kind = POLYTOPE
                points, edges = _hull_graph(np.asarray(shape.points(), dtype=np.float64).reshape(-1, 3))
                adjacency.extend([offsets[-1] + n for n in edges[v]] for v in range(len(points)))
                center = 0.5 * (points.min(axis=0) + points.max(axis=0))
                radius = float(np.linalg.norm(points - center, axis=1).max())
            elif isinstance(shape, coal.Sphere):
                kind, size[0] = SPHERE, shape.radius
                radius = float(shape.radius)
            elif isinstance(shape, coal.Cylinder):
                kind, size[:2] = CYLINDER, (shape.radius, shape.halfLength)
                radius = float(np.hypot(shape.radius, shape.halfLength))
            elif isinstance(shape, coal.Box):
                kind, size[:] = BOX, shape.halfSide
                radius = float(np.linalg.norm(size))
            else:
                raise ValueError(f"ConvexShapes: collision object '{g.name}' is a {type(shape).__name__}")
            centers.append(center)
            radii.append(radius)
            kinds.append(kind)
            sizes.append(size)
            vertices.append(points)
            offsets.append(offsets[-1] + len(points))
        objects = geometry_model.geometryObjects
        return cls(
            kind=np.array(kinds, dtype=np.int64),
            joint=np.array([g.parentJoint for g in objects], dtype=np.int64),
            rotation=np.array([g.placement.rotation for g in objects]).reshape(-1, 3, 3),
            translation_m=np.array([g.placement.translation for g in objects]).reshape(-1, 3),
            size_m=np.array(sizes).reshape(-1, 3),
            vertex_offset=np.array(offsets, dtype=np.int64),
            vertices_m=np.concatenate(vertices).reshape(-1, 3) if vertices else np.zeros((0, 3)),
            neighbor_offset=np.cumsum([0] + [len(n) for n in adjacency]).astype(np.int64),
            neighbors=np.array([n for vertex in adjacency for n in vertex], dtype=np.int64),
            bound_center_m=np.array(centers).reshape(-1, 3),
            bound_radius_m=np.array(radii),
            names=tuple(g.name for g in objects),
        )


def _hull_graph(points: np.ndarray) -> tuple[np.ndarray, list[list[int]]]:
    """The vertices of the points' convex hull (V, 3) and each one's neighbours along the hull's edges: the graph
    the support search climbs (on a convex polytope a vertex no neighbour beats along a direction is the farthest)."""
    hull = ConvexHull(points)
    index = {int(v): k for k, v in enumerate(hull.vertices)}
    edges: list[set[int]] = [set() for _ in hull.vertices]
    for triangle in hull.simplices:
        a, b, c = (index[int(v)] for v in triangle)
        edges[a] |= {b, c}
        edges[b] |= {a, c}
        edges[c] |= {a, b}
    return points[hull.vertices], [sorted(e) for e in edges]


@numba.njit(cache=True)
def shape_poses(joint_rotation, joint_origin, shapes):
    """(S, 3, 3), (S, 3) the world poses of ``shapes`` (:meth:`ConvexShapes.arrays`) from their joints'
    (``joint_rotation`` (nj, 3, 3), ``joint_origin`` (nj, 3))."""
    joint, rotation, translation = shapes[1], shapes[2], shapes[3]
    count = joint.shape[0]
    world_rotation = np.empty((count, 3, 3))
    world_origin = np.empty((count, 3))
    for s in range(count):
        j = joint[s]
        for r in range(3):
            acc = joint_origin[j, r]
            for c in range(3):
                acc += joint_rotation[j, r, c] * translation[s, c]
                value = 0.0
                for i in range(3):
                    value += joint_rotation[j, r, i] * rotation[s, i, c]
                world_rotation[s, r, c] = value
            world_origin[s, r] = acc
    return world_rotation, world_origin


@numba.njit(cache=True, inline="always")
def _support(s, shapes, rotation, origin, dx, dy, dz, hint, out):
    """``out`` = the point of shape ``s``'s core (a sphere's centre) farthest along the world direction d; a
    polytope's vertex is found by climbing the hull's edges from vertex ``hint``, and returned (else -1).
    ``shapes``: :meth:`ConvexShapes.arrays`; ``rotation``, ``origin``: the shapes' world poses."""
    kind, size, neighbor_offset, neighbors, vertices = shapes[0], shapes[4], shapes[6], shapes[7], shapes[8]
    # the direction in the shape's frame: R^T d
    lx = rotation[s, 0, 0] * dx + rotation[s, 1, 0] * dy + rotation[s, 2, 0] * dz
    ly = rotation[s, 0, 1] * dx + rotation[s, 1, 1] * dy + rotation[s, 2, 1] * dz
    lz = rotation[s, 0, 2] * dx + rotation[s, 1, 2] * dy + rotation[s, 2, 2] * dz
    px = py = pz = 0.0
    k = kind[s]
    best_vertex = -1
    if k == POLYTOPE:
        best_vertex = hint
        best = vertices[hint, 0] * lx + vertices[hint, 1] * ly + vertices[hint, 2] * lz
        moved = True
        while moved:
            moved = False
            for e in range(neighbor_offset[best_vertex], neighbor_offset[best_vertex + 1]):
                v = neighbors[e]
                value = vertices[v, 0] * lx + vertices[v, 1] * ly + vertices[v, 2] * lz
                if value > best:
                    best, best_vertex, moved = value, v, True
        px, py, pz = vertices[best_vertex, 0], vertices[best_vertex, 1], vertices[best_vertex, 2]
    elif k == CYLINDER:
        radial = np.sqrt(lx * lx + ly * ly)
        if radial > 0.0:
            px, py = size[s, 0] * lx / radial, size[s, 0] * ly / radial
        pz = size[s, 1] if lz >= 0.0 else -size[s, 1]
    elif k == BOX:
        px = size[s, 0] if lx >= 0.0 else -size[s, 0]
        py = size[s, 1] if ly >= 0.0 else -size[s, 1]
        pz = size[s, 2] if lz >= 0.0 else -size[s, 2]
    for r in range(3):
        out[r] = origin[s, r] + rotation[s, r, 0] * px + rotation[s, r, 1] * py + rotation[s, r, 2] * pz
    return best_vertex


@numba.njit(cache=True, inline="always")
def _closest_on_triangle(w, i, j, k, lam):
    """Barycentric weights (into ``lam`` at i, j, k; zero elsewhere) of the point of triangle w[i] w[j] w[k]
    closest to the origin (Ericson 5.1.5)."""
    a, b, c = w[i], w[j], w[k]
    lam[:] = 0.0
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ac0, ac1, ac2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    d1 = -(ab0 * a[0] + ab1 * a[1] + ab2 * a[2])
    d2 = -(ac0 * a[0] + ac1 * a[1] + ac2 * a[2])
    if d1 <= 0.0 and d2 <= 0.0:
        lam[i] = 1.0
        return
    d3 = -(ab0 * b[0] + ab1 * b[1] + ab2 * b[2])
    d4 = -(ac0 * b[0] + ac1 * b[1] + ac2 * b[2])
    if d3 >= 0.0 and d4 <= d3:
        lam[j] = 1.0
        return
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        lam[i], lam[j] = 1.0 - v, v
        return
    d5 = -(ab0 * c[0] + ab1 * c[1] + ab2 * c[2])
    d6 = -(ac0 * c[0] + ac1 * c[1] + ac2 * c[2])
    if d6 >= 0.0 and d5 <= d6:
        lam[k] = 1.0
        return
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        v = d2 / (d2 - d6)
        lam[i], lam[k] = 1.0 - v, v
        return
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        v = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        lam[j], lam[k] = 1.0 - v, v
        return
    denominator = 1.0 / (va + vb + vc)
    v, u = vb * denominator, vc * denominator
    lam[i], lam[j], lam[k] = 1.0 - v - u, v, u


@numba.njit(cache=True, inline="always")
def _outside(w, i, j, k, opposite):
    """Whether the origin and w[opposite] lie strictly on opposite sides of the plane of w[i] w[j] w[k]."""
    a = w[i]
    n0 = (w[j, 1] - a[1]) * (w[k, 2] - a[2]) - (w[j, 2] - a[2]) * (w[k, 1] - a[1])
    n1 = (w[j, 2] - a[2]) * (w[k, 0] - a[0]) - (w[j, 0] - a[0]) * (w[k, 2] - a[2])
    n2 = (w[j, 0] - a[0]) * (w[k, 1] - a[1]) - (w[j, 1] - a[1]) * (w[k, 0] - a[0])
    side_origin = -(n0 * a[0] + n1 * a[1] + n2 * a[2])
    side_opposite = n0 * (w[opposite, 0] - a[0]) + n1 * (w[opposite, 1] - a[1]) + n2 * (w[opposite, 2] - a[2])
    return side_origin * side_opposite < 0.0


@numba.njit(cache=True, inline="always")
def _closest_on_simplex(w, count, lam):
    """Barycentric weights (``lam``) of the point of the simplex w[:count] closest to the origin; -1 where the
    origin is inside a tetrahedron (then ``lam`` is undefined), else the count of non-zero weights."""
    lam[:] = 0.0
    if count == 1:
        lam[0] = 1.0
    elif count == 2:
        d0, d1, d2 = w[1, 0] - w[0, 0], w[1, 1] - w[0, 1], w[1, 2] - w[0, 2]
        length_sq = d0 * d0 + d1 * d1 + d2 * d2
        t = 0.0 if length_sq == 0.0 else -(w[0, 0] * d0 + w[0, 1] * d1 + w[0, 2] * d2) / length_sq
        t = min(1.0, max(0.0, t))
        lam[0], lam[1] = 1.0 - t, t
    elif count == 3:
        _closest_on_triangle(w, 0, 1, 2, lam)
    else:
        best = np.inf
        trial = np.empty(4)
        found = False
        for i, j, k, opposite in ((0, 1, 2, 3), (0, 2, 3, 1), (0, 3, 1, 2), (1, 3, 2, 0)):
            if not _outside(w, i, j, k, opposite):
                continue
            found = True
            _closest_on_triangle(w, i, j, k, trial)
            p0 = trial[0] * w[0, 0] + trial[1] * w[1, 0] + trial[2] * w[2, 0] + trial[3] * w[3, 0]
            p1 = trial[0] * w[0, 1] + trial[1] * w[1, 1] + trial[2] * w[2, 1] + trial[3] * w[3, 1]
            p2 = trial[0] * w[0, 2] + trial[1] * w[1, 2] + trial[2] * w[2, 2] + trial[3] * w[3, 2]
            distance_sq = p0 * p0 + p1 * p1 + p2 * p2
            if distance_sq < best:
                best = distance_sq
                lam[:] = trial
        if not found:
            return -1
    kept = 0
    for i in range(count):
        if lam[i] > 0.0:
            kept += 1
    return kept


#: EPA's capacity (vertices and faces of the expanding polytope) and its tolerance (m): past either the
#: penetration is left to coal.
_EPA_VERTICES, _EPA_FACES, _EPA_TOLERANCE_M = 64, 192, 1e-9


@numba.njit(cache=True)
def _face_plane(vertices, i, j, k, normal):
    """``normal`` = the unit normal of triangle (i, j, k) (right-handed); its plane's offset from the origin, or
    nan for a degenerate triangle."""
    e0, e1, e2 = vertices[j, 0] - vertices[i, 0], vertices[j, 1] - vertices[i, 1], vertices[j, 2] - vertices[i, 2]
    f0, f1, f2 = vertices[k, 0] - vertices[i, 0], vertices[k, 1] - vertices[i, 1], vertices[k, 2] - vertices[i, 2]
    n0, n1, n2 = e1 * f2 - e2 * f1, e2 * f0 - e0 * f2, e0 * f1 - e1 * f0
    length = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if length < 1e-18:
        return np.nan
    normal[0], normal[1], normal[2] = n0 / length, n1 / length, n2 / length
    return normal[0] * vertices[i, 0] + normal[1] * vertices[i, 1] + normal[2] * vertices[i, 2]


@numba.njit(cache=True)
def _penetration(
    a,
    b,
    shapes,
    rotation,
    origin,
    simplex,
    simplex_a,
    simplex_b,
    hint_a,
    hint_b,
    point_a,
    point_b,
):
    """The penetration depth (m, >= 0) of the cores of shapes ``a`` and ``b`` whose Minkowski difference holds the
    origin inside the tetrahedron ``simplex`` ((4, 3); from support points ``simplex_a``, ``simplex_b``): the
    expanding polytope algorithm (EPA). ``point_a``, ``point_b`` get the deepest points (point_a - point_b = depth
    times the direction that separates them fastest, from a to b). -1 where it does not settle within its capacity
    (the caller then leaves the pair to coal). ``hint_a``, ``hint_b``: the support searches' start vertices."""
    w = np.empty((_EPA_VERTICES, 3))
    wa = np.empty((_EPA_VERTICES, 3))
    wb = np.empty((_EPA_VERTICES, 3))
    faces = np.empty((_EPA_FACES, 3), dtype=np.int64)
    normals = np.empty((_EPA_FACES, 3))
    offsets = np.empty(_EPA_FACES)
    alive = np.zeros(_EPA_FACES, dtype=np.bool_)
    edges = np.empty((3 * _EPA_FACES, 2), dtype=np.int64)
    normal = np.empty(3)
    va, vb = np.empty(3), np.empty(3)
    w[:4], wa[:4], wb[:4] = simplex, simplex_a, simplex_b
    count = 4
    num_faces = 0
    for i, j, k in ((0, 1, 2), (0, 3, 1), (0, 2, 3), (1, 3, 2)):
        offset = _face_plane(w, i, j, k, normal)
        if np.isnan(offset):
            return -1.0
        if offset < 0.0:  # (orient every face outwards: the origin is inside)
            j, k = k, j
            normal[0], normal[1], normal[2], offset = -normal[0], -normal[1], -normal[2], -offset
        faces[num_faces, 0], faces[num_faces, 1], faces[num_faces, 2] = i, j, k
        normals[num_faces] = normal
        offsets[num_faces] = offset
        alive[num_faces] = True
        num_faces += 1
    for _ in range(_EPA_VERTICES):
        best = -1
        for f in range(num_faces):
            if alive[f] and (best < 0 or offsets[f] < offsets[best]):
                best = f
        n0, n1, n2 = normals[best, 0], normals[best, 1], normals[best, 2]
        hint_a = _support(a, shapes, rotation, origin, n0, n1, n2, hint_a, va)
        hint_b = _support(b, shapes, rotation, origin, -n0, -n1, -n2, hint_b, vb)
        reach = n0 * (va[0] - vb[0]) + n1 * (va[1] - vb[1]) + n2 * (va[2] - vb[2])
        if reach - offsets[best] <= _EPA_TOLERANCE_M:
            # the face is on the boundary: its point nearest the origin, by barycentric weights
            i, j, k = faces[best, 0], faces[best, 1], faces[best, 2]
            p0, p1, p2 = n0 * offsets[best], n1 * offsets[best], n2 * offsets[best]
            lam = np.zeros(3)
            e = np.empty((3, 3))
            for r in range(3):
                e[0, r], e[1, r] = w[j, r] - w[i, r], w[k, r] - w[i, r]
            e[2, 0], e[2, 1], e[2, 2] = p0 - w[i, 0], p1 - w[i, 1], p2 - w[i, 2]
            d00 = e[0, 0] * e[0, 0] + e[0, 1] * e[0, 1] + e[0, 2] * e[0, 2]
            d01 = e[0, 0] * e[1, 0] + e[0, 1] * e[1, 1] + e[0, 2] * e[1, 2]
            d11 = e[1, 0] * e[1, 0] + e[1, 1] * e[1, 1] + e[1, 2] * e[1, 2]
            d20 = e[2, 0] * e[0, 0] + e[2, 1] * e[0, 1] + e[2, 2] * e[0, 2]
            d21 = e[2, 0] * e[1, 0] + e[2, 1] * e[1, 1] + e[2, 2] * e[1, 2]
            denominator = d00 * d11 - d01 * d01
            lam[1] = (d11 * d20 - d01 * d21) / denominator
            lam[2] = (d00 * d21 - d01 * d20) / denominator
            lam[0] = 1.0 - lam[1] - lam[2]
            for r in range(3):
                point_a[r] = lam[0] * wa[i, r] + lam[1] * wa[j, r] + lam[2] * wa[k, r]
                point_b[r] = lam[0] * wb[i, r] + lam[1] * wb[j, r] + lam[2] * wb[k, r]
            return offsets[best]
        if count == _EPA_VERTICES:
            return -1.0
        for r in range(3):
            wa[count, r], wb[count, r] = va[r], vb[r]
            w[count, r] = va[r] - vb[r]
        # the faces the new point sees go; the edges they share with the faces it does not see (the horizon) stay
        num_edges = 0
        for f in range(num_faces):
            if not alive[f]:
                continue
            i = faces[f, 0]
            sees = (
                normals[f, 0] * (w[count, 0] - w[i, 0])
                + normals[f, 1] * (w[count, 1] - w[i, 1])
                + normals[f, 2] * (w[count, 2] - w[i, 2])
            )
            if sees <= 0.0:
                continue
            alive[f] = False
            for m in range(3):
                u, v = faces[f, m], faces[f, (m + 1) % 3]
                shared = -1
                for x in range(num_edges):
                    if edges[x, 0] == v and edges[x, 1] == u:
                        shared = x
                        break
                if shared >= 0:
                    num_edges -= 1
                    edges[shared] = edges[num_edges]
                else:
                    edges[num_edges, 0], edges[num_edges, 1] = u, v
                    num_edges += 1
        if num_edges == 0 or num_faces + num_edges > _EPA_FACES:
            return -1.0
        for x in range(num_edges):
            offset = _face_plane(w, edges[x, 0], edges[x, 1], count, normal)
            if np.isnan(offset) or offset < -_EPA_TOLERANCE_M:
                return -1.0
            faces[num_faces, 0], faces[num_faces, 1], faces[num_faces, 2] = edges[x, 0], edges[x, 1], count
            normals[num_faces] = normal
            offsets[num_faces] = max(offset, 0.0)
            alive[num_faces] = True
            num_faces += 1
        count += 1
    return -1.0


@numba.njit(cache=True)
def pair_distance(
    a,
    b,
    shapes,
    rotation,
    origin,
    direction,
    hint,
    stop_above,
    stop_below,
    penetration,
    point_a,
    point_b,
):
    """The signed distance of shapes ``a`` and ``b`` of ``shapes`` (:meth:`ConvexShapes.arrays`) posed at
    ``rotation``, ``origin`` ((S, 3, 3), (S, 3), world), m,
    with their nearest points written into ``point_a``, ``point_b`` ((3,) world). Where they overlap: with
    ``penetration``, minus the penetration depth (EPA; the deepest points), else (or where EPA does not settle, or
    the shapes just touch) -inf, the points then undefined.

    The search stops early once the distance is known to be at least ``stop_above`` (it returns a lower bound, >=
    ``stop_above``) or below ``stop_below`` (an upper bound, < ``stop_below``); the points are then undefined.
    ``direction`` ((3,)) and ``hint`` ((2,) vertex indices, -1: none) carry the search from one call to the next
    (the last separating vector, zero for none, and the last support vertices): the pair's previous pose starts it
    within an iteration or two of the answer."""
    kind, size, vertex_offset = shapes[0], shapes[4], shapes[5]
    work = np.zeros(50)  # (one allocation: each costs about as much as a GJK iteration)
    w = work[0:12].reshape((4, 3))  # the simplex: points of the Minkowski difference A - B ...
    sa, sb = work[12:24].reshape((4, 3)), work[24:36].reshape((4, 3))  # ... and the support points they came from
    lam, previous_lam = work[36:40], work[40:44]  # barycentric weights
    va, vb = work[44:47], work[47:50]  # support points
    radii = (size[a, 0] if kind[a] == SPHERE else 0.0) + (size[b, 0] if kind[b] == SPHERE else 0.0)
    # the first point: against the last separating vector, else along the line between the shapes' origins
    dx, dy, dz = -direction[0], -direction[1], -direction[2]
    if dx == 0.0 and dy == 0.0 and dz == 0.0:
        dx, dy, dz = origin[b, 0] - origin[a, 0], origin[b, 1] - origin[a, 1], origin[b, 2] - origin[a, 2]
        if dx == 0.0 and dy == 0.0 and dz == 0.0:
            dx = 1.0
    hint_a = hint[0] if hint[0] >= 0 else vertex_offset[a]
    hint_b = hint[1] if hint[1] >= 0 else vertex_offset[b]
    hint_a = _support(a, shapes, rotation, origin, dx, dy, dz, hint_a, va)
    hint_b = _support(b, shapes, rotation, origin, -dx, -dy, -dz, hint_b, vb)
    count = 1
    for r in range(3):
        sa[0, r], sb[0, r] = va[r], vb[r]
        w[0, r] = va[r] - vb[r]
    lam[0] = 1.0
    v0, v1, v2 = w[0, 0], w[0, 1], w[0, 2]
    vv = v0 * v0 + v1 * v1 + v2 * v2
    result = np.nan
    for _ in range(_MAX_ITERATIONS):
        if vv <= 1e-24:
            result = -np.inf
            break
        if np.sqrt(vv) - radii < stop_below:
            result = np.sqrt(vv) - radii  # an upper bound already below
            break
        hint_a = _support(a, shapes, rotation, origin, -v0, -v1, -v2, hint_a, va)
        hint_b = _support(b, shapes, rotation, origin, v0, v1, v2, hint_b, vb)
        vw = v0 * (va[0] - vb[0]) + v1 * (va[1] - vb[1]) + v2 * (va[2] - vb[2])
        if vv - vw <= _RELATIVE_TOLERANCE * vv:
            break  # no point of A - B is closer to the origin by more than the tolerance
        if vw > 0.0 and vw / np.sqrt(vv) - radii >= stop_above:
            result = vw / np.sqrt(vv) - radii  # a lower bound already above
            break
        previous_lam[:] = lam
        for r in range(3):  # the new point after the simplex's (whose points stay where they are)
            sa[count, r], sb[count, r] = va[r], vb[r]
            w[count, r] = va[r] - vb[r]
        kept = _closest_on_simplex(w, count + 1, lam)
        if kept < 0:  # the origin inside the tetrahedron: the shapes overlap
            result = -np.inf
            if penetration:
                depth = _penetration(
                    a,
                    b,
                    shapes,
                    rotation,
                    origin,
                    w,
                    sa,
                    sb,
                    hint_a,
                    hint_b,
                    point_a,
                    point_b,
                )
                if depth >= 0.0:
                    result = _inflated(a, b, kind, size, -depth, point_a, point_b)
            break
        n0 = n1 = n2 = 0.0
        for i in range(count + 1):
            n0 += lam[i] * w[i, 0]
            n1 += lam[i] * w[i, 1]
            n2 += lam[i] * w[i, 2]
        vv_new = n0 * n0 + n1 * n1 + n2 * n2
        if vv_new >= vv:  # no progress (rounding): the previous simplex stands
            lam[:] = previous_lam
            break
        m = 0  # keep the simplex's points with weight
        for i in range(count + 1):
            if lam[i] > 0.0:
                if m != i:
                    for r in range(3):
                        w[m, r], sa[m, r], sb[m, r] = w[i, r], sa[i, r], sb[i, r]
                    lam[m] = lam[i]
                m += 1
        for i in range(m, 4):
            lam[i] = 0.0
        count = m
        v0, v1, v2, vv = n0, n1, n2, vv_new
    direction[0], direction[1], direction[2] = v0, v1, v2
    hint[0], hint[1] = hint_a, hint_b
    if not np.isnan(result):
        return result
    for r in range(3):
        point_a[r] = 0.0
        point_b[r] = 0.0
        for i in range(count):
            point_a[r] += lam[i] * sa[i, r]
            point_b[r] += lam[i] * sb[i, r]
    distance = np.sqrt(vv)
    if radii == 0.0:
        return distance
    if distance <= radii and not penetration:
        return -np.inf
    return _inflated(a, b, kind, size, distance, point_a, point_b)


@numba.njit(cache=True)
def _inflated(a, b, kind, size, core_distance, point_a, point_b):
    """The signed distance of shapes ``a`` and ``b`` from their cores' (a sphere's core: its centre), with their
    nearest (or deepest) points moved from the cores' onto the shapes: along the line between the cores' points,
    from a to b where the cores are apart, the other way where they overlap (``core_distance`` < 0)."""
    radius_a = size[a, 0] if kind[a] == SPHERE else 0.0
    radius_b = size[b, 0] if kind[b] == SPHERE else 0.0
    if radius_a == 0.0 and radius_b == 0.0:
        return core_distance
    d0, d1, d2 = point_b[0] - point_a[0], point_b[1] - point_a[1], point_b[2] - point_a[2]
    length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if length == 0.0:
        return -np.inf
    sign = 1.0 if core_distance > 0.0 else -1.0  # (overlapping cores: a's deepest point lies towards b's side)
    for r in range(3):
        unit = sign * (point_b[r] - point_a[r]) / length
        point_a[r] += radius_a * unit
        point_b[r] -= radius_b * unit
    return core_distance - radius_a - radius_b


#: A pair found farther than the threshold plus this is not searched to the end: its lower bound (>= this past the
#: threshold) lets the next calls skip it until the shapes have moved that much (m).
_LOOKAHEAD_M = 0.05


@numba.njit(cache=True)
def close_pairs(shapes, rotation, origin, pairs, state, threshold):
    """(P,) bool: which of the shape pairs ``pairs`` ((P, 2)) of ``shapes`` (:meth:`ConvexShapes.arrays`) are closer
    than ``threshold`` (m; overlapping ones included), the shapes posed at ``rotation``, ``origin`` ((S, 3, 3),
    (S, 3), world).

    ``state`` (a :class:`PairSearch`'s arrays, updated) carries what the calls before found: a pair's lower bound
    on its distance, less the most any point of either shape has moved since (the shape's translation plus its
    rotation angle times its reach), skips it while it stays above the threshold; then the enclosing spheres'
    distance bounds it; only then GJK (with early stops) measures it."""
    directions, hints, lower, previous_rotation, previous_origin, reach, started = state
    kind, bound_center, bound_radius = shapes[0], shapes[9], shapes[10]
    count = pairs.shape[0]
    num_shapes = kind.shape[0]
    close = np.zeros(count, dtype=np.bool_)
    center = np.empty((num_shapes, 3))
    motion = np.zeros(num_shapes)
    for s in range(num_shapes):
        for r in range(3):
            center[s, r] = origin[s, r]
            for c in range(3):
                center[s, r] += rotation[s, r, c] * bound_center[s, c]
        if started[0]:
            trace = 0.0  # of R R_previous^T
            for r in range(3):
                for c in range(3):
                    trace += rotation[s, r, c] * previous_rotation[s, r, c]
            angle = np.arccos(min(1.0, max(-1.0, 0.5 * (trace - 1.0))))
            d0 = origin[s, 0] - previous_origin[s, 0]
            d1 = origin[s, 1] - previous_origin[s, 1]
            d2 = origin[s, 2] - previous_origin[s, 2]
            motion[s] = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) + angle * reach[s] + 1e-12
        for r in range(3):
            previous_origin[s, r] = origin[s, r]
            for c in range(3):
                previous_rotation[s, r, c] = rotation[s, r, c]
    if not started[0]:
        lower[:] = -np.inf
        started[0] = True
    point_a, point_b = np.empty(3), np.empty(3)
    for k in range(count):
        a, b = pairs[k, 0], pairs[k, 1]
        lower[k] -= motion[a] + motion[b]
        if lower[k] >= threshold:
            continue
        d0, d1, d2 = center[b, 0] - center[a, 0], center[b, 1] - center[a, 1], center[b, 2] - center[a, 2]
        spheres = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - bound_radius[a] - bound_radius[b]
        if spheres >= threshold:
            lower[k] = spheres
            continue
        distance = pair_distance(
            a,
            b,
            shapes,
            rotation,
            origin,
            directions[k],
            hints[k],
            threshold + _LOOKAHEAD_M,
            threshold,
            False,
            point_a,
            point_b,
        )
        close[k] = distance < threshold
        lower[k] = max(spheres, distance) if not close[k] else -np.inf
    return close


@dataclass(frozen=True)
class PairSearch:
    """What the distance searches of a set of shape pairs carry from one call to the next (see
    :func:`pair_distance`, :func:`close_pairs`): per pair its last separating vector and support vertices and a
    lower bound on its distance (m), and the shapes' poses when it was valid."""

    directions: np.ndarray
    hints: np.ndarray
    lower_m: np.ndarray
    previous_rotation: np.ndarray
    previous_origin_m: np.ndarray
    reach_m: np.ndarray
    started: np.ndarray

    @classmethod
    def of(cls, shapes: ConvexShapes, num_pairs: int) -> PairSearch:
        """A fresh state for ``num_pairs`` pairs of ``shapes`` (no search has run)."""
        count = len(shapes.kind)
        return cls(
            directions=np.zeros((num_pairs, 3)),
            hints=np.full((num_pairs, 2), -1, dtype=np.int64),
            lower_m=np.full(num_pairs, -np.inf),
            previous_rotation=np.zeros((count, 3, 3)),
            previous_origin_m=np.zeros((count, 3)),
            reach_m=np.linalg.norm(shapes.bound_center_m, axis=1) + shapes.bound_radius_m,
            started=np.zeros(1, dtype=np.bool_),
        )

    def reset(self) -> None:
        """Forget every search (the next call starts from none)."""
        self.directions[:] = 0.0
        self.hints[:] = -1
        self.lower_m[:] = -np.inf
        self.started[:] = False

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays, in the order :func:`close_pairs` takes them."""
        return (
            self.directions,
            self.hints,
            self.lower_m,
            self.previous_rotation,
            self.previous_origin_m,
            self.reach_m,
            self.started,
        )
