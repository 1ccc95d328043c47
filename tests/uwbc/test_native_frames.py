"""Known answers for the frames of every native command, through the real labeller (wbdata.uwbc.labels.label_motion)
and uwbc_to_native, with the pelvis tilted and turned; slot 5 and the heading rate under a rolling, pitched pelvis;
every profile's mask against its consumes + residuals.

Expected values are built from world quantities with scipy (wbdata.rotations), not with the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.rotations import euler_to_matrix
from wbdata.skeleton import g1_joint_names
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.kinematics import heading_rate_rad_s
from wbdata.uwbc.labels import label_motion
from wbdata.uwbc.native import native_to_uwbc, uwbc_to_native
from wbdata.uwbc.profiles import available_profiles, load_profile, load_profiles
from wbdata.uwbc.spec import default_spec

from .helpers import FPS, motion, rotation_zyx

SPEC = default_spec()
JOINTS = g1_joint_names()
ALL = load_profiles(list(available_profiles()))


def rpy_of(rot: np.ndarray) -> np.ndarray:
    """(T, 3, 3) -> (T, 3) (roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll), via scipy."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rot).as_euler("ZYX")[:, ::-1]


def tilted_turning_walk(
    num_frames=150,
    heading0=0.7,
    yaw_rate=0.3,
    pitch=0.2,
    roll=0.1,
    waist=None,
    velocity_world=(0.3, -0.1, 0.0),
    height=0.74,
):
    """Pelvis at constant tilt (pitch, roll), heading heading0 + yaw_rate t, constant world velocity; waist joints
    ``waist`` (name -> rad) held constant. Returns (motion, pelvis R (T,3,3), v_world (3,), omega_world (3,), q)."""
    t = np.arange(num_frames) / FPS
    v = np.asarray(velocity_world, float)
    pos = np.array([1.0, 2.0, height]) + t[:, None] * v
    rot = rotation_zyx(heading0 + yaw_rate * t, np.full(num_frames, pitch), np.full(num_frames, roll))
    q = np.zeros((num_frames, 29))
    for name, value in (waist or {}).items():
        q[:, JOINTS.index(name)] = value
    return motion(pos, rot, q), rot, v, np.array([0.0, 0.0, yaw_rate]), q


def test_gear_torso_with_the_pelvis_pitched_and_the_waist_straight_is_the_pitch():
    """Issue 8 item 2: pelvis pitched 0.2 rad, waist straight -> GEAR's torso command (0, 0.2, 0)."""
    m, *_ = tilted_turning_walk(pitch=0.2, roll=0.0, yaw_rate=0.0, velocity_world=(0, 0, 0))
    gear = load_profile("gear_wbc")
    labels = label_motion(m, [gear])
    uwbc, valid = labels.uwbc_for("gear_wbc")
    np.testing.assert_allclose(uwbc[:, 13:16], 0.0, atol=1e-6)  # slots 13-15 stay relative to the pelvis
    native = uwbc_to_native(uwbc, gear, valid)
    torso = native[:, [gear.native_names.index(n) for n in ("torso_roll", "torso_pitch", "torso_yaw")]]
    np.testing.assert_allclose(torso, np.tile([0.0, 0.2, 0.0], (len(torso), 1)), atol=1e-6)


def expected_native(
    name: str,
    rot: np.ndarray,
    v_world: np.ndarray,
    w_world: np.ndarray,
    q: np.ndarray,
    heading0: float,
    yaw_rate: float,
    height: float,
) -> dict[str, np.ndarray]:
    """Each native component's value from its stated frame, computed from world quantities."""
    n = len(rot)
    t = np.arange(n) / FPS
    v_body = np.einsum("tji,j->ti", rot, v_world)
    w_body = np.einsum("tji,j->ti", rot, w_world)
    psi = heading0 + yaw_rate * t
    r_heading = euler_to_matrix("ZYX", np.stack([psi, np.zeros(n), np.zeros(n)], axis=1))
    waist = q[:, [JOINTS.index(j) for j in ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")]]
    # the G1 waist chain: yaw about z, roll about x, pitch about y, origins without rotation
    r_pelvis_torso = euler_to_matrix("ZXY", waist)
    torso_h = rpy_of(np.swapaxes(r_heading, 1, 2) @ rot @ r_pelvis_torso)
    target_yaw = np.angle(np.exp(1j * (psi - heading0)))
    out = {
        "amo": {
            "vx": v_body[:, 0],
            "vy": v_body[:, 1],
            "target_yaw": target_yaw,
            "height_offset": height - 0.75,
            "torso_roll": torso_h[:, 0],
            "torso_pitch": torso_h[:, 1],
            "torso_yaw": torso_h[:, 2],
        },
        "gear_wbc": {
            "vx": v_body[:, 0],
            "vy": v_body[:, 1],
            "wz": w_body[:, 2],
            "base_height": height,
            "torso_roll": torso_h[:, 0],
            "torso_pitch": torso_h[:, 1],
            "torso_yaw": torso_h[:, 2],
        },
        "homie": {"vx": v_body[:, 0], "vy": v_body[:, 1], "wz": w_body[:, 2], "height": height},
        "sonic": {f"joint_pos.{j}": q[:, JOINTS.index(j)] for j in JOINTS[:15]}
        | {f"joint_vel.{j}": np.zeros(n) for j in JOINTS[:15]},
    }
    return {k: np.broadcast_to(v, (n,)) for k, v in out[name].items()}


@pytest.mark.parametrize("name", available_profiles())
def test_every_native_component_in_its_stated_frame_with_the_pelvis_tilted_and_turned(name):
    heading0, yaw_rate, height = 0.7, 0.3, 0.74
    waist = {"waist_yaw_joint": 0.3, "waist_roll_joint": -0.1, "waist_pitch_joint": 0.25}
    m, rot, v, w, q = tilted_turning_walk(
        heading0=heading0, yaw_rate=yaw_rate, pitch=0.2, roll=0.15, waist=waist, height=height
    )
    profile = load_profile(name)
    labels = label_motion(m, ALL)
    uwbc, valid = labels.uwbc_for(name)
    native = uwbc_to_native(uwbc, profile, valid)
    expected = expected_native(name, rot, v, w, q, heading0, yaw_rate, height)
    checked = 0
    for k, comp in enumerate(profile.native):
        if comp.name not in expected:
            continue  # flags and codes: frame none
        np.testing.assert_allclose(native[:, k], expected[comp.name], atol=2e-5, err_msg=f"{name}.{comp.name}")
        checked += 1
    assert checked == sum(c.frame != "none" for c in profile.native)


def test_the_tilt_changes_the_body_frame_commands():
    """The known answers above differ from a plain copy of the heading-frame slots (the test can fail)."""
    m, rot, v, w, q = tilted_turning_walk(pitch=0.4, roll=0.3)
    gear = load_profile("gear_wbc")
    uwbc, valid = label_motion(m, [gear]).uwbc_for("gear_wbc")
    native = uwbc_to_native(uwbc, gear, valid)
    assert np.abs(native[:, 2] - uwbc[:, 5]).min() > 0.01  # wz (body z) is not slot 5
    assert np.abs(native[:, 0] - uwbc[:, 0]).max() > 0.01  # vx (body x) is not slot 0


# ------------------------------------------------------------------------------------------------ slot 5 (item 4)


def rolling_pitched_turn(num_frames=200, pitch=0.5, roll_amp=0.4, roll_hz=0.5, yaw_rate=0.3):
    """Pelvis R = Rz(psi) Ry(theta) Rx(phi): psi = yaw_rate t, theta constant, phi = roll_amp sin(2 pi f t)."""
    t = np.arange(num_frames) / FPS
    w = 2 * np.pi * roll_hz
    phi, phi_dot = roll_amp * np.sin(w * t), roll_amp * w * np.cos(w * t)
    rot = rotation_zyx(yaw_rate * t, np.full(num_frames, pitch), phi)
    pos = np.tile([0.0, 0.0, 0.75], (num_frames, 1))
    return motion(pos, rot), phi, phi_dot


def test_slot5_is_the_world_z_rate_under_roll_while_pitched():
    pitch, yaw_rate = 0.5, 0.3
    m, phi, phi_dot = rolling_pitched_turn(pitch=pitch, yaw_rate=yaw_rate)
    labels = label_motion(m, ALL)
    inner = slice(1, -1)  # central differences; one-sided ends
    slot5 = labels.uwbc[inner, 5].astype(np.float64)
    expected = yaw_rate - phi_dot[inner] * np.sin(pitch)  # world omega_z = psi_dot - phi_dot sin(theta)
    np.testing.assert_allclose(slot5, expected, atol=3e-3)
    assert slot5.min() < 0.0 < yaw_rate + 0.4 < slot5.max()  # far from the heading rate 0.3


def test_heading_rate_and_body_z_rate_under_roll_while_pitched():
    pitch, yaw_rate = 0.5, 0.3
    m, phi, phi_dot = rolling_pitched_turn(pitch=pitch, yaw_rate=yaw_rate)
    labels = label_motion(m, ALL)
    inner = slice(1, -1)
    u = labels.uwbc.astype(np.float64)
    tilt = euler_to_matrix("ZYX", np.stack([np.zeros(len(u)), u[:, 12], u[:, 11]], axis=1))
    np.testing.assert_allclose(heading_rate_rad_s(u[:, 3:6], tilt)[inner], yaw_rate, atol=3e-3)
    # body z rate: omega_b.z = psi_dot cos(theta) cos(phi) - theta_dot sin(phi), theta_dot = 0
    for name in ("gear_wbc", "homie"):
        profile = load_profile(name)
        uwbc, valid = labels.uwbc_for(name)
        wz = uwbc_to_native(uwbc, profile, valid)[:, profile.native_names.index("wz")]
        np.testing.assert_allclose(wz[inner], yaw_rate * np.cos(pitch) * np.cos(phi[inner]), atol=3e-3, err_msg=name)


def test_turning_flag_thresholds_the_heading_rate_not_slot5():
    """Rolling while pitched without turning: slot 5 swings past the 0.2 rad/s threshold, the heading does not
    move, so the turning flag stays 0; turning in place at 0.3 rad/s with the same roll sets it."""
    still, _, _ = rolling_pitched_turn(yaw_rate=0.0)
    labels = label_motion(still, ALL)
    assert np.abs(labels.uwbc[:, 5]).max() > 0.4
    for name in ("amo", "gear_wbc"):
        assert (labels.residuals[name][:, 0] == 0).all(), name
    turning, _, _ = rolling_pitched_turn(yaw_rate=0.3)
    labels = label_motion(turning, ALL)
    for name in ("amo", "gear_wbc"):
        assert (labels.residuals[name][:, 0] == 1).all(), name


# ------------------------------------------------------------------------------------------------ masks (item 3)


def test_every_mask_is_exactly_consumes_plus_residuals():
    from .helpers import random_joint_motion

    labels = label_motion(random_joint_motion(num_frames=60), ALL)
    for profile in ALL:
        expected = set()
        for ref in profile.consumes:
            expected |= set(SPEC.resolve(ref))
        for rname in profile.residuals:
            expected.add(SPEC.residual(rname).slot)
        assert set(np.flatnonzero(labels.masks[profile.name])) == expected, profile.name
        for ref in profile.derived_by_controller:
            assert not labels.masks[profile.name][list(SPEC.resolve(ref))].any(), (profile.name, ref)
        read = {s for c in profile.native for s in c.from_uwbc.reads}
        assert read == expected, profile.name  # one source of truth: the native mapping reads exactly the mask
    assert not any(m[SPEC.residual("stand_flag").slot] for m in labels.masks.values())


# ------------------------------------------------------------------------------------------------ inverse


@pytest.mark.parametrize("name", ["amo", "gear_wbc", "homie"])
def test_native_to_uwbc_with_the_measured_tilt_inverts_and_refuses_without_it(name):
    m, *_ = tilted_turning_walk(pitch=0.3, roll=-0.2, waist={"waist_pitch_joint": 0.2, "waist_yaw_joint": -0.4})
    profile = load_profile(name)
    uwbc, valid = label_motion(m, [profile]).uwbc_for(name)
    native = uwbc_to_native(uwbc, profile, valid)
    with pytest.raises(LabelError, match="context_uwbc"):
        native_to_uwbc(native, profile)
    back, written = native_to_uwbc(native, profile, context_uwbc=uwbc)
    np.testing.assert_allclose(back[:, written], uwbc[:, written], atol=1e-5)
    assert not written[list(profile.context_slots)].any()
