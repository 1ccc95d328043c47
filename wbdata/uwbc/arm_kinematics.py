"""Arm chains of the robot description: batched forward kinematics, position Jacobian and velocity capability.

Each arm is the serial chain ``torso_link`` (the chain's base frame) -> 7 revolute joints -> ``<arm>_wrist_yaw_link``
(the frame roles ``torso`` and ``<arm>_wrist`` of the description). For N arm configurations at once this module
gives

- the wrist (end-effector) origin position in the torso frame, ``(N, 3)`` m, and
- its 3x7 position Jacobian in the torso frame, ``(N, 3, 7)`` m/rad (columns in the chain's joint order, which is
  the Unitree SDK order of that arm's joints),

plus the damped, speed-limit-weighted velocity ellipsoid of the coordination gate (UWBC spec, "Coordination gate"):
``C = J Qdot^2 J^T + lambda^2 I`` (m^2/s^2) and the radius of that ellipsoid along a unit direction,
``c = (d^T C^-1 d)^(-1/2)`` (m/s).

Why hand-written instead of pinocchio: the gate needs FK + Jacobian of both 7-joint chains at every frame of every
motion, and the map build needs them for ~10^6 sampled configurations. pinocchio works one configuration per Python
call over the whole 29-joint tree: a per-frame gate loop on it measured ~15k frames/s on one core (below the 20k
target), against ~450k frames/s for ``compute_gate`` on this numpy loop over the 7 joints, vectorised over
configurations (~1 us per arm configuration for FK + Jacobian). Tests hold the result equal to pinocchio's
``computeFrameJacobian`` within 1e-9.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbdata.robot.description import RobotDescription

#: The arms, in the order of every (.., 2, ..) array of the gate: 0 = left, 1 = right.
ARMS: tuple[str, str] = ("left", "right")
#: Frame role of the chains' base frame, and the per-arm role of the end-effector frame ("left_wrist", ...).
BASE_ROLE = "torso"
END_ROLE_SUFFIX = "_wrist"
NUM_ARM_JOINTS = 7


@dataclass(frozen=True, eq=False)
class ArmChain:
    """The serial chain of one arm, from the torso frame to the wrist frame, as constant arrays.

    Attributes:
        arm: 'left' or 'right'.
        base_frame: name of the base frame (torso_link); every position and Jacobian is expressed in it.
        end_frame: name of the end-effector frame (<arm>_wrist_yaw_link).
        joint_names: (7,) the chain's revolute joints, base to tip.
        joint_columns: (7,) their columns in a (T, 29) SDK-order joint array (``RobotMotion.joint_pos_rad``).
        origin_pos_m: (7, 3) each joint frame's origin in its parent joint's child frame (the base frame for
            the first joint), m; fixed joints between revolute joints are folded in.
        origin_rot: (7, 3, 3) the same frames' orientations at q = 0.
        axis: (7, 3) unit rotation axes, in each joint's child frame.
        end_pos_m: (3,) end-effector origin in the last joint's child frame, m (zero when it is that frame).
        lower_rad, upper_rad: (7,) position limits, rad (URDF).
        velocity_limit_rad_s: (7,) joint speed limits, rad/s (URDF): the diagonal of Qdot.
        gemm_constants: (7, 11, 3) per joint, derived from the above for :func:`arm_kinematics_components`.
    """

    arm: str
    base_frame: str
    end_frame: str
    joint_names: tuple[str, ...]
    joint_columns: np.ndarray
    origin_pos_m: np.ndarray
    origin_rot: np.ndarray
    axis: np.ndarray
    end_pos_m: np.ndarray
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_limit_rad_s: np.ndarray
    gemm_constants: np.ndarray = field(repr=False)


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


def _origin_transform(origin) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(origin.xyz_m, dtype=np.float64), origin.rotation_matrix()


def arm_chain(description: RobotDescription, arm: str) -> ArmChain:
    """The chain of ``arm`` ('left' or 'right') in ``description``, from its frame roles.

    Raises:
        ValueError: unknown arm, or the path from the base frame to the wrist frame is not 7 revolute joints.
    """
    if arm not in ARMS:
        raise ValueError(f"arm: expected one of {ARMS}, got {arm!r}")
    base = description.frame(BASE_ROLE)
    end = description.frame(arm + END_ROLE_SUFFIX)
    try:
        path = description.joint_path(base, end)
    except KeyError as exc:
        raise ValueError(exc.args[0]) from None

    # Fold each fixed joint into the next joint's origin (or into the end offset after the last revolute joint).
    pending_t, pending_r = np.zeros(3), np.eye(3)
    origins_t, origins_r, axes, revolute = [], [], [], []
    for joint in path:
        t, r = _origin_transform(joint.origin)
        t, r = pending_t + pending_r @ t, pending_r @ r
        if joint.type == "revolute":
            origins_t.append(t)
            origins_r.append(r)
            axes.append(np.asarray(joint.axis, dtype=np.float64))
            revolute.append(joint)
            pending_t, pending_r = np.zeros(3), np.eye(3)
        else:
            pending_t, pending_r = t, r
    if len(revolute) != NUM_ARM_JOINTS:
        raise ValueError(
            f"the {arm} arm chain {base} -> {end} has {len(revolute)} revolute joints, expected {NUM_ARM_JOINTS}"
        )
    actuated = description.actuated_joint_names
    origin_pos, origin_rot, axis = np.stack(origins_t), np.stack(origins_r), np.stack(axes)
    return ArmChain(
        arm=arm,
        base_frame=base,
        end_frame=end,
        joint_names=tuple(j.name for j in revolute),
        joint_columns=_frozen(np.array([actuated.index(j.name) for j in revolute])),
        origin_pos_m=_frozen(origin_pos),
        origin_rot=_frozen(origin_rot),
        axis=_frozen(axis),
        end_pos_m=_frozen(pending_t),
        lower_rad=_frozen(np.array([j.position_limits_rad[0] for j in revolute])),
        upper_rad=_frozen(np.array([j.position_limits_rad[1] for j in revolute])),
        velocity_limit_rad_s=_frozen(np.array([j.velocity_limit_rad_s for j in revolute])),
        gemm_constants=_frozen(_joint_constants(origin_pos, origin_rot, axis)),
    )


def arm_chains(description: RobotDescription) -> dict[str, ArmChain]:
    """``{'left': chain, 'right': chain}``."""
    return {arm: arm_chain(description, arm) for arm in ARMS}


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class ArmKinematics:
    """Wrist position and position Jacobian of N configurations of one arm, in the torso (chain base) frame.

    Attributes:
        pos_torso_m: (N, 3) end-effector origin, m.
        jacobian_torso: (N, 3, 7) d pos_torso_m / d q, m/rad, columns in the chain's joint order.
    """

    pos_torso_m: np.ndarray
    jacobian_torso: np.ndarray


#: Configurations per block of :func:`arm_kinematics_components` calls: keeps the working set in cache
#: (measured: 4096 is ~2x faster per configuration than one block of 10^5).
BLOCK_CONFIGURATIONS = 4096


def _joint_constants(origin_pos_m: np.ndarray, origin_rot: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(7, 11, 3) per joint the rows [t, R0 a, R0, R0 K, R0 K^2] transposed, for one GEMM per joint.

    With R the parent frame's rotation, the joint frame is at p + R t with axis R R0 a, and its child rotation is
    R R0 Rot(a, q) = R R0 + sin q (R R0 K) + (1 - cos q) (R R0 K^2) (Rodrigues, K = skew(a)).
    """
    rows = []
    for t, r0, a in zip(origin_pos_m, origin_rot, axis):
        k = _skew(a)
        rows.append(np.concatenate([t[:, None], (r0 @ a)[:, None], r0, r0 @ k, r0 @ k @ k], axis=1).T)
    return np.stack(rows)


def _check_arm_q(joint_pos_rad: np.ndarray) -> np.ndarray:
    q = np.asarray(joint_pos_rad, dtype=np.float64)
    if q.ndim == 1:
        q = q[None]
    if q.ndim != 2 or q.shape[1] != NUM_ARM_JOINTS:
        raise ValueError(f"joint_pos_rad: expected shape (N, {NUM_ARM_JOINTS}), got {np.shape(joint_pos_rad)}")
    return q


def arm_kinematics_components(
    chain: ArmChain, joint_pos_rad: np.ndarray, with_axes: bool = False
) -> tuple[np.ndarray, ...]:
    """Component-major FK and Jacobian: ``pos`` (3, N) m and ``jac`` (3, 7, N) m/rad, in the torso frame.

    The layout the gate and the map build compute in (every operation is then one contiguous numpy op over N).
    Rotations are carried as Rt[k, i, n] = R_n[i, k], so that each joint is one (11, 3) @ (3, 3N) GEMM.

    Args:
        joint_pos_rad: (N, 7) the chain's joint positions, rad.
        with_axes: also return ``axes`` (3, 3, N): ``axes[k, :, n]`` is the unit k-th axis (x, y, z) of the
            end-effector frame of configuration n in the torso frame (the columns of its rotation matrix).
    """
    q = _check_arm_q(joint_pos_rad)
    n = q.shape[0]
    consts = chain.gemm_constants
    sin, one_minus_cos = np.sin(q).T.copy(), (1.0 - np.cos(q)).T.copy()
    joint_pos = np.empty((NUM_ARM_JOINTS, 3, n))
    joint_axis = np.empty((NUM_ARM_JOINTS, 3, n))
    pos = np.zeros((3, n))
    rot_t = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, n))
    for i in range(NUM_ARM_JOINTS):
        x = (consts[i] @ rot_t.reshape(3, 3 * n)).reshape(11, 3, n)
        pos = pos + x[0]
        joint_pos[i] = pos
        joint_axis[i] = x[1]
        rot_t = x[2:5]
        x[5:8] *= sin[i]
        x[8:11] *= one_minus_cos[i]
        rot_t += x[5:8]
        rot_t += x[8:11]
    end = pos + np.einsum("kin,k->in", rot_t, chain.end_pos_m)
    # Revolute joint i moves the end point with velocity axis_i x (end - joint_i) per unit joint rate.
    r = end[None] - joint_pos
    a = joint_axis
    jac = np.empty((3, NUM_ARM_JOINTS, n))
    jac[0] = a[:, 1] * r[:, 2] - a[:, 2] * r[:, 1]
    jac[1] = a[:, 2] * r[:, 0] - a[:, 0] * r[:, 2]
    jac[2] = a[:, 0] * r[:, 1] - a[:, 1] * r[:, 0]
    if with_axes:
        return end, jac, rot_t
    return end, jac


def arm_kinematics(chain: ArmChain, joint_pos_rad: np.ndarray) -> ArmKinematics:
    """Forward kinematics and position Jacobian of ``chain`` for N configurations.

    Args:
        joint_pos_rad: (N, 7) the chain's joint positions, rad (chain order = SDK order of the arm), or (7,).

    Raises:
        ValueError: wrong shape.
    """
    q = _check_arm_q(joint_pos_rad)
    pos = np.empty((q.shape[0], 3))
    jac = np.empty((q.shape[0], 3, NUM_ARM_JOINTS))
    for start in range(0, q.shape[0], BLOCK_CONFIGURATIONS):
        block = slice(start, start + BLOCK_CONFIGURATIONS)
        p, j = arm_kinematics_components(chain, q[block])
        pos[block] = p.T
        jac[block] = j.transpose(2, 0, 1)
    return ArmKinematics(pos_torso_m=pos, jacobian_torso=jac)


def arm_joint_positions(chain: ArmChain, joint_pos_rad: np.ndarray) -> np.ndarray:
    """(T, 7) the chain's columns of a (T, 29) SDK-order joint array."""
    return np.asarray(joint_pos_rad)[:, chain.joint_columns]


#: Order of the 6 unique entries of a symmetric 3x3 matrix in every "entries" array of this module.
SYMMETRIC_ENTRIES = ("xx", "yy", "zz", "xy", "xz", "yz")


def velocity_capability(
    jacobian_components: np.ndarray, velocity_limit_rad_s: np.ndarray, damping_lambda_m_s: float
) -> np.ndarray:
    """(6, N) the entries (:data:`SYMMETRIC_ENTRIES`) of ``C = J Qdot^2 J^T + lambda^2 I``, m^2/s^2.

    C is symmetric positive definite for lambda > 0; its ellipsoid {v : v^T C^-1 v <= 1} is the set of end-effector
    velocities reachable within the joint speed limits (plus the damping ball of radius lambda).

    Args:
        jacobian_components: (3, 7, N) position Jacobians (component-major, from :func:`arm_kinematics_components`),
            m/rad.
        velocity_limit_rad_s: (7,) joint speed limits (Qdot = diag of these), rad/s.
        damping_lambda_m_s: lambda, m/s.
    """
    scaled = jacobian_components * np.asarray(velocity_limit_rad_s, dtype=np.float64)[None, :, None]
    lam2 = damping_lambda_m_s**2
    x, y, z = scaled[0], scaled[1], scaled[2]
    return np.stack(
        [
            np.einsum("kn,kn->n", x, x) + lam2,
            np.einsum("kn,kn->n", y, y) + lam2,
            np.einsum("kn,kn->n", z, z) + lam2,
            np.einsum("kn,kn->n", x, y),
            np.einsum("kn,kn->n", x, z),
            np.einsum("kn,kn->n", y, z),
        ]
    )


def symmetric_matrix(entries: np.ndarray) -> np.ndarray:
    """(N, 3, 3) symmetric matrices from their (6, N) entries (:data:`SYMMETRIC_ENTRIES`)."""
    xx, yy, zz, xy, xz, yz = entries
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)


def _adjugate(entries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(6, N) adjugate entries and (N,) determinants of symmetric 3x3 matrices given as (6, N) entries.

    Closed-form 3x3 inverse (adjugate / determinant), hand-written because ``np.linalg.inv`` on stacked 3x3 blocks
    is a LAPACK call per block (measured ~18x slower over N); the matrices here are symmetric positive definite
    (lambda > 0), so the determinant is > 0.
    """
    a, d, f, b, c, e = entries  # xx, yy, zz, xy, xz, yz
    adj = np.stack([d * f - e * e, a * f - c * c, a * d - b * b, c * e - b * f, b * e - c * d, b * c - a * e])
    det = a * adj[0] + b * adj[3] + c * adj[4]
    return adj, det


def quadratic_weights(direction: np.ndarray) -> np.ndarray:
    """(6, ...) weights w with d^T S d = sum_k w_k S_k over the entries of a symmetric S, for directions (3, ...)."""
    x, y, z = direction
    return np.stack([x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z])


def inverse_entries(entries: np.ndarray) -> np.ndarray:
    """(6, N) the entries of C^-1 (s^2/m^2) of symmetric positive definite C given as (6, N) entries, m^2/s^2
    (then ``c = (d^T C^-1 d)^(-1/2)`` = ``quadratic_weights(d) . inverse``^(-1/2))."""
    adj, det = _adjugate(entries)
    return adj / det


def directional_capability(entries: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(N,) ``c = (d^T C^-1 d)^(-1/2)``, m/s: the radius of the velocity ellipsoid C along each unit direction.

    Args:
        entries: (6, N) entries of C (from :func:`velocity_capability`), m^2/s^2.
        direction: (N, 3) unit directions, in C's frame.
    """
    adj, det = _adjugate(entries)
    return np.sqrt(det / np.einsum("kn,kn->n", adj, quadratic_weights(np.asarray(direction, dtype=np.float64).T)))


def directional_capability_set(entries: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(N, D) ``c`` of each of N matrices (entries (6, N)) along each of the unit ``directions`` (D, 3), m/s."""
    adj, det = _adjugate(entries)
    weights = quadratic_weights(np.asarray(directions, dtype=np.float64).T)  # (6, D)
    return np.sqrt(det[:, None] / (adj.T @ weights))
