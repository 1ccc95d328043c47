"""The compiled GJK distances (wbdata.retarget.convex_distance) against coal's on the IK's own collision shapes, in
random G1 configurations: the same distances and overlaps, nearest points that are each shape's extreme point along
the line between them, early stops that keep their bound, and a warm start that changes nothing."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from wbdata.retarget.config import load_config
from wbdata.retarget.convex_distance import SPHERE, PairSearch, close_pairs, pair_distance, shape_poses
from wbdata.retarget.ik import PlacoRetargetSolver
from wbdata.retarget.qp_step import KinematicTree, joint_poses

CONFIG = "bvh_cmu_cgspeed"


@pytest.fixture(scope="module")
def poses():
    """The IK's avoidance shapes and candidate pairs, and 30 random configurations' shape poses (ours and
    pinocchio's)."""
    solver = PlacoRetargetSolver(load_config(CONFIG), 50.0)
    avoidance = solver.avoidance
    model, geometry_model = solver.model, solver.robot.collision_model
    tree = KinematicTree.of_model(model, ())
    rng = np.random.default_rng(3)
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)
    out = []
    for _ in range(30):
        q = pin.neutral(model)
        q[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = np.clip(rng.normal(size=model.nq - 7) * 0.8, model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
        shapes = avoidance.shapes
        rotation, origin = joint_poses(tree, q)
        shape_rotation, shape_origin = shape_poses(rotation, origin, shapes.arrays())
        pin.updateGeometryPlacements(model, data, geometry_model, geometry_data, q)
        out.append((shape_rotation, shape_origin, [geometry_data.oMg[i].copy() for i in range(geometry_model.ngeoms)]))
    return avoidance, geometry_model, out


def _distance(
    shapes, a, b, rotation, origin, stop_above=np.inf, stop_below=-np.inf, direction=None, hint=None, penetration=False
):
    point_a, point_b = np.zeros(3), np.zeros(3)
    direction = np.zeros(3) if direction is None else direction
    hint = np.full(2, -1, dtype=np.int64) if hint is None else hint
    d = pair_distance(
        a,
        b,
        shapes.arrays(),
        rotation,
        origin,
        direction,
        hint,
        stop_above,
        stop_below,
        penetration,
        point_a,
        point_b,
    )
    return d, point_a, point_b


def _coal_distance(geometry_model, placements, a, b) -> float:
    result = coal.DistanceResult()
    coal.distance(
        geometry_model.geometryObjects[a].geometry,
        coal.Transform3s(placements[a].rotation, placements[a].translation),
        geometry_model.geometryObjects[b].geometry,
        coal.Transform3s(placements[b].rotation, placements[b].translation),
        coal.DistanceRequest(),
        result,
    )
    return result.min_distance


def _farthest_along(shapes, s, rotation, origin, direction) -> float:
    """max over shape s of direction . x (a polytope's vertices; a sphere's centre plus radius)."""
    if shapes.kind[s] == SPHERE:
        return float(direction @ origin[s]) + shapes.size_m[s, 0]
    vertices = shapes.vertices_m[shapes.vertex_offset[s] : shapes.vertex_offset[s + 1]]
    return float((vertices @ rotation[s].T + origin[s]).dot(direction).max())


def test_the_distances_are_coals(poses):
    """Every candidate pair within 10 cm: coal's distance to 2e-6 m (its tolerance is a relative 1e-6), the same
    overlapping pairs, and nearest points that are their distance apart, each the extreme point of its shape along
    the line between them (a polytope, a sphere; cylinders are checked by the distance only)."""
    avoidance, geometry_model, configurations = poses
    shapes = avoidance.shapes
    compared = overlaps = points_checked = 0
    for rotation, origin, placements in configurations:
        for a, b in avoidance.candidates.tolist():
            expected = _coal_distance(geometry_model, placements, a, b)
            if expected > 0.1:
                continue
            d, point_a, point_b = _distance(shapes, a, b, rotation, origin)
            compared += 1
            if expected <= 0.0 or d == -np.inf:
                assert (expected <= 1e-6) and d == -np.inf, (shapes.names[a], shapes.names[b], expected, d)
                overlaps += 1
                continue
            assert abs(d - expected) < 2e-6, (shapes.names[a], shapes.names[b], expected, d)
            np.testing.assert_allclose(np.linalg.norm(point_b - point_a), d, rtol=0, atol=1e-9)
            normal = (point_b - point_a) / d
            if shapes.kind[a] in (0, SPHERE) and shapes.kind[b] in (0, SPHERE):
                assert _farthest_along(shapes, a, rotation, origin, normal) == pytest.approx(normal @ point_a, abs=1e-7)
                assert _farthest_along(shapes, b, rotation, origin, -normal) == pytest.approx(
                    -normal @ point_b, abs=1e-7
                )
                points_checked += 1
    assert compared > 500 and overlaps > 10 and points_checked > 300


def test_early_stops_keep_their_bound_and_a_warm_start_changes_nothing(poses):
    """With ``stop_above`` the result is at least it exactly when the distance is; with ``stop_below`` below it
    exactly when the distance is. A search started from another configuration's state gives the cold distance."""
    avoidance, _, configurations = poses
    shapes = avoidance.shapes
    directions = np.zeros((len(avoidance.candidates), 3))
    hints = np.full((len(avoidance.candidates), 2), -1, dtype=np.int64)
    checked = 0
    for rotation, origin, _ in configurations:
        for k, (a, b) in enumerate(avoidance.candidates.tolist()):
            exact, _, _ = _distance(shapes, a, b, rotation, origin)
            if exact == -np.inf or exact > 0.1:
                continue
            warm, _, _ = _distance(shapes, a, b, rotation, origin, direction=directions[k], hint=hints[k])
            assert warm == pytest.approx(exact, abs=1e-8)
            for threshold in (0.01, 0.03):
                above, _, _ = _distance(shapes, a, b, rotation, origin, stop_above=threshold)
                below, _, _ = _distance(shapes, a, b, rotation, origin, stop_below=threshold)
                if abs(exact - threshold) > 1e-6:
                    assert (above >= threshold) == (exact >= threshold)
                    assert (below < threshold) == (exact < threshold)
                    assert above <= exact + 1e-9 and below >= exact - 1e-9
            checked += 1
    assert checked > 500


def test_close_pairs_are_the_pairs_under_the_threshold(poses):
    """The selection (the lower bounds carried from the calls before, enclosing spheres, then GJK with early stops)
    names exactly the pairs closer than the threshold, overlapping ones included, and again on a pose met before."""
    avoidance, _, configurations = poses
    shapes = avoidance.shapes
    search = PairSearch.of(shapes, len(avoidance.candidates))  # carried from one configuration to the next
    for rotation, origin, _ in configurations[:10]:
        expected = np.array([_distance(shapes, a, b, rotation, origin)[0] for a, b in avoidance.candidates.tolist()])
        got = close_pairs(shapes.arrays(), rotation, origin, avoidance.candidates, search.arrays(), 0.04)
        clear = np.abs(expected - 0.04) > 1e-6
        np.testing.assert_array_equal(got[clear], (expected < 0.04)[clear])
        assert got.any()
    rotation, origin, _ = configurations[0]  # far from the last: its bounds must not hide a pair
    expected = np.array([_distance(shapes, a, b, rotation, origin)[0] for a, b in avoidance.candidates.tolist()])
    got = close_pairs(shapes.arrays(), rotation, origin, avoidance.candidates, search.arrays(), 0.04)
    clear = np.abs(expected - 0.04) > 1e-6
    np.testing.assert_array_equal(got[clear], (expected < 0.04)[clear])


def test_penetration_depths_are_coals(poses):
    """Overlapping pairs, with the penetration asked for: coal's signed distance (EPA) to 2e-6 m, and deepest
    points whose difference is the depth along the separating direction n (a to b), each the extreme point of its
    shape against it (a polytope, a sphere)."""
    avoidance, geometry_model, configurations = poses
    shapes = avoidance.shapes
    compared = points_checked = 0
    for rotation, origin, placements in configurations:
        for a, b in avoidance.candidates.tolist():
            expected = _coal_distance(geometry_model, placements, a, b)
            if expected >= -1e-5:
                continue
            d, point_a, point_b = _distance(shapes, a, b, rotation, origin, penetration=True)
            if d == -np.inf:  # (EPA gave up: the IK takes placo's step)
                continue
            compared += 1
            assert abs(d - expected) < 2e-6, (shapes.names[a], shapes.names[b], expected, d)
            separation = point_a - point_b  # depth along n
            np.testing.assert_allclose(np.linalg.norm(separation), -d, rtol=0, atol=1e-9)
            normal = separation / -d
            if shapes.kind[a] in (0, SPHERE) and shapes.kind[b] in (0, SPHERE):
                assert _farthest_along(shapes, a, rotation, origin, normal) == pytest.approx(normal @ point_a, abs=1e-7)
                assert _farthest_along(shapes, b, rotation, origin, -normal) == pytest.approx(
                    -normal @ point_b, abs=1e-7
                )
                points_checked += 1
    assert compared > 100 and points_checked > 50
