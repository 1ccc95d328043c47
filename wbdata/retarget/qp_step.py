"""One step of the retargeting IK, compiled: placo's QP for the IK's tasks and separation rows, solved exactly.

The step is the minimiser of

    sum_k w_pos[k] |J_pos,k dq - (p*_k - p_k)|^2 + w_ori[k] |J_ori,k dq - log3(R*_k R_k^T)|^2 + r |dq_joints|^2
    + 1e-8 |dq|^2 + weight sum_pairs min(0, d + n^T (J_b - J_a) dq - margin)^2

under ``lower - q <= dq_joints <= upper - q`` and ``|dq_joints| <= dt v``: what ``placo.KinematicsSolver.solve``
computes for the IK's position and orientation tasks (world-aligned frame Jacobians, placo's orientation error), its
joint regularization task, its joint position and speed limits and its soft self-collision constraint over the
frame's near pairs (:class:`SeparationPairs`; placo's slack variables eliminated: the optimal slack of a soft
inequality leaves exactly that squared hinge). ``tests/retarget/test_qp_step.py`` checks the two against each other.
Every hard constraint bounds one variable, so without separation rows the QP is a bound-constrained least squares,
which an exact active-set method solves on the 35 variables of the free-flying G1; the hinges add a semismooth Newton
iteration around it (each guess of the violated rows is a bounded least squares, warm-started from the last),
exact when the guess repeats. An overlapping pair whose depth EPA does not settle, or a guess that does not repeat
within ``_MAX_ROW_SETS``, returns None: the IK then takes placo's step.

Why by hand: placo rebuilds its problem from its task and constraint objects at every step and hands it to a
general QP solver, ~40 us a step with the kinematics update (~150 us with the self-collision rows, most of it coal's
distances through Python), most of the IK's time; the same arithmetic compiled with numba (the kinematics, Jacobians
and Cholesky factorisations written out as loops; the distances by ``wbdata.retarget.convex_distance``) takes ~20 us
(~50-80 with rows). Note placo's regularization task: its rows are sqrt(magnitude) I with the magnitude it was created
with, so a configured weight w penalises |dq_joints|^2 by w * magnitude (the IK passes that product here). The few
rotation formulas the step needs (quaternion to matrix, rotation about an axis, log3) are written out in it: numba
cannot call ``wbdata.rotations``' numpy code, and they are checked against pinocchio's.

Configurations are placo's (pinocchio's): q = [xyz, quat xyzw, joints], dq = [base linear and angular velocity in
the base frame, joints]; metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin

from wbdata.retarget.convex_distance import ConvexShapes, pair_distance, shape_poses

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}

#: placo's problem regularization (``Problem.regularization``): added to every variable's diagonal.
PROBLEM_REGULARIZATION = 1e-8

#: Guesses of the violated separation rows before a step gives up (None: placo's step instead).
_MAX_ROW_SETS = 20


@dataclass(frozen=True)
class SeparationPairs:
    """The shape pairs whose separation rows a step holds: placo's soft ``AvoidSelfCollisionsConstraint`` (its slack
    eliminated). For each pair k closer than ``trigger_m`` (their distance d_k and nearest points p_a, p_b by
    :func:`wbdata.retarget.convex_distance.pair_distance`) the step's objective adds
    ``weight * min(0, d_k + n_k^T (J_b(p_b) - J_a(p_a)) dq - margin_m)^2``, n_k the unit vector from p_a to p_b and
    J the Jacobian of a point's world velocity: the row placo builds from coal's distance.

    Attributes:
        shapes: the robot's collision shapes; candidates: (P, 2) shape pairs; near: (m,) the indices of the step's
            pairs among them.
        directions, hints: (P, 3), (P, 2) each candidate's distance search state, updated by every step (see
            :func:`wbdata.retarget.convex_distance.pair_distance`).
        margin_m: the distance each row asks for; trigger_m: pairs farther than this hold no row; weight: the rows'
            QP weight.
    """

    shapes: ConvexShapes
    candidates: np.ndarray
    near: np.ndarray
    directions: np.ndarray
    hints: np.ndarray
    margin_m: float
    trigger_m: float
    weight: float


_NO_SHAPES = ConvexShapes(
    kind=np.zeros(0, dtype=np.int64),
    joint=np.zeros(0, dtype=np.int64),
    rotation=np.zeros((0, 3, 3)),
    translation_m=np.zeros((0, 3)),
    size_m=np.zeros((0, 3)),
    vertex_offset=np.zeros(1, dtype=np.int64),
    vertices_m=np.zeros((0, 3)),
    neighbor_offset=np.zeros(1, dtype=np.int64),
    neighbors=np.zeros(0, dtype=np.int64),
    bound_center_m=np.zeros((0, 3)),
    bound_radius_m=np.zeros(0),
    names=(),
)
_NO_PAIRS = SeparationPairs(
    _NO_SHAPES,
    np.zeros((0, 2), dtype=np.int64),
    np.zeros(0, dtype=np.int64),
    np.zeros((0, 3)),
    np.zeros((0, 2), dtype=np.int64),
    0.0,
    0.0,
    0.0,
)


@dataclass(frozen=True)
class KinematicTree:
    """A pinocchio model with a free-flyer (joint 1) and revolute joints about x, y or z, as arrays, and the frames
    the IK tracks. Joint arrays are indexed by pinocchio joint id (0: the universe, unused).

    Attributes:
        parent: (nj,) parent joint ids.
        placement_rotation, placement_translation_m: (nj, 3, 3), (nj, 3) each joint's placement in its parent.
        axis: (nj, 3) revolute axis in the joint frame (zero for the universe and the free-flyer).
        q_index, v_index: (nj,) the joint's first index in q and in dq.
        frame_joint: (K,) the joint each tracked frame is attached to.
        frame_rotation, frame_translation_m: (K, 3, 3), (K, 3) the frames' placements in their joints.
    """

    parent: np.ndarray
    placement_rotation: np.ndarray
    placement_translation_m: np.ndarray
    axis: np.ndarray
    q_index: np.ndarray
    v_index: np.ndarray
    frame_joint: np.ndarray
    frame_rotation: np.ndarray
    frame_translation_m: np.ndarray

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays, in the field order (the compiled functions take them so)."""
        return (
            self.parent,
            self.placement_rotation,
            self.placement_translation_m,
            self.axis,
            self.q_index,
            self.v_index,
            self.frame_joint,
            self.frame_rotation,
            self.frame_translation_m,
        )

    @classmethod
    def of_model(cls, model: pin.Model, frame_names: tuple[str, ...]) -> KinematicTree:
        """Raises ValueError for a model this step does not cover (joint 1 not a free-flyer, another joint type)."""
        nj = model.njoints
        if nj < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ValueError("KinematicTree: joint 1 must be the free-flyer")
        axis = np.zeros((nj, 3))
        for j in range(2, nj):
            kind = model.joints[j].shortname()
            if kind not in _AXES:
                raise ValueError(
                    f"KinematicTree: joint '{model.names[j]}' is a {kind}, not a revolute joint about x/y/z"
                )
            axis[j] = _AXES[kind]
        frames = [model.frames[model.getFrameId(name)] for name in frame_names]
        return cls(
            parent=np.array(model.parents, dtype=np.int64),
            placement_rotation=np.array([model.jointPlacements[j].rotation for j in range(nj)]),
            placement_translation_m=np.array([model.jointPlacements[j].translation for j in range(nj)]),
            axis=axis,
            q_index=np.array([max(model.joints[j].idx_q, 0) for j in range(nj)], dtype=np.int64),
            v_index=np.array([max(model.joints[j].idx_v, 0) for j in range(nj)], dtype=np.int64),
            frame_joint=np.array([f.parentJoint for f in frames], dtype=np.int64),
            frame_rotation=np.array([f.placement.rotation for f in frames]),
            frame_translation_m=np.array([f.placement.translation for f in frames]),
        )


def qp_step(
    tree: KinematicTree,
    q: np.ndarray,
    target_pos_world_m: np.ndarray,
    target_rot_world: np.ndarray,
    pos_weight: np.ndarray,
    ori_weight: np.ndarray,
    joint_regularization: float,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
    step_bound_rad: np.ndarray,
    separation: SeparationPairs | None = None,
) -> np.ndarray | None:
    """(nv,) the step from ``q`` ((nq,)) towards (K, 3) target positions and (K, 3, 3) rotations of the tree's frames;
    None where the step needs placo's (see the module docstring): a pair of ``separation`` overlaps, or its rows'
    active set did not settle.

    Args:
        pos_weight, ori_weight: (K,) QP weights (0: no task).
        joint_regularization: r, the weight of |dq_joints|^2.
        lower_rad, upper_rad: (nq - 7,) joint position bounds of q + dq; step_bound_rad: (nv - 6,) |dq_joints|
            bound (dt v).
        separation: the shape pairs whose separation rows the step holds (None: none).
    """
    separation = separation or _NO_PAIRS
    shapes = separation.shapes
    step, settled = _step(
        tree.parent,
        tree.placement_rotation,
        tree.placement_translation_m,
        tree.axis,
        tree.q_index,
        tree.v_index,
        tree.frame_joint,
        tree.frame_rotation,
        tree.frame_translation_m,
        q,
        target_pos_world_m,
        target_rot_world,
        pos_weight,
        ori_weight,
        float(joint_regularization),
        lower_rad,
        upper_rad,
        step_bound_rad,
        shapes.arrays(),
        separation.candidates,
        separation.near,
        separation.directions,
        separation.hints,
        float(separation.margin_m),
        float(separation.trigger_m),
        float(separation.weight),
    )
    return step if settled else None


def joint_poses(tree: KinematicTree, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tree's joints' world rotations (nj, 3, 3) and origins (nj, 3), m, at configuration ``q`` ((nq,))."""
    rot, org, _ = _joint_poses(
        tree.parent, tree.placement_rotation, tree.placement_translation_m, tree.axis, tree.q_index, q
    )
    return rot, org


@numba.njit(cache=True, inline="always")
def _point_jacobian(jac, columns, joint, point, parent, rot, org, axis_column, v_index):
    """The Jacobian of a point ``point`` ((3,) world, m) fixed on joint ``joint``'s body, for the tree posed in
    ``rot``, ``org``, into the columns of ``jac`` ((6, nv): rows 0-2 the point's world velocity, 3-5 the body's
    angular velocity; placo's world-aligned frame Jacobian, and ``joint_jacobian`` moved to the point) that the
    joint's chain moves, listed in ``columns``; how many. The other columns are left as they were."""
    count = 0
    i = joint
    while i > 1:  # revolute ancestors: a x (p - c) per radian, a
        col = v_index[i]
        a = axis_column[i]
        ax, ay, az = rot[i, 0, a], rot[i, 1, a], rot[i, 2, a]
        dx, dy, dz = point[0] - org[i, 0], point[1] - org[i, 1], point[2] - org[i, 2]
        jac[0, col], jac[1, col], jac[2, col] = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
        jac[3, col], jac[4, col], jac[5, col] = ax, ay, az
        columns[count] = col
        count += 1
        i = parent[i]
    dx, dy, dz = point[0] - org[1, 0], point[1] - org[1, 1], point[2] - org[1, 2]
    for c in range(3):  # the free-flyer: its linear and angular velocity in the base frame
        ax, ay, az = rot[1, 0, c], rot[1, 1, c], rot[1, 2, c]
        jac[0, c], jac[1, c], jac[2, c] = ax, ay, az
        jac[3, c] = jac[4, c] = jac[5, c] = 0.0
        jac[0, 3 + c], jac[1, 3 + c], jac[2, 3 + c] = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
        jac[3, 3 + c], jac[4, 3 + c], jac[5, 3 + c] = ax, ay, az
        columns[count], columns[count + 1] = c, 3 + c
        count += 2
    return count


@numba.njit(cache=True)
def _add_point_velocity_row(row, sign, normal, count, jac, columns):
    """``row`` += sign * normal^T J: J the linear rows of a point Jacobian (:func:`_point_jacobian`, its ``count``
    columns)."""
    for u in range(count):
        col = columns[u]
        row[col] += sign * (normal[0] * jac[0, col] + normal[1] * jac[1, col] + normal[2] * jac[2, col])


@numba.njit(cache=True)
def _with_separation_rows(hessian, gradient, low, high, rows, shortfall, weight):
    """argmin of the bounded least squares (``hessian``, ``gradient``, bounds) plus the squared hinges
    ``weight * min(0, rows[k] . x - shortfall[k])^2`` (rows (m, nv)), and whether its active set settled.

    The hinges are piecewise quadratic: on a guess of the violated rows the problem is a bounded least squares with
    those rows as least-squares rows. From the step without them, each guess is the set the previous solution
    violates (a semismooth Newton iteration), until one solution violates exactly its own set: the minimiser."""
    n, m = gradient.shape[0], shortfall.shape[0]
    x, state = _zero_step_in(low, high)
    x = _bounded_least_squares_from(hessian, gradient, low, high, x, state)
    active = np.zeros(m, dtype=np.bool_)
    joint_hessian = np.empty_like(hessian)
    joint_gradient = np.empty_like(gradient)
    for _ in range(_MAX_ROW_SETS):
        changed = False
        for k in range(m):
            acc = 0.0
            for v in range(n):
                acc += rows[k, v] * x[v]
            violated = acc < shortfall[k]
            if violated != active[k]:
                active[k] = violated
                changed = True
        if not changed:
            return x, True
        joint_hessian[:, :] = hessian
        joint_gradient[:] = gradient
        for k in range(m):
            if not active[k]:
                continue
            for u in range(n):
                if rows[k, u] == 0.0:
                    continue
                joint_gradient[u] += weight * rows[k, u] * shortfall[k]
                for v in range(n):
                    joint_hessian[u, v] += weight * rows[k, u] * rows[k, v]
        x = _bounded_least_squares_from(joint_hessian, joint_gradient, low, high, x, state)
    return x, False


@numba.njit(cache=True)
def _log3_into(m, out):
    """``out`` = the rotation vector of the 3 x 3 rotation matrix ``m`` (pinocchio ``log3``)."""
    cos = min(1.0, max(-1.0, 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)))
    theta = np.arccos(cos)
    w0, w1, w2 = m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]
    if theta < np.pi - 1e-3:
        scale = 0.5 + theta * theta / 12.0 if theta < 1e-4 else 0.5 * theta / np.sin(theta)
        out[0], out[1], out[2] = w0 * scale, w1 * scale, w2 * scale
        return
    # near pi the antisymmetric part vanishes: the axis from the diagonal, its sign from sin(theta) * axis
    k = 0
    for i in range(3):
        out[i] = np.sqrt(max(0.0, (m[i, i] - cos) / (1.0 - cos)))
        if out[i] > out[k]:
            k = i
    for i in range(3):
        if i != k:
            out[i] = (m[k, i] + m[i, k]) / (2.0 * (1.0 - cos) * out[k])
    sign = -1.0 if (w0, w1, w2)[k] < 0 else 1.0
    for i in range(3):
        out[i] *= sign * theta


@numba.njit(cache=True)
def _joint_poses(parent, placement_rotation, placement_translation, axis, q_index, q):
    """The joints' world rotations (nj, 3, 3) and origins (nj, 3) at ``q``, and the column of each revolute joint's
    rotation matrix that is its axis (nj,)."""
    nj = parent.shape[0]
    rot = np.empty((nj, 3, 3))
    org = np.empty((nj, 3))
    rot[0], org[0] = np.eye(3), 0.0  # the universe
    # the free-flyer: quaternion xyzw
    x, y, z, w = q[3], q[4], q[5], q[6]
    rot[1, 0, 0], rot[1, 0, 1], rot[1, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    rot[1, 1, 0], rot[1, 1, 1], rot[1, 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    rot[1, 2, 0], rot[1, 2, 1], rot[1, 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    org[1, 0], org[1, 1], org[1, 2] = q[0], q[1], q[2]
    axis_column = np.zeros(nj, dtype=np.int64)
    m = np.empty((3, 3))
    for j in range(2, nj):
        p = parent[j]
        for r in range(3):
            org[j, r] = org[p, r]
            for c in range(3):
                org[j, r] += rot[p, r, c] * placement_translation[j, c]
                acc = 0.0
                for i in range(3):
                    acc += rot[p, r, i] * placement_rotation[j, i, c]
                m[r, c] = acc
        # times the rotation about the joint's axis (a basis vector): the other two columns turn
        a = 0 if axis[j, 0] != 0.0 else (1 if axis[j, 1] != 0.0 else 2)
        axis_column[j] = a
        b, c2 = (a + 1) % 3, (a + 2) % 3
        cos, sin = np.cos(q[q_index[j]]), np.sin(q[q_index[j]])
        for r in range(3):
            rot[j, r, a] = m[r, a]
            rot[j, r, b] = cos * m[r, b] + sin * m[r, c2]
            rot[j, r, c2] = -sin * m[r, b] + cos * m[r, c2]
    return rot, org, axis_column


@numba.njit(cache=True)
def _step(
    parent,
    placement_rotation,
    placement_translation,
    axis,
    q_index,
    v_index,
    frame_joint,
    frame_rotation,
    frame_translation,
    q,
    target_pos,
    target_rot,
    pos_weight,
    ori_weight,
    joint_regularization,
    lower,
    upper,
    step_bound,
    shapes,
    candidates,
    near,
    directions,
    hints,
    margin,
    trigger,
    row_weight,
):
    # (explicit loops throughout: numba's small matrix products and temporaries cost ~1 us each)
    nv = q.shape[0] - 1
    rot, org, axis_column = _joint_poses(parent, placement_rotation, placement_translation, axis, q_index, q)
    hessian = np.zeros((nv, nv))
    gradient = np.zeros(nv)
    jac = np.zeros((6, nv))  # linear rows 0-2, angular rows 3-5, of one frame (world-aligned, at its origin)
    columns = np.empty(nv, dtype=np.int64)
    frame_rot = np.empty((3, 3))
    frame_pos = np.empty(3)
    error = np.empty(3)
    error_ori = np.empty(3)
    relative = np.empty((3, 3))
    for k in range(frame_joint.shape[0]):
        if pos_weight[k] == 0.0 and ori_weight[k] == 0.0:
            continue
        j = frame_joint[k]
        for r in range(3):
            frame_pos[r] = org[j, r]
            for c in range(3):
                frame_pos[r] += rot[j, r, c] * frame_translation[k, c]
                acc = 0.0
                for i in range(3):
                    acc += rot[j, r, i] * frame_rotation[k, i, c]
                frame_rot[r, c] = acc
        count = _point_jacobian(jac, columns, j, frame_pos, parent, rot, org, axis_column, v_index)
        wp, wo = pos_weight[k], ori_weight[k]
        for r in range(3):
            error[r] = target_pos[k, r] - frame_pos[r]
        if wo != 0.0:
            for r in range(3):  # R* R^T
                for c in range(3):
                    acc = 0.0
                    for i in range(3):
                        acc += target_rot[k, r, i] * frame_rot[c, i]
                    relative[r, c] = acc
            _log3_into(relative, error_ori)
        else:
            error_ori[:] = 0.0
        # both tasks' terms at once, into the lower triangle only (mirrored below)
        for u in range(count):
            cu = columns[u]
            p0, p1, p2 = wp * jac[0, cu], wp * jac[1, cu], wp * jac[2, cu]
            o0, o1, o2 = wo * jac[3, cu], wo * jac[4, cu], wo * jac[5, cu]
            gradient[cu] += p0 * error[0] + p1 * error[1] + p2 * error[2]
            gradient[cu] += o0 * error_ori[0] + o1 * error_ori[1] + o2 * error_ori[2]
            for v in range(count):
                cv = columns[v]
                if cv > cu:
                    continue
                hessian[cu, cv] += (
                    p0 * jac[0, cv] + p1 * jac[1, cv] + p2 * jac[2, cv] + o0 * jac[3, cv] + o1 * jac[4, cv]
                ) + o2 * jac[5, cv]
    for u in range(nv):
        for v in range(u):
            hessian[v, u] = hessian[u, v]
    for v in range(nv):
        hessian[v, v] += PROBLEM_REGULARIZATION + (joint_regularization if v >= 6 else 0.0)
    low = np.full(nv, -np.inf)
    high = np.full(nv, np.inf)
    for v in range(6, nv):
        low[v] = max(lower[v - 6] - q[v + 1], -step_bound[v - 6])
        high[v] = min(upper[v - 6] - q[v + 1], step_bound[v - 6])
    if near.shape[0] == 0:
        return _bounded_least_squares(hessian, gradient, low, high), True
    shape_rot, shape_org = shape_poses(rot, org, shapes)
    shape_joint = shapes[1]
    rows = np.zeros((near.shape[0], nv))
    shortfall = np.empty(near.shape[0])
    point_a, point_b, normal = np.empty(3), np.empty(3), np.empty(3)
    m = 0
    for index in range(near.shape[0]):
        k = near[index]
        a, b = candidates[k, 0], candidates[k, 1]
        distance = pair_distance(
            a,
            b,
            shapes,
            shape_rot,
            shape_org,
            directions[k],
            hints[k],
            trigger,
            -np.inf,
            True,
            point_a,
            point_b,
        )
        if distance == -np.inf:
            return np.zeros(nv), False  # overlapping shapes EPA did not resolve: placo's step (coal's EPA)
        if not distance < trigger:
            continue
        # n^T (J_b(p_b) - J_a(p_a)): the rate of the pair's distance (placo's row, term by term: n from p_a to p_b,
        # reversed where the shapes overlap)
        length = 0.0
        for r in range(3):
            normal[r] = point_b[r] - point_a[r]
            length += normal[r] * normal[r]
        length = np.sqrt(length)
        sign = -1.0 if distance < 0.0 else 1.0
        for r in range(3):
            normal[r] = 0.0 if length == 0.0 else sign * normal[r] / length
        count = _point_jacobian(jac, columns, shape_joint[b], point_b, parent, rot, org, axis_column, v_index)
        _add_point_velocity_row(rows[m], 1.0, normal, count, jac, columns)
        count = _point_jacobian(jac, columns, shape_joint[a], point_a, parent, rot, org, axis_column, v_index)
        _add_point_velocity_row(rows[m], -1.0, normal, count, jac, columns)
        shortfall[m] = margin - distance
        m += 1
    return _with_separation_rows(hessian, gradient, low, high, rows[:m], shortfall[:m], row_weight)


@numba.njit(cache=True, fastmath=True)
def _cholesky_solve(matrix, rhs, m):
    """Solve ``matrix[:m, :m] x = rhs[:m]`` (symmetric positive definite) in place of ``rhs``; ``matrix``'s lower
    triangle is overwritten by the Cholesky factor. Written out: at 35 x 35 LAPACK's call overhead costs more than
    the arithmetic (fastmath: only finite values reach here, the bounds' infinities stay out)."""
    for j in range(m):
        s = matrix[j, j]
        for k in range(j):
            s -= matrix[j, k] * matrix[j, k]
        matrix[j, j] = np.sqrt(s)
        for i in range(j + 1, m):
            s = matrix[i, j]
            for k in range(j):
                s -= matrix[i, k] * matrix[j, k]
            matrix[i, j] = s / matrix[j, j]
    for i in range(m):  # L y = rhs
        s = rhs[i]
        for k in range(i):
            s -= matrix[i, k] * rhs[k]
        rhs[i] = s / matrix[i, i]
    for i in range(m - 1, -1, -1):  # L^T x = y
        s = rhs[i]
        for k in range(i + 1, m):
            s -= matrix[k, i] * rhs[k]
        rhs[i] = s / matrix[i, i]


@numba.njit(cache=True)
def _solve_free(hessian, gradient, x, state, factor, rhs, out):
    """``out`` = x with its free variables (state 0) replaced by the minimiser over them (the others held)."""
    n = gradient.shape[0]
    free = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        out[i] = x[i]
        if state[i] == 0:
            free[m] = i
            m += 1
    for a in range(m):
        i = free[a]
        acc = gradient[i]
        for j in range(n):
            if state[j] != 0:
                acc -= hessian[i, j] * x[j]
        rhs[a] = acc
        for b in range(a + 1):
            factor[a, b] = hessian[i, free[b]]
    _cholesky_solve(factor, rhs, m)
    for a in range(m):
        out[free[a]] = rhs[a]


@numba.njit(cache=True)
def _bounded_least_squares(hessian, gradient, low, high):
    """argmin 1/2 x^T H x - g^T x over low <= x <= high (H positive definite): a primal active-set method (each
    bound is one variable's, so the working set is which variables sit on which bound), exact."""
    x, state = _zero_step_in(low, high)
    return _bounded_least_squares_from(hessian, gradient, low, high, x, state)


@numba.njit(cache=True)
def _zero_step_in(low, high):
    """The active-set method's start: the zero step clipped to the bounds, and its working set (per variable: 0
    free, -1 on its lower bound, +1 on its upper bound; a fixed variable on its lower)."""
    n = low.shape[0]
    x = np.minimum(np.maximum(np.zeros(n), low), high)
    state = np.zeros(n, dtype=np.int64)
    for i in range(n):
        if x[i] == low[i] and low[i] == high[i]:
            state[i] = -1
    return x, state


@numba.njit(cache=True)
def _bounded_least_squares_from(hessian, gradient, low, high, x, state):
    """:func:`_bounded_least_squares` from the feasible ``x`` and its working set ``state`` (per variable: 0 free,
    -1 / +1 on its lower / upper bound, where it must sit), both updated in place: a solution of a nearby problem
    starts it within a few changes of its own."""
    n = gradient.shape[0]
    factor = np.empty((n, n))
    rhs = np.empty(n)
    target = np.empty(n)
    for _ in range(4 * n + 10):
        _solve_free(hessian, gradient, x, state, factor, rhs, target)
        # step from x towards the working set's optimum until a bound blocks
        alpha, blocking, side = 1.0, -1, 0
        for i in range(n):
            if state[i] != 0:
                continue
            if target[i] < low[i]:
                ratio, bound = (low[i] - x[i]) / (target[i] - x[i]), -1
            elif target[i] > high[i]:
                ratio, bound = (high[i] - x[i]) / (target[i] - x[i]), 1
            else:
                continue
            if ratio < alpha:
                alpha, blocking, side = ratio, i, bound
        for i in range(n):
            x[i] += alpha * (target[i] - x[i])
        if blocking >= 0:
            state[blocking] = side
            x[blocking] = low[blocking] if side < 0 else high[blocking]
            continue
        # optimal on the working set: release the bound whose multiplier has the wrong sign, if any
        worst, release = 0.0, -1
        for i in range(n):
            if state[i] == 0:
                continue
            residual = gradient[i]  # minus the objective's gradient
            for j in range(n):
                residual -= hessian[i, j] * x[j]
            pull = residual * (-state[i])  # > 0: the objective pulls the variable off its bound
            if pull > worst:
                worst, release = pull, i
        if release < 0:
            return x
        state[release] = 0
    return x
