"""The embedded capsules (``schemas/robots/unitree_g1_collision.yaml``), the capsule distance, and the embedded convex
hulls (``schemas/robots/unitree_g1_collision_hulls.npz``).

- ``capsule_distances_m`` against a brute-force oracle (dense samples of both segments), for random, parallel,
  collinear and point (sphere) segments;
- the packaged file: valid, one entry per link with collision geometry, the foot spheres unchanged;
- against the official meshes (needs the shared directory): every capsule set encloses its link's hull, and over
  seeded random poses the link-pair capsule distance is never larger than the MuJoCo hull distance and at most the
  file's ``max_underestimate_m`` smaller for pairs nearer than ``near_m``; the file is what the tool generates.

Measured with the packaged capsules (one per rigid body; seed 0, 2000 poses, 33712 link-pair samples 0-50 mm apart by
the meshes): the capsule distance is at most 1e-6 m above the mesh distance (never, observed), and below it by median
16.5 mm, p95 34 mm, max 81.2 mm: the stated tolerance X = max_underestimate_m = 0.082 m. No mesh overlap (8686
samples) is missed; overlaps read deeper by median 21 mm, p95 53 mm.

The embedded convex hulls (``schemas/robots/unitree_g1_collision_hulls.npz``): valid, one per official mesh; each
encloses its official hull and reaches at most its ``margin_m`` (<= 2 mm) outside it; over the file's 2000 seeded
random poses (seed 0; 42398 counted body-pair samples whose official distance, MuJoCo mj_geomDistance, is below
50 mm) the embedded distance is never larger than the official one and smaller by median 0.98 mm, p95 2.0 mm,
max 3.16 mm (stated tolerance 3.5 mm, ``check_tolerance_m``); none of 8686 official overlaps is missed. coal's
distance on :func:`coal_convex` of the vertices equals MuJoCo's on the same hulls (< 1e-5 m). The file is what
``tools/fit_collision_hulls.py`` generates (slow: ~35 s).
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial import ConvexHull

from tests.shared_data import official_g1
from wbdata.errors import SchemaError
from wbdata.robot.collision_geometry import (
    capsule_distances_m,
    closest_points_segments,
    coal_convex,
    g1_collision_capsules,
    g1_collision_hulls,
    load_collision_capsules,
    load_collision_hulls,
)
from wbdata.robot.description import g1
from wbdata.robot.mjcf import build_model
from wbdata.schema import load_yaml

from .helpers import REPO_TOOLS, random_configurations

ORACLE_SAMPLES = 201
#: Rounding slack, m: closest points nearer than 1e-9 m are taken as touching (collision_geometry._EPS_M).
TOL_M = 1e-8

coordinates = st.floats(-0.3, 0.3, allow_nan=False, width=64)
points = arrays(np.float64, 3, elements=coordinates)
radii = st.floats(0.0, 0.1, allow_nan=False, width=64)


def oracle_m(a0, a1, ra, b0, b1, rb) -> tuple[float, float]:
    """(sampled min distance - radii, its sampling bound): the exact value lies in [sampled - bound, sampled]."""
    s = np.linspace(0.0, 1.0, ORACLE_SAMPLES)[:, None]
    pa, pb = a0 + s * (a1 - a0), b0 + s * (b1 - b0)
    d = np.linalg.norm(pa[:, None] - pb[None], axis=-1).min()
    step = (np.linalg.norm(a1 - a0) + np.linalg.norm(b1 - b0)) / (2 * (ORACLE_SAMPLES - 1))
    return float(d - ra - rb), float(step)


def check_against_oracle(a0, a1, ra, b0, b1, rb) -> None:
    dist, wa, wb = capsule_distances_m(a0[None], a1[None], np.array([ra]), b0[None], b1[None], np.array([rb]))
    sampled, bound = oracle_m(a0, a1, ra, b0, b1, rb)
    assert dist[0] <= sampled + TOL_M
    assert dist[0] >= sampled - bound - TOL_M
    # witnesses: on each capsule's surface, their separation is the signed distance
    ca, _ = closest_points_segments(a0[None], a1[None], wa, wa)
    cb, _ = closest_points_segments(b0[None], b1[None], wb, wb)
    assert np.linalg.norm(wa[0] - ca[0]) == pytest.approx(ra, abs=TOL_M)
    assert np.linalg.norm(wb[0] - cb[0]) == pytest.approx(rb, abs=TOL_M)
    assert np.linalg.norm(wb[0] - wa[0]) == pytest.approx(abs(dist[0]), abs=TOL_M)


@settings(max_examples=150, deadline=None)
@given(points, points, radii, points, points, radii)
def test_distance_matches_the_oracle(a0, a1, ra, b0, b1, rb):
    check_against_oracle(a0, a1, ra, b0, b1, rb)


@settings(max_examples=100, deadline=None)
@given(points, points, st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), points, radii, radii)
def test_parallel_and_collinear_segments(a0, a1, t0, t1, offset, ra, rb):
    d = a1 - a0
    b0, b1 = a0 + t0 * d + offset * 0.1, a0 + t1 * d + offset * 0.1  # parallel to a (collinear for offset 0)
    check_against_oracle(a0, a1, ra, b0, b1, rb)
    check_against_oracle(a0, a1, ra, a0 + t0 * d, a0 + t1 * d, rb)


@settings(max_examples=100, deadline=None)
@given(points, points, radii, points, radii)
def test_point_segments_are_spheres(a0, a1, ra, b, rb):
    check_against_oracle(a0, a1, ra, b, b.copy(), rb)
    check_against_oracle(b, b.copy(), rb, a0, a1, ra)
    dist, _, _ = capsule_distances_m(b[None], b[None], rb, a0[None], a0[None], ra)
    assert dist[0] == pytest.approx(np.linalg.norm(a0 - b) - ra - rb, abs=1e-12)


def test_known_answers_and_overlap_sign():
    a0, a1 = np.array([[0.0, 0.0, 0.0]] * 3), np.array([[1.0, 0.0, 0.0]] * 3)
    b0 = np.array([[0.5, 0.3, -1.0], [2.0, 0.0, 0.0], [0.5, 0.05, 0.0]])
    b1 = np.array([[0.5, 0.3, 1.0], [3.0, 0.0, 0.0], [0.5, 0.05, 0.0]])
    dist, wa, wb = capsule_distances_m(a0, a1, np.array([0.1, 0.1, 0.1]), b0, b1, np.array([0.05, 0.05, 0.05]))
    np.testing.assert_allclose(dist, [0.15, 0.85, -0.1], atol=1e-12)
    np.testing.assert_allclose(wa[0], [0.5, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(wb[0], [0.5, 0.25, 0.0], atol=1e-12)
    # crossing segments (closest points coincide): depth is the radii, witnesses along a fixed perpendicular
    dist, wa, wb = capsule_distances_m(a0[:1], a1[:1], 0.1, b0[:1] - [0, 0.3, 0], b1[:1] - [0, 0.3, 0], 0.05)
    assert dist[0] == pytest.approx(-0.15) and np.all(np.isfinite(wa)) and np.all(np.isfinite(wb))


def test_the_packaged_capsules():
    caps = g1_collision_capsules()
    description = g1()
    # one entry per rigid body with collision geometry (links on fixed joints fused into their parent's)
    fused = {"pelvis_contour_link": "pelvis", "logo_link": "torso_link", "head_link": "torso_link"}
    colliding = dict.fromkeys(fused.get(link.name, link.name) for link in description.links if link.collisions)
    assert caps.links == tuple(colliding)
    assert caps.point_a_link_m.shape == caps.point_b_link_m.shape == (len(caps), 3)
    assert np.all(caps.radius_m > 0) and not caps.radius_m.flags.writeable
    assert caps.max_underestimate_m > 0 and caps.near_m > 0
    for side, foot in description.feet.items():  # the foot contact spheres, exactly
        idx = caps.capsules_of(foot.link)
        np.testing.assert_array_equal(caps.point_a_link_m[idx], np.array(foot.sphere_centers_m))
        np.testing.assert_array_equal(caps.point_b_link_m[idx], np.array(foot.sphere_centers_m))
        np.testing.assert_array_equal(caps.radius_m[idx], foot.radius_m)
    assert caps.capsules_of("waist_yaw_link").size == 0


def test_bad_files_name_the_key(tmp_path):
    data = load_yaml(g1_collision_capsules().path)
    bad = dict(data, links=[dict(data["links"][0], capsules=[{"point_a_m": [0, 0], "point_b_m": [0, 0, 0]}])])
    path = tmp_path / "bad.yaml"
    import yaml

    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(SchemaError, match=r"links\[0\]\.capsules\[0\]"):
        load_collision_capsules(path)
    path.write_text(yaml.safe_dump(dict(data, links=[data["links"][0], data["links"][0]])))
    with pytest.raises(SchemaError, match="listed twice"):
        load_collision_capsules(path)


def _fit_tool():
    spec = importlib.util.spec_from_file_location("fit_collision_capsules", REPO_TOOLS / "fit_collision_capsules.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("fit_collision_capsules", module)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def meshes():
    return official_g1("meshes", what="official G1 meshes")


def test_capsules_enclose_the_official_hulls(meshes):
    tool = _fit_tool()
    caps = g1_collision_capsules()
    data = load_yaml(caps.path)
    bodies = tool.rigid_bodies(g1())
    assert [entry["link"] for entry in data["links"]] == list(bodies)
    for entry in data["links"]:
        body = entry["link"]
        for source in entry["source"]:
            if source["type"] == "mesh":
                assert hashlib.sha256((meshes / source["file"]).read_bytes()).hexdigest() == source["sha256"]
        shape = tool.body_shape(g1(), body, bodies[body], meshes)
        if not shape.hulls:
            continue
        idx = caps.capsules_of(body)
        points = tool.all_vertices(shape)
        if len(idx) > 1:
            points = np.concatenate([points, tool.all_surface_samples(shape, tool.SURFACE_SPACING_M)])
        inside = np.zeros(len(points), dtype=bool)
        for c in idx:
            a, b = caps.point_a_link_m[c], caps.point_b_link_m[c]
            inside |= tool.segment_distances(points, a, b) <= caps.radius_m[c]
        assert inside.all(), f"{body}: {np.sum(~inside)} hull points outside its capsules"


def _link_frames(model: mujoco.MjModel, data: mujoco.MjData, links):
    """(L, 3), (L, 3, 3) world poses of description links (bodies, or the sites of fused links)."""
    pos, rot = [], []
    for name in links:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body >= 0:
            pos.append(data.xpos[body].copy())
            rot.append(data.xmat[body].reshape(3, 3).copy())
        else:
            site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
            pos.append(data.site_xpos[site].copy())
            rot.append(data.site_xmat[site].reshape(3, 3).copy())
    return np.array(pos), np.array(rot)


def mesh_vs_capsule_distances(official: str, samples: int, seed: int, distmax_m: float):
    """Per (pose, counted link pair) near each other: (official-geometry distance, capsule distance, both links have
    one capsule) as arrays, from MuJoCo's mj_geomDistance on the official model and capsule_distances_m."""
    from wbdata.retarget.collision import excluded_body_pairs

    description = g1()
    caps = g1_collision_capsules()
    model = build_model(description, official_dir=official)
    data = mujoco.MjData(model)
    excluded = excluded_body_pairs(model)
    links = caps.links
    body = {link: model.body(link).id for link in links}
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    geoms = {link: np.flatnonzero(colliding & (model.geom_bodyid == body[link])).tolist() for link in links}
    pairs = [
        (i, j)
        for i in range(len(links))
        for j in range(i + 1, len(links))
        if not excluded[body[links[i]], body[links[j]]]
    ]
    ca, cb = [], []
    for i, j in pairs:
        for a in caps.capsules_of(links[i]):
            for b in caps.capsules_of(links[j]):
                ca.append((i, a))
                cb.append((j, b))
    ca_link, ca_idx = np.array(ca).T
    cb_link, cb_idx = np.array(cb).T
    pair_of = np.array([pairs.index((i, j)) for i, j in zip(ca_link, cb_link)])
    single = np.array([len(caps.capsules_of(links[i])) == 1 == len(caps.capsules_of(links[j])) for i, j in pairs])
    root_pos, root_quat, joint_pos = random_configurations(description, samples, seed, mujoco_limits=True)
    mesh_d, cap_d, one = [], [], []
    for t in range(samples):
        data.qpos[:] = np.concatenate([root_pos[t], root_quat[t], joint_pos[t]])
        mujoco.mj_kinematics(model, data)
        pos, rot = _link_frames(model, data, links)
        a0 = pos[ca_link] + np.einsum("pij,pj->pi", rot[ca_link], caps.point_a_link_m[ca_idx])
        a1 = pos[ca_link] + np.einsum("pij,pj->pi", rot[ca_link], caps.point_b_link_m[ca_idx])
        b0 = pos[cb_link] + np.einsum("pij,pj->pi", rot[cb_link], caps.point_a_link_m[cb_idx])
        b1 = pos[cb_link] + np.einsum("pij,pj->pi", rot[cb_link], caps.point_b_link_m[cb_idx])
        d, _, _ = capsule_distances_m(a0, a1, caps.radius_m[ca_idx], b0, b1, caps.radius_m[cb_idx])
        per_pair = np.full(len(pairs), np.inf)
        np.minimum.at(per_pair, pair_of, d)
        for p in np.flatnonzero(per_pair < distmax_m):
            i, j = pairs[p]
            mesh = min(
                mujoco.mj_geomDistance(model, data, ga, gb, distmax_m + 0.05, None)
                for ga in geoms[links[i]]
                for gb in geoms[links[j]]
            )
            mesh_d.append(mesh)
            cap_d.append(per_pair[p])
            one.append(single[p])
    return np.array(mesh_d), np.array(cap_d), np.array(one)


def _agreement(official: str, samples: int):
    caps = g1_collision_capsules()
    check = load_yaml(caps.path)["mesh_distance_check"]
    mesh, cap, single = mesh_vs_capsule_distances(official, samples, check["seed"], caps.near_m)
    assert len(mesh) > 100, "too few near pairs to compare"
    # conservative: separated capsules imply separated meshes; never farther than the meshes (single capsules
    # also in depth: a capsule enclosing a convex hull overlaps at least as deep)
    assert np.all(cap[mesh < 0] < 0), "an official-mesh overlap that the capsules miss"
    held = (mesh >= 0) | single
    worst = np.max(cap[held] - mesh[held])
    assert worst <= 1e-6, f"a capsule distance {worst:.3g} m larger than the mesh distance"
    near = (mesh >= 0) & (mesh < caps.near_m)
    under = mesh[near] - cap[near]
    return float(under.max()), int(near.sum()), mesh, cap


def test_capsule_distances_agree_with_the_official_meshes(meshes):
    caps = g1_collision_capsules()
    worst, count, _, _ = _agreement(str(meshes.parent), 200)
    assert worst <= caps.max_underestimate_m, (worst, count)


@pytest.mark.slow
def test_capsule_distances_agree_with_the_official_meshes_at_the_stated_sample_count(meshes):
    caps = g1_collision_capsules()
    check = load_yaml(caps.path)["mesh_distance_check"]
    worst, count, _, _ = _agreement(str(meshes.parent), check["samples"])
    print(f"max underestimate {worst * 1e3:.2f} mm over {count} near pairs")
    assert worst <= caps.max_underestimate_m <= worst + 0.002, (worst, count)


@pytest.mark.slow
def test_the_file_is_what_the_tool_generates(meshes):
    tool = _fit_tool()
    caps = g1_collision_capsules()
    check = load_yaml(caps.path)["mesh_distance_check"]
    text = tool.generate(meshes.parent, check)
    assert text == open(caps.path, encoding="utf-8").read()


def test_the_packaged_hulls():
    hulls = g1_collision_hulls()
    description = g1()
    # one hull per official collision mesh, on the body it is fused into (the capsule file's bodies)
    fused = {"pelvis_contour_link": "pelvis", "logo_link": "torso_link", "head_link": "torso_link"}
    meshes = [(fused.get(link.name, link.name), g.mesh_file) for link in description.links for g in link.collisions]
    meshes = [(body, file) for body, file in meshes if file is not None]
    assert [(h.body, h.mesh_file) for h in hulls.hulls] == meshes
    assert set(hulls.bodies) <= set(g1_collision_capsules().links)
    assert len(hulls.hulls_of("torso_link")) == 3 and hulls.hulls_of("left_ankle_roll_link") == ()
    for hull in hulls.hulls:
        assert hull.vertices_link_m.shape[1:] == (3,) and 4 <= len(hull.vertices_link_m) <= 512
        assert not hull.vertices_link_m.flags.writeable and 0 < hull.margin_m <= 0.0025
    check = hulls.check
    assert 0 < check["check_median_m"] <= check["check_p95_m"] <= check["check_max_m"] <= check["check_tolerance_m"]


def test_bad_hull_files_name_the_array(tmp_path):
    with np.load(g1_collision_hulls().path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    path = tmp_path / "bad.npz"
    np.savez(path, **{k: v for k, v in arrays.items() if k != "excess_m"})
    with pytest.raises(SchemaError, match="excess_m.*missing"):
        load_collision_hulls(path)
    np.savez(path, **dict(arrays, vertex_offset=arrays["vertex_offset"][:-1]))
    with pytest.raises(SchemaError, match="vertex_offset"):
        load_collision_hulls(path)
    np.savez(path, **dict(arrays, excess_m=-arrays["excess_m"]))
    with pytest.raises(SchemaError, match="excess_m"):
        load_collision_hulls(path)
    path.write_bytes(b"not an npz")
    with pytest.raises(SchemaError, match="npz"):
        load_collision_hulls(path)


def _hull_tool():
    _fit_tool()  # the hull tool imports the capsule tool's mesh helpers
    spec = importlib.util.spec_from_file_location("fit_collision_hulls", REPO_TOOLS / "fit_collision_hulls.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("fit_collision_hulls", module)
    spec.loader.exec_module(module)
    return module


def test_hulls_enclose_the_official_hulls_within_their_margins(meshes):
    tool = _hull_tool()
    hulls = g1_collision_hulls()
    description = g1()
    for body, members in tool.rigid_bodies(description).items():
        official = tool.body_meshes(description, body, members, meshes)
        mine = hulls.hulls_of(body)
        assert [(h.link, h.mesh_file, h.mesh_sha256) for h in mine] == [(m, f, d) for m, f, d, _ in official]
        for hull, (_, _, _, reference) in zip(mine, official):
            planes = ConvexHull(hull.vertices_link_m).equations
            outside = reference.points[reference.vertices] @ planes[:, :3].T + planes[:, 3]
            assert outside.max() <= 0.0, f"{body} {hull.mesh_file}: an official hull vertex outside"
            excess = tool.distance_to_hull(hull.vertices_link_m, reference).max()
            assert excess <= hull.margin_m + 1e-9 and excess > 0.5 * hull.margin_m, (body, excess, hull.margin_m)


def _counted_geom_pairs(model: mujoco.MjModel) -> dict[tuple[int, int], list[tuple[int, int]]]:
    """(body a, body b) -> its colliding geom pairs, for the body pairs the self-collision check counts."""
    from wbdata.retarget.collision import excluded_body_pairs

    excluded = excluded_body_pairs(model)
    geoms = np.flatnonzero((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    out: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for i, a in enumerate(geoms):
        for b in geoms[i + 1 :]:
            ba, bb = sorted((int(model.geom_bodyid[a]), int(model.geom_bodyid[b])))
            if not excluded[ba, bb]:
                out.setdefault((ba, bb), []).append((int(a), int(b)))
    return out


def hull_vs_mesh_distances(official: str, samples: int, seed: int, near_m: float):
    """(official distance, embedded distance, margins of the two bodies' hulls) per (pose, counted body pair) whose
    official distance is below ``near_m``: MuJoCo's mj_geomDistance (exact for convex shapes) on the official model
    and on the embedded one, min over the pair's geoms."""
    description = g1()
    official_model = build_model(description, official_dir=official)
    embedded_model = build_model(description, official_dir=None)
    pairs, official_pairs = _counted_geom_pairs(embedded_model), _counted_geom_pairs(official_model)
    assert pairs.keys() == official_pairs.keys()
    hulls = g1_collision_hulls()
    margin = np.zeros(embedded_model.nbody)
    for hull in hulls.hulls:
        body = embedded_model.body(hull.body).id
        margin[body] = max(margin[body], hull.margin_m)
    reach = near_m + 2 * hulls.max_margin_m  # an official pair within near_m is within this on the hulls
    embedded_data, official_data = mujoco.MjData(embedded_model), mujoco.MjData(official_model)
    root_pos, root_quat, joint_pos = random_configurations(description, samples, seed, mujoco_limits=True)
    rows = []
    for t in range(samples):
        for model, data in ((embedded_model, embedded_data), (official_model, official_data)):
            data.qpos[:] = np.concatenate([root_pos[t], root_quat[t], joint_pos[t]])
            mujoco.mj_kinematics(model, data)
        for key, geoms in pairs.items():
            mine = min(mujoco.mj_geomDistance(embedded_model, embedded_data, a, b, reach, None) for a, b in geoms)
            if mine >= reach:
                continue
            theirs = min(
                mujoco.mj_geomDistance(official_model, official_data, a, b, reach, None) for a, b in official_pairs[key]
            )
            if theirs < near_m:
                rows.append((theirs, mine, margin[key[0]] + margin[key[1]]))
    return np.array(rows).T


@pytest.fixture(scope="module")
def hull_agreement(meshes):
    check = g1_collision_hulls().check
    return hull_vs_mesh_distances(
        str(meshes.parent), int(check["check_samples"]), int(check["check_seed"]), check["check_near_m"]
    )


def test_hull_distances_agree_with_the_official_meshes(hull_agreement):
    """At the file's stated sample count (2000 poses, ~2 s): never farther than the meshes (the hulls enclose them),
    at most the two margins and the stated tolerance nearer; no official overlap missed; the stated figures are
    what is measured."""
    check = g1_collision_hulls().check
    official, mine, margins = hull_agreement
    assert len(official) > 10000, "too few near pairs to compare"
    error = official - mine
    assert error.min() >= -1e-6, f"an embedded distance {-error.min():.3g} m larger than the official one"
    assert np.all(error <= margins + 1e-6)
    assert error.max() <= check["check_tolerance_m"]
    assert np.all(mine[official < 0] < 0), "an official overlap the embedded hulls miss"
    measured = {"check_median_m": np.median(error), "check_p95_m": np.percentile(error, 95), "check_max_m": error.max()}
    for key, value in measured.items():
        assert check[key] == pytest.approx(value, abs=5e-5), (key, value)


def test_coal_convex_matches_mujoco_on_the_hulls():
    """coal's GJK on coal_convex(vertices) and MuJoCo's mj_geomDistance on the same hulls agree (< 1e-5 m)."""
    import coal

    hulls = g1_collision_hulls()
    model = build_model(g1(), official_dir=None)
    data = mujoco.MjData(model)
    convex = {i: coal_convex(h.vertices_link_m) for i, h in enumerate(hulls.hulls)}
    geom_of = {
        i: model.geom(f"{h.body}_collision_hull_{hulls.hulls_of(h.body).index(h)}").id
        for i, h in enumerate(hulls.hulls)
    }
    pairs = [
        (hulls.hulls.index(hulls.hulls_of(a)[0]), hulls.hulls.index(hulls.hulls_of(b)[0]))
        for a, b in (
            ("left_wrist_yaw_link", "left_hip_roll_link"),
            ("right_wrist_pitch_link", "right_hip_pitch_link"),
            ("left_elbow_link", "torso_link"),
            ("left_knee_link", "right_knee_link"),
        )
    ]
    root_pos, root_quat, joint_pos = random_configurations(g1(), 200, seed=1, mujoco_limits=True)
    compared = 0
    for t in range(len(joint_pos)):
        data.qpos[:] = np.concatenate([root_pos[t], root_quat[t], joint_pos[t]])
        mujoco.mj_kinematics(model, data)
        for i, j in pairs:
            theirs = mujoco.mj_geomDistance(model, data, geom_of[i], geom_of[j], 0.1, None)
            if theirs >= 0.1:
                continue
            transforms = []
            for k in (i, j):
                body = model.body(hulls.hulls[k].body).id
                transforms.append(coal.Transform3s(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy()))
            request, result = coal.DistanceRequest(), coal.DistanceResult()
            mine = coal.distance(convex[i], transforms[0], convex[j], transforms[1], request, result)
            assert mine == pytest.approx(theirs, abs=1e-5), (hulls.hulls[i].body, hulls.hulls[j].body, t)
            compared += 1
    assert compared > 50


@pytest.mark.slow
def test_the_hull_file_is_what_the_tool_generates(meshes):
    tool = _hull_tool()
    hulls = g1_collision_hulls()
    with np.load(hulls.path, allow_pickle=False) as npz:
        stored = {k: npz[k] for k in npz.files}
    check = {k: stored[k].item() for k in tool.DEFAULT_CHECK}
    assert tool.same(tool.generate(meshes.parent, check, verbose=False), stored)
