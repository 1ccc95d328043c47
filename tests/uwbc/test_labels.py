"""Known-answer tests of the labeller (wbdata/uwbc/labels.py) on analytic trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.rotations import matrix_to_quat_wxyz, quat_multiply_wxyz
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.labels import label_motion
from wbdata.uwbc.profiles import load_profiles
from wbdata.uwbc.spec import default_spec

from .helpers import FPS, motion, random_joint_motion, rotation_zyx, walk

SPEC = default_spec()
ALL = load_profiles("sonic,amo,gear_wbc,homie")


def slot(name: str) -> int:
    return SPEC.slot_names.index(name)


def col(labels, name):
    return labels.uwbc[:, slot(name)].astype(np.float64)


@pytest.mark.parametrize("travel_dir, heading", [(0.7, 0.7), (0.7, 0.2), (-2.5, 1.0), (3.0, -3.0)])
def test_constant_velocity_walk_gives_exact_heading_frame_velocity(travel_dir, heading):
    speed = 0.4
    labels = label_motion(walk(speed_m_s=speed, travel_dir_rad=travel_dir, heading_rad=heading), ALL)
    rel = travel_dir - heading
    np.testing.assert_allclose(col(labels, "base_lin_vel.x"), speed * np.cos(rel), atol=1e-6)
    np.testing.assert_allclose(col(labels, "base_lin_vel.y"), speed * np.sin(rel), atol=1e-6)
    np.testing.assert_allclose(col(labels, "base_lin_vel.z"), 0.0, atol=1e-6)
    np.testing.assert_allclose(labels.uwbc[:, 3:6], 0.0, atol=1e-6)  # no rotation
    # heading measured in E (the first frame's heading): 0 throughout
    np.testing.assert_allclose(labels.uwbc[:, 6:8], [[0.0, 1.0]] * labels.num_frames, atol=1e-6)
    # planar position in E: the travelled distance along the travel direction, seen from the initial heading
    t = np.arange(labels.num_frames) / FPS
    np.testing.assert_allclose(col(labels, "pelvis_xy.x"), speed * t * np.cos(rel), atol=1e-5)
    np.testing.assert_allclose(col(labels, "pelvis_xy.y"), speed * t * np.sin(rel), atol=1e-5)
    np.testing.assert_allclose(col(labels, "pelvis_height.z"), 0.78, atol=1e-6)
    assert labels.uwbc_valid[:, :46].all()


def test_walking_while_turning_gives_yaw_rate_and_heading_in_episode_frame():
    yaw_rate = 0.6
    labels = label_motion(walk(yaw_rate_rad_s=yaw_rate, heading_rad=2.0, pitch_rad=0.1, roll_rad=-0.05), ALL)
    t = np.arange(labels.num_frames) / FPS
    np.testing.assert_allclose(col(labels, "base_ang_vel.z"), yaw_rate, atol=1e-5)
    np.testing.assert_allclose(labels.uwbc[:, 3:5], 0.0, atol=1e-5)
    np.testing.assert_allclose(col(labels, "heading.sin"), np.sin(yaw_rate * t), atol=1e-6)
    np.testing.assert_allclose(col(labels, "heading.cos"), np.cos(yaw_rate * t), atol=1e-6)
    np.testing.assert_allclose(col(labels, "pelvis_tilt.roll"), -0.05, atol=1e-6)
    np.testing.assert_allclose(col(labels, "pelvis_tilt.pitch"), 0.1, atol=1e-6)


def test_body_frame_rotation_gives_exact_angular_velocity_in_heading_frame():
    """A constant body-frame angular velocity w_b: omega_H = (R_H^T R) w_b at every frame, ends included."""
    n, w_b = 100, np.array([0.3, -0.2, 0.5])
    from wbdata.rotations import axis_angle_to_matrix

    t = np.arange(n) / FPS
    r0 = rotation_zyx(0.4, 0.2, 0.1)[None]
    rot = r0 @ axis_angle_to_matrix(w_b[None] * t[:, None])
    labels = label_motion(motion(np.zeros((n, 3)) + [0, 0, 0.7], rot), ALL)
    psi = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    c, s = np.cos(psi), np.sin(psi)
    rz_t = np.stack([np.stack([c, s, 0 * c], 1), np.stack([-s, c, 0 * c], 1), np.tile([0.0, 0, 1], (n, 1))], 1)
    expected = np.einsum("tij,tjk,k->ti", rz_t, rot, w_b)
    np.testing.assert_allclose(labels.uwbc[:, 3:6], expected, atol=1e-5)


def test_turning_in_place_sets_turning_flag_and_not_stand_flag():
    labels = label_motion(walk(speed_m_s=0.0, yaw_rate_rad_s=0.8), ALL)
    for name in ("amo", "gear_wbc"):
        res, _ = labels.uwbc_for(name)
        assert (res[:, slot("turning_flag")] == 1).all(), name
        assert (res[:, slot("stand_flag")] == 0).all(), name
    np.testing.assert_allclose(col(labels, "base_ang_vel.z"), 0.8, atol=1e-5)
    assert (labels.uwbc[:, slot("locomotion_mode")] == SPEC.residual("locomotion_mode").codes["idle"]).all()


def test_standing_sets_stand_flag_and_idle_mode():
    labels = label_motion(walk(speed_m_s=0.0), ALL)
    for name in ("amo", "gear_wbc"):
        res, valid = labels.uwbc_for(name)
        # stand_flag: AMO and GEAR decide standing themselves (derived_by_controller); no profile consumes it
        assert (res[:, slot("stand_flag")] == 0).all() and not valid[:, slot("stand_flag")].any()
        assert (res[:, slot("turning_flag")] == 0).all()
    assert (labels.uwbc[:, slot("locomotion_mode")] == 0).all()
    assert (labels.uwbc[:, slot("upper_body_override")] == 1).all()  # SONIC profile constant


def test_walking_clears_both_flags_and_sets_walk_mode():
    labels = label_motion(walk(speed_m_s=0.4), ALL)
    assert (labels.uwbc[:, 46:48] == 0).all()
    assert (labels.uwbc[:, slot("locomotion_mode")] == SPEC.residual("locomotion_mode").codes["walk"]).all()


def test_residuals_use_each_profiles_own_thresholds():
    """Turning in place at 0.15 rad/s: below AMO's turning threshold (0.2), above GEAR's (0.1)."""
    labels = label_motion(walk(speed_m_s=0.0, yaw_rate_rad_s=0.15), load_profiles("amo,gear_wbc"))
    assert (labels.residuals["amo"][:, 0] == 0).all()
    assert (labels.residuals["gear_wbc"][:, 0] == 1).all()
    assert labels.residual_source == {"turning_flag": "amo"}
    assert (labels.uwbc[:, slot("turning_flag")] == 0).all()  # the first consumer's derivation
    assert (labels.uwbc_for("gear_wbc")[0][:, slot("turning_flag")] == 1).all()


@pytest.mark.parametrize(
    "height, pitch, speed, mode",
    [
        (0.78, 0.0, 2.2, "run"),
        (0.55, 0.0, 0.0, "squat"),
        (0.35, 0.0, 0.0, "kneel"),
        (0.5, 1.3, 0.3, "crawl"),
        (0.5, 1.0, 0.3, "squat"),
    ],
)
def test_locomotion_mode_rules(height, pitch, speed, mode):
    labels = label_motion(walk(speed_m_s=speed, height_m=height, pitch_rad=pitch), load_profiles("sonic"))
    assert (labels.uwbc[:, slot("locomotion_mode")] == SPEC.residual("locomotion_mode").codes[mode]).all()


def test_torso_orientation_equals_pinocchio_fk_relative_to_pelvis():
    import pinocchio as pin

    from wbdata.robot import g1
    from wbdata.robot.model import build_pinocchio_model, pinocchio_configuration

    m = random_joint_motion(num_frames=40, seed=3)
    # large waist angles (beyond the G1 limits on purpose: the rotations must still compose exactly)
    q = m.joint_pos_rad.copy()
    q[:, 12:15] = np.random.default_rng(1).uniform(-1.2, 1.2, size=(40, 3))
    m = m.replace(joint_pos_rad=q)
    labels = label_motion(m, ALL)
    description = g1()
    model = build_pinocchio_model(description)
    data = model.createData()
    configs = pinocchio_configuration(model, description, m.root_pos_world_m, m.root_quat_world_wxyz, q)
    pelvis, torso = model.getFrameId("pelvis"), model.getFrameId("torso_link")
    for t, config in enumerate(configs):
        pin.framesForwardKinematics(model, data, config)
        rel = data.oMf[pelvis].rotation.T @ data.oMf[torso].rotation
        expected = np.array([np.arctan2(rel[2, 1], rel[2, 2]), np.arcsin(-rel[2, 0]), np.arctan2(rel[1, 0], rel[0, 0])])
        np.testing.assert_allclose(labels.uwbc[t, 13:16], expected, atol=2e-6)


def test_single_waist_joint_gives_that_angle():
    q = np.zeros((10, 29))
    q[:, 14] = 0.3  # waist pitch alone = torso pitch
    labels = label_motion(walk(num_frames=10, joint_pos_rad=q), ALL)
    np.testing.assert_allclose(labels.uwbc[:, 13:16], [[0.0, 0.3, 0.0]] * 10, atol=1e-6)


def test_labels_invariant_to_rotating_and_translating_the_whole_clip():
    m = random_joint_motion(num_frames=150, seed=5)
    base = label_motion(m, ALL)
    for alpha, shift in ((0.9, (3.0, -7.0, 0.0)), (-2.8, (-100.0, 40.0, 0.0))):
        rz = rotation_zyx(alpha, 0.0, 0.0)
        pos = m.root_pos_world_m @ rz.T + np.array(shift)
        quat = quat_multiply_wxyz(matrix_to_quat_wxyz(rz), m.root_quat_world_wxyz)
        moved = label_motion(m.replace(root_pos_world_m=pos, root_quat_world_wxyz=quat), ALL)
        np.testing.assert_allclose(moved.uwbc, base.uwbc, atol=2e-5)
        np.testing.assert_array_equal(moved.uwbc_valid, base.uwbc_valid)
        for name in base.masks:
            np.testing.assert_array_equal(moved.masks[name], base.masks[name])
            np.testing.assert_allclose(moved.residuals[name], base.residuals[name])


def test_lower_body_joints_and_velocities():
    m = random_joint_motion(num_frames=60, seed=2)
    labels = label_motion(m, ALL)
    q = m.joint_pos_rad[:, :15]
    np.testing.assert_allclose(labels.uwbc[:, 16:31], q, atol=1e-6)
    dq = np.empty_like(q)
    dq[1:-1] = (q[2:] - q[:-2]) * FPS / 2
    dq[0], dq[-1] = (q[1] - q[0]) * FPS, (q[-1] - q[-2]) * FPS
    np.testing.assert_allclose(labels.uwbc[:, 31:46], dq, rtol=1e-5, atol=1e-5)


def test_validity_near_gaps_and_unassigned_slots():
    m = walk(num_frames=20)
    valid = np.ones(20, bool)
    valid[[0, 8, 9, 15]] = False
    labels = label_motion(m.replace(frame_valid=valid), ALL)
    derivative = np.ones(20, bool)
    derivative[[0, 1, 7, 8, 9, 10, 14, 15, 16]] = False
    for name in ("base_lin_vel.x", "base_ang_vel.z", "lower_dq.waist_yaw_joint", "turning_flag"):
        np.testing.assert_array_equal(labels.uwbc_valid[:, slot(name)], derivative, err_msg=name)
    assert not labels.uwbc_valid[:, slot("stand_flag")].any()  # consumed by no profile
    for name in (
        "heading.sin",
        "pelvis_xy.x",
        "pelvis_height.z",
        "torso_orient.yaw",
        "lower_q.left_knee_joint",
        "upper_body_override",
    ):
        np.testing.assert_array_equal(labels.uwbc_valid[:, slot(name)], valid, err_msg=name)
    assert not labels.uwbc_valid[:, 50:].any()
    # E is taken at the first valid frame
    assert labels.meta["episode_frame"]["frame"] == 1


def test_mask_is_consumed_and_available():
    labels = label_motion(walk(num_frames=30), ALL)
    for p in ALL:
        np.testing.assert_array_equal(labels.masks[p.name], p.consumed)
    # alternate valid frames: no derivative stencil is ever valid -> velocities and the flags are unavailable
    m = walk(num_frames=30)
    sparse = label_motion(m.replace(frame_valid=np.arange(30) % 2 == 0), ALL)
    amo = sparse.masks["amo"]
    assert not amo[[0, 1, 46, 47]].any()
    assert amo[[6, 7, 10, 13, 14, 15]].all()
    assert sparse.masks["sonic"][16:31].all() and not sparse.masks["sonic"][31:46].any()
    assert not any(mask[50:].any() for mask in sparse.masks.values())


def test_pelvis_height_is_absolute():
    labels = label_motion(walk(height_m=0.42), ALL)
    np.testing.assert_allclose(col(labels, "pelvis_height.z"), 0.42, atol=1e-6)


def test_manipulation_stream_arms_only():
    m = random_joint_motion(num_frames=10)
    labels = label_motion(m, ALL)
    assert labels.manipulation.shape == (10, 14) and labels.manipulation.dtype == np.float32
    np.testing.assert_allclose(labels.manipulation, m.joint_pos_rad[:, 15:], atol=1e-6)
    assert labels.manipulation_names == m.joint_names[15:]


def test_bad_requests_raise_label_errors():
    with pytest.raises(LabelError, match="at least one"):
        label_motion(walk(num_frames=5), [])
    amo = load_profiles("amo")
    with pytest.raises(LabelError, match="twice"):
        label_motion(walk(num_frames=5), amo + amo)


def test_gate_parts_come_from_compute_gate():
    from wbdata.uwbc.gate import compute_gate
    from wbdata.uwbc.gate_map import GateParams, build_gate_map

    params = GateParams.defaults().with_overrides(num_samples=3000, voxel_size_m=0.1)
    gate_map = build_gate_map(params)
    m = random_joint_motion(num_frames=50, seed=4)
    labels = label_motion(m, load_profiles("amo"), gate_map=gate_map, gate_params=params)
    expected = compute_gate(m, gate_map, params)
    # stored as the label file stores them: float32
    np.testing.assert_array_equal(labels.gate, expected.gate.astype(np.float32))
    np.testing.assert_array_equal(labels.gate_parts["c_ref_arm"], expected.c_ref_arm.astype(np.float32))
    np.testing.assert_array_equal(labels.gate_parts["direction_valid"], expected.direction_valid)
    np.testing.assert_array_equal(labels.gate_valid, m.frame_valid & np.isfinite(expected.gate))
    assert labels.gate_parts["direction_torso"].shape == (50, 2, 3) and labels.gate_parts["g_arm"].shape == (50, 2)
    assert labels.has_gate
    assert labels.meta["gate"]["params"]["map"]["num_samples"] == 3000
