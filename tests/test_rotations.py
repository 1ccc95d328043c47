"""Quaternion conventions: wxyz everywhere, conversions agree with matrices."""

import numpy as np

from wbdata import rotations as rot


def _random_quats(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_wxyz_matrix_round_trip_and_product():
    a, b = _random_quats(50, 1), _random_quats(50, 2)
    ma, mb = rot.quat_wxyz_to_matrix(a), rot.quat_wxyz_to_matrix(b)
    np.testing.assert_allclose(rot.quat_wxyz_to_matrix(rot.quat_multiply_wxyz(a, b)), ma @ mb, atol=1e-12)
    back = rot.matrix_to_quat_wxyz(ma)
    np.testing.assert_allclose(np.abs(np.sum(back * a, axis=1)), 1.0, atol=1e-12)  # same rotation (q or -q)
    assert np.all(back[:, 0] >= 0)


def test_known_rotation_about_z_is_wxyz():
    half = np.pi / 4  # 90 deg about z
    q = np.array([np.cos(half), 0, 0, np.sin(half)])
    m = rot.quat_wxyz_to_matrix(q)
    np.testing.assert_allclose(m @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(rot.quat_xyzw_to_wxyz(rot.quat_wxyz_to_xyzw(q)), q)
    np.testing.assert_allclose(rot.heading_rad(m), np.pi / 2)


def test_slerp_halfway():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    out = rot.slerp_wxyz(np.array([0.0, 1.0]), np.stack([q0, q1]), np.array([0.5]))
    np.testing.assert_allclose(rot.heading_rad(rot.quat_wxyz_to_matrix(out)), [np.pi / 4], atol=1e-12)


def test_unit_quat_fast_path_equals_scipy():
    q = _random_quats(100, 3)
    np.testing.assert_allclose(rot.unit_quat_wxyz_to_matrix(q), rot.quat_wxyz_to_matrix(q), atol=1e-12)
    np.testing.assert_allclose(
        rot.unit_quat_wxyz_to_matrix(q[:6].reshape(2, 3, 4)).reshape(6, 3, 3),
        rot.quat_wxyz_to_matrix(q[:6]),
        atol=1e-12,
    )


def test_rpy_round_trip_and_the_urdf_convention():
    rng = np.random.default_rng(1)
    rpy = np.stack([rng.uniform(-3, 3, 100), rng.uniform(-1.5, 1.5, 100), rng.uniform(-3, 3, 100)], 1)
    m = rot.rpy_to_matrix(rpy)
    np.testing.assert_allclose(m, rot.euler_to_matrix("ZYX", rpy[:, ::-1]), atol=1e-12)
    np.testing.assert_allclose(rot.matrix_to_rpy(m), rpy, atol=1e-9)
    np.testing.assert_allclose(rot.heading_rad(m), rpy[:, 2], atol=1e-12)
    # Known answer: roll 90 deg maps y to z; yaw 90 deg maps x to y.
    np.testing.assert_allclose(rot.rpy_to_matrix([np.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(rot.rpy_to_matrix([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_quat_log_small_large_and_sign():
    v = np.array([[1e-12, 0, 0], [0, 0, 3.0], [0.5, -0.2, 0.1]])
    q = rot.matrix_to_quat_wxyz(rot.axis_angle_to_matrix(v))
    np.testing.assert_allclose(rot.quat_log_wxyz(q), v, atol=1e-12)
    np.testing.assert_allclose(rot.quat_log_wxyz(-q), v, atol=1e-12)  # q and -q are the same rotation


def test_relative_rotation_and_its_angle():
    a, b = _random_quats(40, 4), _random_quats(40, 5)
    ma, mb = rot.quat_wxyz_to_matrix(a), rot.quat_wxyz_to_matrix(b)
    rel = rot.quat_relative_wxyz(a, b)
    np.testing.assert_allclose(rot.quat_wxyz_to_matrix(rel), np.swapaxes(ma, 1, 2) @ mb, atol=1e-12)
    np.testing.assert_allclose(
        rot.quat_multiply_wxyz(a, rot.quat_conjugate_wxyz(a)), np.tile([1.0, 0, 0, 0], (40, 1)), atol=1e-12
    )
    angle = rot.rotation_angle_rad(ma, mb)
    np.testing.assert_allclose(angle, np.linalg.norm(rot.quat_log_wxyz(rel), axis=1), atol=1e-9)
    half = np.pi / 6  # 60 deg about x
    np.testing.assert_allclose(rot.rotation_angle_rad(np.eye(3), rot.axis_angle_to_matrix([2 * half, 0, 0])), np.pi / 3)
    assert rot.rotation_angle_rad(np.zeros((0, 3, 3)), np.zeros((0, 3, 3))).shape == (0,)


def test_slerp_pairs_agrees_with_scipy_and_takes_the_short_arc():
    q = _random_quats(2, 6)
    times = np.array([0.0, 1.0])
    w = np.array([0.0, 0.25, 0.5, 0.9, 1.0])
    want = rot.slerp_wxyz(times, q, w)
    got = rot.slerp_pairs_wxyz(q[0], q[1], w[:, None])
    np.testing.assert_allclose(np.abs(np.sum(got * want, axis=1)), 1.0, atol=1e-12)
    flipped = rot.slerp_pairs_wxyz(q[0], -q[1], w[:, None])  # -q is the same rotation: same path
    np.testing.assert_allclose(np.abs(np.sum(flipped * want, axis=1)), 1.0, atol=1e-12)
    same = rot.slerp_pairs_wxyz(q[:1], q[:1], np.array([[0.3]]))  # identical ends: the lerp fallback
    np.testing.assert_allclose(same, q[:1], atol=1e-12)


def test_axis_rotation_matrix_known_answers_and_scipy_agreement():
    quarter = rot.axis_rotation_matrix("Z", np.array(np.pi / 2))
    np.testing.assert_allclose(quarter @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)  # Rz(90 deg): x -> y
    np.testing.assert_allclose(
        rot.axis_rotation_matrix("X", np.array(np.pi / 2)) @ [0, 1.0, 0], [0, 0, 1.0], atol=1e-15
    )
    np.testing.assert_allclose(
        rot.axis_rotation_matrix("Y", np.array(np.pi / 2)) @ [0, 0, 1.0], [1.0, 0, 0], atol=1e-15
    )
    angles = np.random.default_rng(0).uniform(-4.0, 4.0, (5, 2))
    for axis in "XYZ":
        np.testing.assert_allclose(
            rot.axis_rotation_matrix(axis, angles), rot.euler_to_matrix(axis, angles[..., None]), atol=1e-12
        )


def test_quat_continuous_wxyz_flips_signs_so_neighbours_agree():
    from wbdata.rotations import quat_continuous_wxyz

    quat = np.array([[1.0, 0, 0, 0], [-0.99, -0.141, 0, 0], [0.98, 0.199, 0, 0], [-0.97, -0.243, 0, 0]])
    out = quat_continuous_wxyz(quat)
    assert np.all(np.sum(out[1:] * out[:-1], axis=-1) > 0)
    np.testing.assert_array_equal(np.abs(out), np.abs(quat))  # only signs change
    np.testing.assert_array_equal(out[0], quat[0])
