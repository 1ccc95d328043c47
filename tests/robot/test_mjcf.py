"""The MjSpec-built MuJoCo model: the official MJCF's joint ranges and force limits, FK equal to pinocchio's."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbdata.robot import g1
from wbdata.robot.mjcf import build_model
from wbdata.robot.model import build_pinocchio_model, pinocchio_configuration

from .helpers import VARIANTS, official_mjcf_model, random_configurations


def printed(value: float) -> float:
    """A value as the official MJCF prints it (MuJoCo's XML writer: %g, 6 significant digits)."""
    return float(f"{value:.6g}")


def names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) for i in range(count)]


@pytest.fixture
def ours(description, monkeypatch):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    return build_model(description)


@pytest.fixture
def official(official_dir, hands):
    return official_mjcf_model(official_dir / f"{VARIANTS[hands]}.xml")


def test_joint_ranges_and_force_limits_match_the_official_mjcf(ours, official):
    """Exactly the official numbers as printed (6 significant digits); joint order (qpos layout) identical."""
    joint_names = names(ours, mujoco.mjtObj.mjOBJ_JOINT, ours.njnt)
    assert joint_names == names(official, mujoco.mjtObj.mjOBJ_JOINT, official.njnt)
    assert ours.nq == official.nq and ours.jnt_type.tolist() == official.jnt_type.tolist()
    hinge = ours.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    np.testing.assert_array_equal(np.vectorize(printed)(ours.jnt_range[hinge]), official.jnt_range[hinge])
    np.testing.assert_array_equal(ours.jnt_actfrcrange[hinge], official.jnt_actfrcrange[hinge])
    np.testing.assert_array_equal(ours.jnt_limited, official.jnt_limited)
    np.testing.assert_array_equal(ours.jnt_actfrclimited[hinge], official.jnt_actfrclimited[hinge])
    np.testing.assert_array_equal(ours.jnt_axis, official.jnt_axis)


def test_actuators_follow_the_actuated_joint_order(ours, official, description):
    assert names(ours, mujoco.mjtObj.mjOBJ_ACTUATOR, ours.nu) == list(description.actuated_joint_names)
    # The official MJCF lists the same motors (its right Dex3 hand: index before middle; ours: joint order).
    assert sorted(names(ours, mujoco.mjtObj.mjOBJ_ACTUATOR, ours.nu)) == sorted(
        names(official, mujoco.mjtObj.mjOBJ_ACTUATOR, official.nu)
    )


def test_mass_and_foot_spheres_match_the_official_mjcf(ours, official):
    # Total mass: the official file prints each (fused) body mass with 6 significant digits.
    assert ours.body_mass.sum() == pytest.approx(official.body_mass.sum(), rel=1e-5)
    for side in ("left", "right"):
        body = f"{side}_ankle_roll_link"
        spheres = []
        for model in (ours, official):
            ids = [
                g
                for g in range(model.ngeom)
                if model.geom_bodyid[g] == model.body(body).id and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
            ]
            spheres.append(np.c_[model.geom_pos[ids], model.geom_size[ids, :1]])
        np.testing.assert_array_equal(spheres[0], spheres[1])


def test_body_placements_match_the_official_mjcf_to_its_printing_precision(ours, official, description):
    """The official MJCF's positions/quaternions are 6-digit prints of the URDF's, so it agrees to ~1e-5 only."""
    pos, quat, q = random_configurations(description, 20, seed=5, mujoco_limits=True)
    datas = [mujoco.MjData(m) for m in (ours, official)]
    common = [n for n in names(official, mujoco.mjtObj.mjOBJ_BODY, official.nbody)[1:]]
    for t in range(len(q)):
        for model, data in zip((ours, official), datas):
            data.qpos[:] = np.r_[pos[t], quat[t], q[t]]
            mujoco.mj_kinematics(model, data)
        for name in common:
            np.testing.assert_allclose(datas[0].body(name).xpos, datas[1].body(name).xpos, atol=5e-5, err_msg=name)
            np.testing.assert_allclose(datas[0].body(name).xmat, datas[1].body(name).xmat, atol=5e-5, err_msg=name)


def test_forward_kinematics_matches_pinocchio(ours, description):
    """mj_kinematics of every body and site equals pinocchio's frame placement within 1e-9 (observed ~1e-15)."""
    model = build_pinocchio_model(description)
    pdata, mdata = model.createData(), mujoco.MjData(ours)
    pos, quat, q = random_configurations(description, 100, seed=11, mujoco_limits=True)
    bodies = names(ours, mujoco.mjtObj.mjOBJ_BODY, ours.nbody)[1:]
    sites = names(ours, mujoco.mjtObj.mjOBJ_SITE, ours.nsite)
    moving = {description.root_link} | {j.child for j in description.joints if j.type == "revolute"}
    assert set(bodies) == moving and set(sites) == set(description.frame_names) - moving
    body_frames = [model.getFrameId(n, pin.BODY) for n in bodies]
    site_frames = [model.getFrameId(n, pin.BODY) for n in sites]
    worst = 0.0
    for t, configuration in enumerate(pinocchio_configuration(model, description, pos, quat, q)):
        mdata.qpos[:] = np.r_[pos[t], quat[t], q[t]]
        mujoco.mj_kinematics(ours, mdata)
        pin.framesForwardKinematics(model, pdata, configuration)
        for frames, xpos, xmat in (
            (body_frames, mdata.xpos[1:], mdata.xmat[1:]),
            (site_frames, mdata.site_xpos, mdata.site_xmat),
        ):
            for f, frame_id in enumerate(frames):
                placement = pdata.oMf[frame_id]
                worst = max(
                    worst,
                    np.abs(placement.translation - xpos[f]).max(),
                    np.abs(placement.rotation.ravel() - xmat[f]).max(),
                )
    assert worst <= 1e-9


def _body_inertia(model: mujoco.MjModel, body: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass kg, com (3,) m, inertia tensor (3, 3) about the com) of a body, in its body frame."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    return model.body_mass[body], model.body_ipos[body], rot @ np.diag(model.body_inertia[body]) @ rot.T


def test_body_inertias_equal_pinocchios_merged_joint_inertias(ours, description):
    """Each body carries its link plus the fused fixed links, exactly as pinocchio merges them into a joint."""
    model = build_pinocchio_model(description)
    for body in range(1, ours.nbody):
        name = ours.body(body).name
        joint = 1 if name == description.root_link else model.getJointId(ours.joint(ours.body_jntadr[body]).name)
        mass, com, tensor = _body_inertia(ours, body)
        inertia = model.inertias[joint]
        assert mass == pytest.approx(inertia.mass, rel=1e-14, abs=0.0), name
        np.testing.assert_allclose(com, inertia.lever, rtol=0, atol=1e-14, err_msg=name)
        np.testing.assert_allclose(tensor, inertia.inertia, rtol=0, atol=1e-14, err_msg=name)


def test_body_inertias_match_the_official_mjcf(ours, official):
    """To the official file's 6 printed digits, except that it books pelvis_contour_link's 1 g (fixed to the pelvis
    in the URDF) on the torso; ours follows the URDF (as pinocchio does)."""
    assert names(ours, mujoco.mjtObj.mjOBJ_BODY, ours.nbody) == names(
        official, mujoco.mjtObj.mjOBJ_BODY, official.nbody
    )
    contour_kg = 0.001
    for body in range(1, ours.nbody):
        name = ours.body(body).name
        (m0, c0, i0), (m1, c1, i1) = _body_inertia(ours, body), _body_inertia(official, body)
        if name in ("pelvis", "torso_link"):
            assert m0 - m1 == pytest.approx(contour_kg if name == "pelvis" else -contour_kg, abs=1e-9)
            com_m, relative = 1e-4, 1e-3  # 1 g at ~8 cm moves the com by ~2e-5 m and the inertia by ~0.06 %
        else:
            assert m0 == pytest.approx(m1, rel=5e-6), name
            com_m, relative = 1e-5, 1e-5
        np.testing.assert_allclose(c0, c1, rtol=0, atol=com_m, err_msg=name)
        np.testing.assert_allclose(i0, i1, rtol=0, atol=relative * np.abs(i1).max(), err_msg=name)


def test_start_pose_and_meshes(official_dir, monkeypatch):
    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    plain = build_model(g1())
    np.testing.assert_array_equal(plain.qpos0[:7], [0.0, 0.0, 0.793, 1.0, 0.0, 0.0, 0.0])
    assert not np.any(plain.geom_group == 1)  # no visual meshes; the meshes are the embedded collision hulls
    monkeypatch.setenv("WBDATA_ROBOTS", str(official_dir))
    meshed = build_model(g1())
    collision = (meshed.geom_contype != 0) & (meshed.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    visual = (meshed.geom_group == 1) & (meshed.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    assert meshed.nmesh > 0 and collision.sum() > 0 and visual.sum() > 0
    assert np.all(meshed.geom_conaffinity[visual] == 0)
    np.testing.assert_array_equal(meshed.body_mass, plain.body_mass)  # meshes add no mass


def test_without_the_official_directory_the_embedded_hulls_collide(description, monkeypatch):
    """Each body with hulls collides exactly them (meshes from the stored vertices, in the body frame), beside the
    description's primitive shapes (shoulder cylinders, foot spheres, Dex3 thumb boxes); no official mesh."""
    from wbdata.robot.collision_geometry import g1_collision_hulls

    monkeypatch.delenv("WBDATA_ROBOTS", raising=False)
    model = build_model(description)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hulls = g1_collision_hulls()
    assert model.nmesh == len(hulls)
    for body_name in hulls.bodies:
        mine = hulls.hulls_of(body_name)
        geoms = [g for g in range(model.ngeom) if model.geom(g).name.startswith(f"{body_name}_collision_hull_")]
        assert len(geoms) == len(mine), body_name
        body = model.body(body_name)
        rot = data.xmat[body.id].reshape(3, 3)
        for g, hull in zip(geoms, mine):
            assert model.geom_bodyid[g] == body.id and model.geom_contype[g] == 1
            mesh = model.geom_dataid[g]
            start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            # MuJoCo stores mesh vertices in the geom frame (centred, aligned): back to the world, then the body frame
            local = model.mesh_vert[start : start + count].astype(np.float64)
            world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
            in_body = (world - data.xpos[body.id]) @ rot
            expected = np.sort(hull.vertices_link_m.astype(np.float32).astype(np.float64), axis=0)
            np.testing.assert_allclose(np.sort(in_body, axis=0), expected, atol=1e-6)
    for link in description.links:
        for geom in link.collisions:
            if geom.type != "mesh":
                assert any(model.geom(g).name.startswith(f"{link.name}_collision_") for g in range(model.ngeom))


def test_a_shape_without_its_size_is_refused_naming_it(description):
    """A description built in code (past the file contract, which requires the size of each shape type) that gives
    a sphere no radius fails naming the geom, instead of a MuJoCo error about ``None``."""
    import dataclasses

    from wbdata.robot.description import Geometry
    from wbdata.robot.mjcf import build_spec

    link = description.links[0]
    broken = dataclasses.replace(link, collisions=(Geometry(type="sphere"),) + link.collisions)
    links = (broken,) + description.links[1:]
    with pytest.raises(ValueError, match=rf"{link.name}_collision_0: radius_m is missing"):
        build_spec(dataclasses.replace(description, links=links), embedded_geometry=True)
