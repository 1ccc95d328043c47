"""The robot's observable state (wbdata/uwbc/observation.py) against known answers."""

from __future__ import annotations

import numpy as np

from wbdata.motion import RobotMotion
from wbdata.rotations import euler_to_matrix, matrix_to_quat_wxyz
from wbdata.uwbc.observation import observable_state

FPS = 50.0


def _motion(yaw, pitch, roll, pos, q=None, valid=None):
    num = len(yaw)
    rot = euler_to_matrix("ZYX", np.stack([yaw, pitch, roll], axis=-1))
    return RobotMotion(
        np.asarray(pos, float),
        matrix_to_quat_wxyz(rot),
        np.zeros((num, 29)) if q is None else q,
        FPS,
        frame_valid=valid,
    )


def test_gravity_in_the_pelvis_frame_of_a_pitched_and_rolled_pelvis():
    num = 20
    pitch, roll = 0.3, -0.2
    obs = observable_state(_motion(np.full(num, 1.1), np.full(num, pitch), np.full(num, roll), np.zeros((num, 3))))
    # R = Rz Ry(pitch) Rx(roll): R^T (0, 0, -1) = -(third row of R) = (sin p, -cos p sin r, -cos p cos r)
    want = np.array([np.sin(pitch), -np.cos(pitch) * np.sin(roll), -np.cos(pitch) * np.cos(roll)])
    np.testing.assert_allclose(obs.gravity_pelvis, np.tile(want, (num, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(obs.gravity_pelvis, axis=1), 1.0)
    upright = observable_state(_motion(np.full(num, 2.0), np.zeros(num), np.zeros(num), np.zeros((num, 3))))
    np.testing.assert_allclose(upright.gravity_pelvis, np.tile([0.0, 0.0, -1.0], (num, 1)), atol=1e-12)


def test_gyroscope_of_a_pelvis_yawing_while_pitched_is_the_body_rate():
    num, rate, pitch = 40, 0.6, 0.25
    t = np.arange(num) / FPS
    obs = observable_state(_motion(rate * t, np.full(num, pitch), np.zeros(num), np.zeros((num, 3))))
    # constant world yaw rate w_z: in the body frame R^T (0, 0, w) = Ry(-pitch) (0, 0, w) = (-w sin p, 0, w cos p)
    want = np.array([-rate * np.sin(pitch), 0.0, rate * np.cos(pitch)])
    np.testing.assert_allclose(obs.ang_vel_pelvis_rad_s, np.tile(want, (num, 1)), atol=1e-9)


def test_odometry_is_in_the_episode_frame():
    num, speed = 30, 0.5
    t = np.arange(num) / FPS
    heading0 = np.pi / 2  # facing world +y, walking along world +y from (3, -1)
    yaw = heading0 + 0.2 * t
    pos = np.stack([np.full(num, 3.0), -1.0 + speed * t, np.full(num, 0.75)], axis=1)
    obs = observable_state(_motion(yaw, np.zeros(num), np.zeros(num), pos))
    np.testing.assert_allclose(obs.pelvis_xy_episode_m, np.stack([speed * t, np.zeros(num)], axis=1), atol=1e-12)
    np.testing.assert_allclose(
        obs.heading_sin_cos_episode, np.stack([np.sin(0.2 * t), np.cos(0.2 * t)], axis=1), atol=1e-12
    )


def test_episode_frame_is_taken_at_the_first_valid_frame_like_the_labels():
    from wbdata.uwbc.labels import label_motion
    from wbdata.uwbc.profiles import load_profiles

    num = 30
    t = np.arange(num) / FPS
    valid = np.ones(num, bool)
    valid[:3] = False
    motion = _motion(
        0.5 + 0.3 * t, 0.05 * np.sin(t), np.zeros(num), np.stack([t, 0.2 * t, 0.75 + 0 * t], axis=1), valid=valid
    )
    obs = observable_state(motion)
    labels = label_motion(motion, load_profiles("amo"))
    np.testing.assert_allclose(obs.heading_sin_cos_episode, labels.uwbc[:, 6:8], atol=1e-6)
    np.testing.assert_allclose(obs.pelvis_xy_episode_m, labels.uwbc[:, 8:10], atol=1e-6)
    np.testing.assert_allclose(obs.joint_vel_rad_s[:, :15], labels.uwbc[:, 31:46], atol=1e-5)
    assert not obs.velocity_valid[:4].any() and obs.velocity_valid[4:].all()


def test_joint_velocities_of_a_ramp_are_exact_and_read_only():
    num = 12
    t = np.arange(num) / FPS
    q = np.outer(t, np.linspace(-0.5, 0.5, 29))
    obs = observable_state(_motion(np.zeros(num), np.zeros(num), np.zeros(num), np.zeros((num, 3)), q=q))
    np.testing.assert_allclose(obs.joint_vel_rad_s, np.tile(np.linspace(-0.5, 0.5, 29), (num, 1)), atol=1e-9)
    assert not obs.joint_vel_rad_s.flags.writeable
