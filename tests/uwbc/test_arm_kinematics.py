"""Arm chains: FK and position Jacobian equal pinocchio's; C and c equal their textbook formulas."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbdata.robot import g1
from wbdata.robot.model import build_pinocchio_model, pinocchio_configuration
from wbdata.uwbc.arm_kinematics import (
    ARMS,
    arm_chain,
    arm_joint_positions,
    arm_kinematics,
    arm_kinematics_components,
    directional_capability,
    directional_capability_set,
    symmetric_matrix,
    velocity_capability,
)


def random_robot_configurations(description, count: int, seed: int):
    """Root pose and all joints random (joints uniform within limits): the torso frame moves, the arms too."""
    rng = np.random.default_rng(seed)
    limits = np.array([j.position_limits_rad for j in description.actuated_joints])
    joint_pos = rng.uniform(limits[:, 0], limits[:, 1], size=(count, len(limits)))
    quat = rng.normal(size=(count, 4))
    return rng.uniform(-2, 2, size=(count, 3)), quat / np.linalg.norm(quat, axis=1, keepdims=True), joint_pos


def pinocchio_arm(model, data, q, chain):
    """(pos (3,), jac (3, 7)) of the wrist origin in the torso frame, by pinocchio."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    torso, wrist = data.oMf[model.getFrameId(chain.base_frame)], data.oMf[model.getFrameId(chain.end_frame)]
    columns = [model.joints[model.getJointId(name)].idx_v for name in chain.joint_names]
    jac_world = pin.getFrameJacobian(model, data, model.getFrameId(chain.end_frame), pin.LOCAL_WORLD_ALIGNED)[:3]
    return torso.rotation.T @ (wrist.translation - torso.translation), torso.rotation.T @ jac_world[:, columns]


@pytest.mark.parametrize("hands", [None, "dex3"], ids=["29dof", "dex3"])
@pytest.mark.parametrize("arm", ARMS)
def test_fk_and_jacobian_equal_pinocchio(arm, hands):
    description = g1(hands)
    model = build_pinocchio_model(description)
    data = model.createData()
    chain = arm_chain(description, arm)
    root_pos, root_quat, joint_pos = random_robot_configurations(description, 40, seed=7)
    q_pin = pinocchio_configuration(model, description, root_pos, root_quat, joint_pos)
    columns = [description.actuated_joint_names.index(name) for name in chain.joint_names]
    kin = arm_kinematics(chain, joint_pos[:, columns])
    for k in range(len(q_pin)):
        pos, jac = pinocchio_arm(model, data, q_pin[k], chain)
        np.testing.assert_allclose(kin.pos_torso_m[k], pos, atol=1e-9, rtol=0)
        np.testing.assert_allclose(kin.jacobian_torso[k], jac, atol=1e-9, rtol=0)


def test_chain_is_the_sdk_arm_joints_with_their_limits():
    description = g1()
    for arm, first in (("left", 15), ("right", 22)):
        chain = arm_chain(description, arm)
        assert chain.base_frame == "torso_link" and chain.end_frame == f"{arm}_wrist_yaw_link"
        np.testing.assert_array_equal(chain.joint_columns, np.arange(first, first + 7))
        assert chain.joint_names == description.actuated_joint_names[first : first + 7]
        joints = [description.joint(name) for name in chain.joint_names]
        np.testing.assert_array_equal(chain.velocity_limit_rad_s, [j.velocity_limit_rad_s for j in joints])
        np.testing.assert_array_equal(chain.velocity_limit_rad_s, [37, 37, 37, 37, 37, 22, 22])
        np.testing.assert_array_equal(chain.lower_rad, [j.position_limits_rad[0] for j in joints])
        q29 = np.arange(58.0).reshape(2, 29)
        np.testing.assert_array_equal(arm_joint_positions(chain, q29), q29[:, first : first + 7])


def test_blocks_and_components_agree():
    chain = arm_chain(g1(), "left")
    q = np.random.default_rng(3).uniform(chain.lower_rad, chain.upper_rad, size=(9000, 7))  # > 2 blocks
    kin = arm_kinematics(chain, q)
    pos, jac = arm_kinematics_components(chain, q[5000:5010])
    np.testing.assert_array_equal(kin.pos_torso_m[5000:5010], pos.T)
    np.testing.assert_array_equal(kin.jacobian_torso[5000:5010], jac.transpose(2, 0, 1))
    single = arm_kinematics(chain, q[5003])
    np.testing.assert_allclose(single.pos_torso_m[0], kin.pos_torso_m[5003], atol=1e-15)


def test_jacobian_matches_finite_differences():
    chain = arm_chain(g1(), "right")
    q = np.random.default_rng(4).uniform(chain.lower_rad, chain.upper_rad, size=(5, 7))
    jac = arm_kinematics(chain, q).jacobian_torso
    step = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = step
        numeric = (arm_kinematics(chain, q + dq).pos_torso_m - arm_kinematics(chain, q - dq).pos_torso_m) / (2 * step)
        np.testing.assert_allclose(jac[:, :, i], numeric, atol=1e-8)


def test_capability_equals_the_textbook_formulas():
    chain = arm_chain(g1(), "left")
    rng = np.random.default_rng(5)
    q = rng.uniform(chain.lower_rad, chain.upper_rad, size=(200, 7))
    lam = 0.05
    _, jac_components = arm_kinematics_components(chain, q)
    entries = velocity_capability(jac_components, chain.velocity_limit_rad_s, lam)
    jac = arm_kinematics(chain, q).jacobian_torso
    qdot2 = np.diag(chain.velocity_limit_rad_s**2)
    cap = jac @ qdot2 @ jac.transpose(0, 2, 1) + lam**2 * np.eye(3)
    np.testing.assert_allclose(symmetric_matrix(entries), cap, rtol=1e-12, atol=1e-12)

    directions = rng.normal(size=(200, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    inverse = np.linalg.inv(cap)
    expected = np.einsum("ni,nij,nj->n", directions, inverse, directions) ** -0.5
    np.testing.assert_allclose(directional_capability(entries, directions), expected, rtol=1e-9)
    expected_set = np.einsum("di,nij,dj->nd", directions[:12], inverse, directions[:12]) ** -0.5
    np.testing.assert_allclose(directional_capability_set(entries, directions[:12]), expected_set, rtol=1e-9)


def test_capability_known_answers():
    """A Jacobian that moves x with joint 0 only and never moves z: c_x = sqrt(qdot_0^2 + lambda^2), c_z = lambda."""
    jac = np.zeros((3, 7, 1))
    jac[0, 0, 0] = 0.3  # m/rad
    jac[1, 1, 0] = 0.2
    qdot = np.array([2.0, 5.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    lam = 0.1
    entries = velocity_capability(jac, qdot, lam)
    c = directional_capability_set(entries, np.eye(3))[0]
    np.testing.assert_allclose(c, [np.hypot(0.6, lam), np.hypot(1.0, lam), lam], rtol=1e-12)


def test_bad_inputs_raise_clear_errors():
    description = g1()
    with pytest.raises(ValueError, match="arm"):
        arm_chain(description, "middle")
    with pytest.raises(ValueError, match=r"joint_pos_rad: expected shape \(N, 7\)"):
        arm_kinematics(arm_chain(description, "left"), np.zeros((4, 6)))
