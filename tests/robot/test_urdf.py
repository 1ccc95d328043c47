"""The generated URDF equals Unitree's official URDF as pinocchio sees it, and loads in placo, with or without meshes."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import placo
import pytest

from wbdata.robot import g1
from wbdata.robot.model import build_pinocchio_model
from wbdata.robot.urdf import resolve_mesh_dir, urdf_path, urdf_text

from .helpers import VARIANTS


@pytest.fixture
def models(official_dir, description, hands):
    """(ours, official) pinocchio models with a free-flyer root."""
    official = pin.buildModelFromUrdf(str(official_dir / f"{VARIANTS[hands]}.urdf"), pin.JointModelFreeFlyer())
    return build_pinocchio_model(description), official


def test_same_joints_limits_and_inertias(models, description):
    ours, official = models
    assert list(ours.names) == list(official.names) and ours.nq == official.nq
    assert set(ours.names[2:]) == set(description.actuated_joint_names)
    # The same doubles, not just close ones: the description holds the official numbers exactly.
    for name in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit", "effortLimit"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(official, name), err_msg=name)
    for i in range(official.njoints):
        np.testing.assert_array_equal(ours.jointPlacements[i].homogeneous, official.jointPlacements[i].homogeneous)
        np.testing.assert_array_equal(
            ours.inertias[i].toDynamicParameters(), official.inertias[i].toDynamicParameters(), err_msg=ours.names[i]
        )
    assert pin.computeTotalMass(ours) == pytest.approx(pin.computeTotalMass(official), rel=1e-15)


def test_same_frames_with_the_same_masses(models, description):
    ours, official = models
    ours_frames = {f.name: f for f in ours.frames}
    for frame in official.frames:
        mine = ours_frames[frame.name]
        assert (mine.type, ours.names[mine.parentJoint]) == (frame.type, official.names[frame.parentJoint])
        np.testing.assert_array_equal(mine.placement.homogeneous, frame.placement.homogeneous)
        np.testing.assert_array_equal(mine.inertia.toDynamicParameters(), frame.inertia.toDynamicParameters())
    # Ours adds exactly the extra frames (a body frame and its fixed joint each).
    extra = set(ours_frames) - {f.name for f in official.frames}
    assert extra == {n for f in description.extra_frames for n in (f.name, f"{f.name}_joint")}


def test_every_frame_placement_matches_over_random_configurations(models, description):
    ours, official = models
    ours_data, official_data = ours.createData(), official.createData()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(100):
        q = pin.randomConfiguration(official)  # joints uniform within the URDF limits
        q[:3] = rng.uniform(-2.0, 2.0, 3)
        pin.framesForwardKinematics(official, official_data, q)
        pin.framesForwardKinematics(ours, ours_data, q)  # same joint order (checked above)
        for i, frame in enumerate(official.frames):
            a, b = official_data.oMf[i], ours_data.oMf[ours.getFrameId(frame.name, frame.type)]
            worst = max(worst, np.abs(a.translation - b.translation).max(), np.abs(a.rotation - b.rotation).max())
    assert worst <= 1e-9


def test_geometry_primitives_by_default_and_none_on_request(monkeypatch):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    text = urdf_text(g1())
    assert text.count("<sphere ") == 8 and text.count("<cylinder ") == 4 and "<mesh" not in text
    assert urdf_text(g1("dex3")).count("<box ") == 2
    bare = urdf_text(g1(), geometry=False)
    assert "<visual>" not in bare and "<collision>" not in bare


def test_mesh_geometry_from_the_official_directory(official_dir, monkeypatch, tmp_path):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    text = urdf_text(g1(), official_dir=official_dir)
    meshes = re.findall(r'<mesh filename="([^"]+)"/>', text)
    official_urdf = (official_dir / f"{VARIANTS[None]}.urdf").read_text()
    assert len(meshes) == official_urdf.count("<mesh ")
    assert all(
        p.startswith(str(official_dir.resolve())) and (official_dir / "meshes" / p.split("/")[-1]).is_file()
        for p in meshes
    )
    # The environment variable may name the G1 directory or a directory of robots holding unitree_g1/.
    monkeypatch.setenv("WBDATA_ROBOTS", str(official_dir.parent))
    assert resolve_mesh_dir() == (official_dir / "meshes").resolve() and urdf_text(g1()) == text
    monkeypatch.setenv("WBDATA_ROBOTS", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="no meshes/"):
        urdf_text(g1())
    (tmp_path / "meshes").mkdir()
    with pytest.raises(FileNotFoundError, match="pelvis.STL"):
        urdf_text(g1())


def test_urdf_path_is_content_addressed(tmp_path, monkeypatch):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    first = urdf_path(g1(), cache_dir=tmp_path)
    assert first.is_absolute() and first.read_text() == urdf_text(g1())
    assert urdf_path(g1(), cache_dir=tmp_path) == first
    other = urdf_path(g1("dex3"), cache_dir=tmp_path)
    assert other != first and sorted(tmp_path.iterdir()) == sorted([first, other])  # no temporary files left


def test_placo_loads_the_generated_urdf(tmp_path, monkeypatch, description):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    robot = placo.RobotWrapper(str(urdf_path(description, cache_dir=tmp_path)))
    assert set(robot.joint_names()) == set(description.actuated_joint_names)
    # Placo's neutral pose puts the root at the origin: the toe frame sits 0.1 m ahead of the ankle roll link.
    toe, ankle = robot.get_T_world_frame("left_toe_link"), robot.get_T_world_frame("left_ankle_roll_link")
    np.testing.assert_allclose(np.linalg.inv(ankle) @ toe[:, 3], [0.1, 0.0, -0.02, 1.0], atol=1e-12)


@pytest.mark.slow
def test_placo_and_pinocchio_load_the_mesh_geometry(official_dir, tmp_path):
    """Slow (loads ~40 STL meshes): with the official directory both tools get every mesh and primitive."""
    path = urdf_path(g1(), official_dir=official_dir, cache_dir=tmp_path)
    robot = placo.RobotWrapper(str(path))
    assert set(robot.joint_names()) == set(g1().actuated_joint_names)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION)
    expected = sum(len(link.collisions) for link in g1().links)
    assert collision.ngeoms == expected
