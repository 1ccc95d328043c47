"""The coordination gate: near 1 for an outstretched arm pushed outward, near 0 mid-workspace; direction estimation
with the hold; every output equal to its formula; references missing outside the map."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares, minimize_scalar

from wbdata.motion import RobotMotion
from wbdata.robot import g1
from wbdata.uwbc.arm_kinematics import (
    arm_kinematics,
    arm_kinematics_components,
    directional_capability,
    symmetric_matrix,
    velocity_capability,
)
from wbdata.uwbc.gate import (
    arm_gate,
    compute_gate,
    format_gate_distribution,
    gate_distribution,
    task_directions,
)
from wbdata.uwbc.gate_map import GateMapError, GateParams, build_gate_map

from .helpers import synthetic_arm_motion

FPS = 50.0


@pytest.fixture(scope="module")
def params() -> GateParams:
    # The default voxels and directions with fewer samples (builds in < 1 s).
    return GateParams.defaults().with_overrides(num_samples=100000)


@pytest.fixture(scope="module")
def gate_map(params):
    return build_gate_map(params)


def left_q(**joints: float) -> np.ndarray:
    """(7,) left arm configuration from keyword joint values (shoulder_pitch=..., elbow=...), others 0."""
    names = [n.removeprefix("left_").removesuffix("_joint") for n in g1().actuated_joint_names[15:22]]
    q = np.zeros(7)
    for name, value in joints.items():
        q[names.index(name)] = value
    return q


def motion_of_left_arm(q_left: np.ndarray, fps: float = FPS, frame_valid=None) -> RobotMotion:
    """A motion whose left arm follows ``q_left`` (T, 7); everything else still (right arm hanging)."""
    q = np.zeros((len(q_left), 29))
    q[:, 15:22] = q_left
    return RobotMotion(
        root_pos_world_m=np.tile([0.0, 0.0, 0.79], (len(q), 1)),
        root_quat_world_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (len(q), 1)),
        joint_pos_rad=q,
        fps=fps,
        frame_valid=frame_valid,
    )


def capability_matrix(chain, q: np.ndarray, lam: float) -> np.ndarray:
    _, jac = arm_kinematics_components(chain, q[None])
    return symmetric_matrix(velocity_capability(jac, chain.velocity_limit_rad_s, lam))[0]


def straight_elbow(chain) -> float:
    """The elbow angle of the longest arm (the wrist farthest from the shoulder pitch joint)."""
    shoulder = chain.origin_pos_m[0]

    def minus_reach(elbow: float) -> float:
        return -np.linalg.norm(arm_kinematics(chain, left_q(elbow=elbow)).pos_torso_m[0] - shoulder)

    return float(minimize_scalar(minus_reach, bounds=(0.5, 2.0), method="bounded", options={"xatol": 1e-10}).x)


def outward_direction(chain, q: np.ndarray, lam: float) -> np.ndarray:
    """The direction the arm can least move its wrist in (smallest axis of C), pointing away from the shoulder."""
    _, vectors = np.linalg.eigh(capability_matrix(chain, q, lam))
    u = vectors[:, 0]
    return u if u @ (arm_kinematics(chain, q).pos_torso_m[0] - chain.origin_pos_m[0]) > 0 else -u


def single_gate(gate_map, params, q: np.ndarray, direction: np.ndarray) -> float:
    chain = gate_map.chains["left"]
    _, jac = arm_kinematics_components(chain, q[None])
    c = directional_capability(
        velocity_capability(jac, chain.velocity_limit_rad_s, params.damping_lambda_m_s), direction[None]
    )
    c_ref = gate_map.lookup("left", arm_kinematics(chain, q).pos_torso_m, direction[None])
    return float(arm_gate(c, c_ref, params.epsilon_m_s)[0])


# ------------------------------------------------------------------------------------------- must-show results


@pytest.mark.parametrize("pose", ["lateral", "forward"])
def test_outstretched_arm_pushed_outward_gates_near_one(gate_map, params, pose):
    chain = gate_map.chains["left"]
    elbow = straight_elbow(chain)
    q = left_q(shoulder_roll=1.5, elbow=elbow) if pose == "lateral" else left_q(shoulder_pitch=-1.5, elbow=elbow)
    pos = arm_kinematics(chain, q).pos_torso_m[0]
    along_arm = (pos - chain.origin_pos_m[0]) / np.linalg.norm(pos - chain.origin_pos_m[0])
    assert single_gate(gate_map, params, q, along_arm) > 0.9


def test_bent_elbow_mid_workspace_gates_near_zero(gate_map, params):
    chain = gate_map.chains["left"]
    q = left_q(shoulder_pitch=-0.3, elbow=0.0)  # elbow bent 90 degrees, forearm forward
    _, vectors = np.linalg.eigh(capability_matrix(chain, q, params.damping_lambda_m_s))
    # along the ellipsoid's major axis: within 10% of the best sample of its voxel (the exact c_ref along d is the
    # true maximum over the voxel; the former nearest-of-64-directions reference, lower, gave < 0.05 here)
    assert single_gate(gate_map, params, q, vectors[:, 2]) < 0.1


def punch_motion(chain, lam: float, num_frames: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """(q (T, 7), u (3,)): the lateral arm extends from a bent elbow until straight, the wrist moving along the line
    through the straight-arm wrist position in the outward direction u (the 3 shoulder joints keep it on the line).

    The elbow follows straight - 1.5 rad * sqrt(1 - t / (T-1)): the reach grows ~ with the square of the elbow
    angle from straight, so the wrist moves outward at a roughly constant speed (~0.2 m/s at 50 fps)."""
    q_straight = left_q(shoulder_roll=1.5, elbow=straight_elbow(chain))
    u = outward_direction(chain, q_straight, lam)
    end = arm_kinematics(chain, q_straight).pos_torso_m[0]
    across = np.linalg.svd(u[None])[2][1:]  # two unit vectors orthogonal to u
    elbows = q_straight[3] - 1.5 * np.sqrt(1.0 - np.linspace(0.0, 1.0, num_frames))
    frames = [q_straight]
    for elbow in elbows[-2::-1]:  # solve from the straight arm backwards, warm-starting each frame

        def off_line(shoulder, elbow=elbow):
            q = frames[-1].copy()
            q[:3], q[3] = shoulder, elbow
            return across @ (arm_kinematics(chain, q).pos_torso_m[0] - end)

        solved = least_squares(off_line, frames[-1][:3], xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.max(np.abs(solved.fun)) < 1e-9
        q = frames[-1].copy()
        q[:3], q[3] = solved.x, elbow
        frames.append(q)
    return np.array(frames[::-1]), u


def test_punch_motion_gate_rises_to_one(gate_map, params):
    chain = gate_map.chains["left"]
    q, u = punch_motion(chain, params.damping_lambda_m_s)
    result = compute_gate(motion_of_left_arm(q), gate_map, params)
    assert result.direction_valid[-1, 0]
    assert result.direction_torso[-1, 0] @ u > 0.999  # pushing outward along the arm
    assert result.gate[-1] > 0.9
    assert result.gate[-1] > result.gate[1] + 0.3  # far more than at the bent start
    assert not result.direction_valid[:, 1].any() and np.all(result.g_arm[:, 1] == 0)  # the right arm is still
    np.testing.assert_array_equal(result.gate, result.g_arm[:, 0])


def test_mid_workspace_motion_gates_near_zero(gate_map, params):
    """The bent arm moves its wrist along the major axis of its ellipsoid: joint rates Qdot^2 J^T u give a wrist
    velocity J Qdot^2 J^T u, parallel to u for an eigenvector u of C."""
    chain = gate_map.chains["left"]
    q0 = left_q(shoulder_pitch=-0.3, elbow=0.0)
    _, vectors = np.linalg.eigh(capability_matrix(chain, q0, params.damping_lambda_m_s))
    jac = arm_kinematics(chain, q0).jacobian_torso[0]
    rate = chain.velocity_limit_rad_s**2 * (jac.T @ vectors[:, 2])
    step = 0.01 / np.linalg.norm(jac @ rate)  # ~1 cm per frame
    q = q0 + np.arange(-5, 6)[:, None] * step * rate
    result = compute_gate(motion_of_left_arm(q), gate_map, params)
    assert np.all(result.direction_valid[1:, 0]) and not result.direction_held[1:, 0].any()
    assert np.all(np.abs(result.direction_torso[1:, 0] @ vectors[:, 2]) > 0.98)  # (the path curves slightly)
    assert np.all(result.gate[1:] < 0.1)


# ------------------------------------------------------------------------------------------- task directions


def test_task_directions_measure_hold_and_expire():
    velocity = np.zeros((16, 3))
    velocity[1:5] = [0.5, 0.0, 0.0]  # m/s: moving +x
    velocity[5:8] = [0.0, 0.001, 0.0]  # nearly still (below 0.05 m/s): hold +x for at most 2 frames
    velocity[8:10] = [0.0, 0.0, -0.2]  # moving -z
    velocity[10:] = [0.0, 0.0, 0.0]  # still
    pos = np.cumsum(velocity / FPS, axis=0)
    valid_frames = np.ones(16, bool)
    direction, valid, held, speed = task_directions(pos, valid_frames, FPS, min_speed_m_s=0.05, hold_frames=2)
    assert not valid[0] and np.isnan(speed[0])
    np.testing.assert_allclose(speed[1:], np.linalg.norm(velocity[1:], axis=1), atol=1e-12)
    np.testing.assert_allclose(direction[1:7], np.tile([1.0, 0.0, 0.0], (6, 1)), atol=1e-12)
    assert list(held[1:8]) == [False] * 4 + [True, True, False] and not valid[7]
    np.testing.assert_allclose(direction[8:12], np.tile([0.0, 0.0, -1.0], (4, 1)), atol=1e-12)
    assert list(valid[8:]) == [True] * 4 + [False] * 4 and list(held[10:12]) == [True, True]
    assert np.all(np.isnan(direction[~valid]))


def test_task_directions_do_not_cross_invalid_frames():
    pos = np.cumsum(np.tile([[0.01, 0.0, 0.0]], (10, 1)), axis=0)  # 0.5 m/s along x
    pos[6:] = pos[5]  # still from frame 6 on
    valid_frames = np.ones(10, bool)
    valid_frames[3] = False
    _, valid, held, speed = task_directions(pos, valid_frames, FPS, min_speed_m_s=0.05, hold_frames=10)
    # Frame 3 is invalid and so are the differences that touch it; frame 5 is measured again, then held.
    assert list(valid) == [False, True, True, False, False, True, True, True, True, True]
    assert list(held) == [False] * 6 + [True] * 4
    assert np.isnan(speed[3]) and np.isnan(speed[4])
    valid_frames[7] = False  # an invalid frame ends the hold for good
    _, valid, _, _ = task_directions(pos, valid_frames, FPS, min_speed_m_s=0.05, hold_frames=10)
    assert list(valid[5:]) == [True, True, False, False, False]


# ------------------------------------------------------------------------------------------- the whole result


def test_outputs_equal_their_formulas(gate_map, params):
    motion = synthetic_arm_motion(300, FPS, seed=4)
    result = compute_gate(motion, gate_map, params)
    assert result.gate.shape == (300,) and result.g_arm.shape == result.c_arm.shape == (300, 2)
    assert result.direction_torso.shape == (300, 2, 3)
    for a, arm in enumerate(("left", "right")):
        chain = gate_map.chains[arm]
        kin = arm_kinematics(chain, motion.joint_pos_rad[:, chain.joint_columns])
        np.testing.assert_allclose(result.wrist_pos_torso_m[:, a], kin.pos_torso_m, atol=1e-15)
        velocity = np.diff(kin.pos_torso_m, axis=0) * FPS
        speed = np.linalg.norm(velocity, axis=1)
        measured = speed >= params.min_speed_m_s
        assert measured.mean() > 0.9
        d = result.direction_torso[1:, a][measured]
        np.testing.assert_allclose(d, velocity[measured] / speed[measured, None], atol=1e-12)
        valid = result.direction_valid[:, a]
        jac = kin.jacobian_torso[valid]
        cap = (jac * chain.velocity_limit_rad_s**2) @ jac.transpose(0, 2, 1)
        cap += params.damping_lambda_m_s**2 * np.eye(3)
        dv = result.direction_torso[valid, a]
        c = np.einsum("ni,nij,nj->n", dv, np.linalg.inv(cap), dv) ** -0.5
        np.testing.assert_allclose(result.c_arm[valid, a], c, rtol=1e-9)
        c_ref = gate_map.lookup(arm, kin.pos_torso_m[valid], dv)
        np.testing.assert_array_equal(result.c_ref_arm[valid, a], c_ref)
        g = 1.0 - np.clip(c / (c_ref + params.epsilon_m_s), 0.0, 1.0)
        np.testing.assert_allclose(result.g_arm[valid, a], np.where(np.isnan(c_ref), 0.0, g), atol=1e-12)
        assert np.all(result.g_arm[~valid, a] == 0) and np.all(np.isnan(result.c_arm[~valid, a]))
    np.testing.assert_array_equal(result.gate, result.g_arm.max(axis=1))
    assert np.all((result.gate >= 0) & (result.gate <= 1))


def test_no_reference_means_gate_zero():
    """With a very sparse map most voxels are empty: there c_ref is NaN and the arm's gate is 0."""
    params = GateParams.defaults().with_overrides(num_samples=300, voxel_size_m=0.03)
    sparse = build_gate_map(params)
    result = compute_gate(synthetic_arm_motion(200, FPS, seed=5), sparse, params)
    missing = result.direction_valid & ~result.reference_valid
    assert missing.sum() > 50
    assert np.all(np.isnan(result.c_ref_arm[missing])) and np.all(result.g_arm[missing] == 0)
    assert np.all(np.isfinite(result.c_arm[missing]))
    assert np.all(np.isfinite(result.gate))


def test_invalid_frames_have_no_direction(gate_map, params):
    motion = synthetic_arm_motion(60, FPS, seed=6)
    frame_valid = np.ones(60, bool)
    frame_valid[20:23] = False
    result = compute_gate(motion.replace(frame_valid=frame_valid), gate_map, params)
    assert not result.direction_valid[20:24].any() and np.all(result.gate[20:24] == 0)
    assert result.direction_valid[24:].all()


def test_map_parameters_must_match(gate_map, params):
    with pytest.raises(GateMapError, match="map parameters"):
        compute_gate(synthetic_arm_motion(10, FPS, 0), gate_map, params.with_overrides(damping_lambda_m_s=0.2))
    result = compute_gate(synthetic_arm_motion(10, FPS, 0), gate_map, params.with_overrides(hold_frames=0))
    assert not result.direction_held.any()


# ------------------------------------------------------------------------------------------- distribution summary


def test_gate_distribution_known_answer():
    gate = np.array([0.0, 0.0, 0.2, 0.6, 1.0, 0.9, np.nan, 0.0])
    valid = np.array([True, True, True, True, True, False, True, False])
    summary = gate_distribution(gate, valid)  # over [0, 0, 0.2, 0.6, 1.0]
    assert summary["frames"] == 5
    assert summary["fraction_zero"] == pytest.approx(0.4) and summary["fraction_above_half"] == pytest.approx(0.4)
    assert summary["mean"] == pytest.approx(0.36)
    assert summary["quantiles"]["q50"] == pytest.approx(0.2) and summary["quantiles"]["q90"] == pytest.approx(0.84)
    assert set(summary["quantiles"]) == {"q10", "q25", "q50", "q75", "q90"}
    line = format_gate_distribution(summary)
    assert "5 frames" in line and "g = 0 on 40.0%" in line and "g > 0.5 on 40.0%" in line
    empty = gate_distribution(gate, np.zeros(8, bool))
    assert empty["frames"] == 0 and empty["mean"] is None
    assert format_gate_distribution(empty) == "no frame with a task direction"
    with pytest.raises(ValueError, match="gate and valid"):
        gate_distribution(gate, valid[:3])


def test_gate_is_rarely_zero_where_a_direction_is_defined(gate_map, params):
    """On a smooth arm motion the exact-direction reference leaves g = 0 on few frames (the nearest-of-64-direction
    reference underestimated c_ref and clipped many frames to 0)."""
    result = compute_gate(synthetic_arm_motion(1000, FPS, seed=7), gate_map, params)
    summary = gate_distribution(result.gate, result.direction_valid.any(axis=1))
    assert summary["frames"] > 900
    assert summary["fraction_zero"] < 0.05 and 0.02 < summary["mean"] < 0.9


def test_pose_aware_map_looks_up_the_hand_axis(params):
    """With orientation bins, c_ref is the lookup at the wrist position AND its hand (x) axis of each frame."""
    pose_params = params.with_overrides(orientation_bins=6, num_samples=60000)
    pose_map = build_gate_map(pose_params)
    motion = synthetic_arm_motion(200, FPS, seed=8)
    result = compute_gate(motion, pose_map, pose_params)
    assert result.reference_valid[result.direction_valid].mean() > 0.9
    for a, arm in enumerate(("left", "right")):
        chain = pose_map.chains[arm]
        _, _, axes = arm_kinematics_components(chain, motion.joint_pos_rad[:, chain.joint_columns], with_axes=True)
        valid = result.direction_valid[:, a]
        expected = pose_map.lookup(
            arm, result.wrist_pos_torso_m[valid, a], result.direction_torso[valid, a], axes[0].T[valid]
        )
        np.testing.assert_array_equal(result.c_ref_arm[valid, a], expected)
        flipped = pose_map.lookup(
            arm, result.wrist_pos_torso_m[valid, a], result.direction_torso[valid, a], -axes[0].T[valid]
        )  # another bin: another reference
        assert not np.allclose(np.nan_to_num(flipped), np.nan_to_num(expected))
