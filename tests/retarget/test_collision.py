"""Self-collision check (MuJoCo on the official collision meshes, or on the embedded hulls by default): known
colliding and free poses, exclusions, the embedded hulls never missing a mesh overlap."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tests.shared_data import official_g1
from wbdata.retarget.collision import (
    EMBEDDED_HULLS,
    OFFICIAL_MESHES,
    SelfCollisionChecker,
    self_collision_checker,
)
from wbdata.robot import g1

from ..robot.helpers import OFFICIAL

NAMES = g1().actuated_joint_names


@pytest.fixture(scope="module")
def checker() -> SelfCollisionChecker:
    official_g1("meshes", what="official G1 meshes")
    return self_collision_checker(OFFICIAL)


def pose(**joints: float) -> np.ndarray:
    q = np.zeros(29)
    for name, value in joints.items():
        q[NAMES.index(f"{name}_joint")] = value
    return q


def check(checker, *poses: np.ndarray, stride: int = 1):
    q = np.stack(poses)
    root_pos = np.tile([0.0, 0.0, 0.793], (len(q), 1))
    root_quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(q), 1))
    return checker.penetration(root_pos, root_quat, q, stride=stride)


def test_zero_pose_is_free(checker):
    result = check(checker, np.zeros(29))
    assert result.depth_m[0] == 0.0 and result.pair[0] is None


def test_arms_crossed_through_the_torso_collide(checker):
    # shoulder roll 0.6 rad inwards (and arms crossing in front) sweeps the upper arms into the torso
    inward = pose(left_shoulder_roll=-0.6, right_shoulder_roll=0.6)
    crossed = pose(
        left_shoulder_pitch=-0.3,
        left_shoulder_roll=-1.0,
        left_elbow=1.0,
        right_shoulder_pitch=-0.3,
        right_shoulder_roll=1.0,
        right_elbow=1.0,
    )
    result = check(checker, inward, crossed)
    assert np.all(result.depth_m > 0.05)  # several centimetres deep
    assert all("torso_link" in pair or "elbow" in "".join(pair) for pair in result.pair)
    assert result.frames_deeper_than(0.01).all()


def test_leg_crossing_through_the_other_leg_collides(checker):
    result = check(checker, pose(left_hip_roll=-0.5, right_hip_roll=0.5, left_knee=0.3, right_knee=0.3))
    assert result.depth_m[0] > 0.01
    assert result.pair[0][0].startswith("left_") and result.pair[0][1].startswith("right_")


def test_adjacent_bodies_are_excluded(checker):
    body = {name: i for i, name in enumerate(checker.body_names)}
    assert checker.excluded[body["torso_link"], body["pelvis"]]  # waist links between them carry no geometry
    assert checker.excluded[body["left_knee_link"], body["left_hip_yaw_link"]]  # parent-child
    assert not checker.excluded[body["left_knee_link"], body["right_knee_link"]]
    assert not checker.excluded[body["left_elbow_link"], body["torso_link"]]


def test_stride_and_every_frame(checker):
    frames = [np.zeros(29), pose(left_shoulder_roll=-0.6)] * 5
    every = check(checker, *frames)
    np.testing.assert_array_equal(every.depth_m > 0.01, [False, True] * 5)
    assert every.pair_counts(0.01) == {"left_shoulder_yaw_link|torso_link": 5}
    sparse = check(checker, *frames, stride=3)
    np.testing.assert_array_equal(sparse.frame_indices, [0, 3, 6, 9])
    np.testing.assert_array_equal(sparse.depth_m, every.depth_m[[0, 3, 6, 9]])


@pytest.fixture(scope="module")
def embedded() -> SelfCollisionChecker:
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("WBDATA_ROBOTS", raising=False)
        return SelfCollisionChecker()


def test_without_meshes_the_check_runs_on_the_embedded_hulls(monkeypatch, embedded):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    assert self_collision_checker().geometry == EMBEDDED_HULLS == embedded.geometry
    assert embedded.model.nmesh > 0 and "embedded convex hulls" in embedded.note
    # the standing pose is free; the known colliding poses collide
    assert check(embedded, np.zeros(29)).pair[0] is None
    inward = pose(left_shoulder_roll=-0.6, right_shoulder_roll=0.6)
    legs = pose(left_hip_roll=-0.5, right_hip_roll=0.5, left_knee=0.3, right_knee=0.3)
    result = check(embedded, inward, legs)
    assert np.all(result.depth_m > 0.01)
    assert "torso_link" in result.pair[0] and result.pair[1][0].startswith("left_")


def _zero_pose_contacts(checker: SelfCollisionChecker) -> int:
    """Contacts of counted body pairs in the zero pose."""
    data = mujoco.MjData(checker.model)
    mujoco.mj_kinematics(checker.model, data)
    mujoco.mj_collision(checker.model, data)
    bodies = checker.model.geom_bodyid[data.contact.geom[: data.ncon]]
    return int(np.sum(~checker.excluded[bodies[:, 0], bodies[:, 1]]))


def test_the_embedded_hulls_never_miss_a_mesh_overlap(checker, embedded):
    """No counted pair touches in the zero pose (meshes or hulls); over seeded random poses within the joint ranges,
    every frame the meshes find penetrating the hulls find penetrating at least as deep, and at most the two hull
    margins deeper (the hulls enclose the official hulls)."""
    from wbdata.robot.collision_geometry import g1_collision_hulls

    from ..robot.helpers import random_configurations

    assert checker.geometry == OFFICIAL_MESHES and _zero_pose_contacts(checker) == 0 == _zero_pose_contacts(embedded)
    pos, quat, q = random_configurations(g1(), 300, seed=3, mujoco_limits=True)
    meshes = checker.penetration(pos, quat, q)
    hulls = embedded.penetration(pos, quat, q)
    deep = meshes.depth_m > 0.001
    assert deep.sum() > 50
    # MuJoCo's contact depth agrees with the exact distance to < 1 mm (measured: 0.6 mm max), hence the 1 mm slack
    assert np.all(hulls.depth_m[deep] >= meshes.depth_m[deep] - 1e-3)
    assert np.all(hulls.depth_m <= meshes.depth_m + 2 * g1_collision_hulls().max_margin_m + 1e-3)


def _coal_hulls(meshes, files, *, hull: bool):
    import coal

    out = {}
    for link, file in files.items():
        bvh = coal.MeshLoader().load(str(meshes / file))
        if hull:
            bvh.buildConvexHull(True, "Qt")  # qhull: the convex hull MuJoCo collides too
        else:
            bvh.buildConvexRepresentation(False)  # the mesh's own points and faces, NOT a hull
        out[link] = bvh.convex
    return out


def test_coal_and_mujoco_agree_on_hull_distances_only_with_a_real_hull(checker):
    """The placo/MuJoCo disagreement (e.g. +5 mm vs -9.5 mm): coal's ``buildConvexRepresentation`` wraps ALL mesh
    vertices with the mesh's own non-convex faces as a Convex, and GJK's hill-climbing support on that adjacency stops
    at local maxima: coal sees a smaller shape (overlaps missed, distances too large). ``buildConvexHull`` (qhull)
    gives the hull MuJoCo collides, and the two agree to < 1e-5 m."""
    import coal

    meshes = official_g1("meshes", what="official G1 meshes")
    files = {
        "torso_link": "torso_link_rev_1_0.STL",
        "left_hip_yaw_link": "left_hip_yaw_link.STL",
        "left_wrist_yaw_link": "left_wrist_yaw_link.STL",
        "left_hip_roll_link": "left_hip_roll_link.STL",
        "left_shoulder_yaw_link": "left_shoulder_yaw_link.STL",
    }
    pairs = [("left_hip_yaw_link", "torso_link"), ("left_wrist_yaw_link", "left_hip_roll_link")]
    pairs += [("left_shoulder_yaw_link", "torso_link")]
    hulls, raw = _coal_hulls(meshes, files, hull=True), _coal_hulls(meshes, files, hull=False)
    model, data = checker.model, checker.data
    geom = {link: [g for g in range(model.ngeom) if model.geom(g).name == f"{link}_collision_0"][0] for link in files}
    from ..robot.helpers import random_configurations

    pos, quat, q = random_configurations(g1(), 40, seed=0, mujoco_limits=True)
    worst_hull, worst_raw = 0.0, 0.0
    request = coal.DistanceRequest()
    for t in range(len(q)):
        data.qpos[:] = np.concatenate([pos[t], quat[t], q[t]])
        mujoco.mj_kinematics(model, data)

        def placement(link):
            body = model.body(link).id
            return coal.Transform3s(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy())

        for a, b in pairs:
            mj = mujoco.mj_geomDistance(model, data, geom[a], geom[b], 1.0, None)
            if mj > 0.05:
                continue
            for shapes, name in ((hulls, "hull"), (raw, "raw")):
                result = coal.DistanceResult()
                d = coal.distance(shapes[a], placement(a), shapes[b], placement(b), request, result)
                if name == "hull":
                    worst_hull = max(worst_hull, abs(d - mj))
                else:
                    worst_raw = max(worst_raw, abs(d - mj))
    assert worst_hull < 1e-5, worst_hull
    assert worst_raw > 0.01, worst_raw  # the old buildConvexRepresentation path: centimetres off
