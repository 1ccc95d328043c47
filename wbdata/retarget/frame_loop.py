"""The retargeting IK's warm-started frames, compiled: the loop of ``wbdata.retarget.ik`` around the compiled step.

Per frame: the box (the position limits intersected with the velocity budget from the previous frame), the warm
start (the previous solution, or its constant-velocity extrapolation clipped to the box), then per stage up to its
step budget of compiled steps (``wbdata.retarget.qp_step``) with the IK's adaptive damping and convergence rule;
with self-collision avoidance, the frame's near pairs are selected at each stage's first step and the steps hold
their separation rows. It is ``PlacoRetargetSolver._solve_frames`` / ``_iterate`` step for step (the tests compare
the two: same steps, 1e-9); it hands a frame back to them when one of its steps needs placo (an overlap the
compiled EPA does not resolve).

Why compiled: around a ~20 us step the Python of the loop (the box, the warm start, the free-flyer's integration,
the convergence tests, the call itself) cost ~35 us a frame, a third of the IK's time.

The free-flyer's integration is pinocchio's (``integrate`` of the free-flyer: q0 * exp6(v), quaternions, the sign
and first-order normalisation it applies), written out for numba; the constant-velocity warm start composes the
same poses (q_last * (q_before^-1 * q_last)) that pinocchio's ``integrate(difference(...))`` computes through the
log. Configurations are placo's: [xyz, quat xyzw, joints]; metres, radians.
"""

from __future__ import annotations

import numba
import numpy as np

from wbdata.retarget.avoidance import close_pairs_at
from wbdata.retarget.qp_step import _step

#: Outcomes of :func:`solve_frames`.
DONE, NEEDS_PLACO = 0, 1

#: pinocchio's third-order Taylor precision (eps^(1/4)): below it the exponential uses its series (exp6 compares the
#: rotation angle with it, exp3 the squared angle).
_TAYLOR_PRECISION = np.finfo(np.float64).eps ** 0.25


@numba.njit(cache=True, inline="always")
def _quat_multiply(a, b, out):
    """``out`` = a * b (Hamilton product; xyzw)."""
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    out[0] = aw * bx + ax * bw + ay * bz - az * by
    out[1] = aw * by - ax * bz + ay * bw + az * bx
    out[2] = aw * bz + ax * by - ay * bx + az * bw
    out[3] = aw * bw - ax * bx - ay * by - az * bz


@numba.njit(cache=True, inline="always")
def _quat_rotate(quat, v, out):
    """``out`` = quat * v (Eigen's: v + 2 w (u x v) + u x (2 u x v), u the vector part)."""
    ux, uy, uz, w = quat[0], quat[1], quat[2], quat[3]
    cx = 2.0 * (uy * v[2] - uz * v[1])
    cy = 2.0 * (uz * v[0] - ux * v[2])
    cz = 2.0 * (ux * v[1] - uy * v[0])
    out[0] = v[0] + w * cx + (uy * cz - uz * cy)
    out[1] = v[1] + w * cy + (uz * cx - ux * cz)
    out[2] = v[2] + w * cz + (ux * cy - uy * cx)


@numba.njit(cache=True, inline="always")
def _finish_quaternion(quat, reference):
    """pinocchio's last touches to an integrated quaternion: the sign of ``reference``'s hemisphere, then its
    first-order normalisation."""
    dot = quat[0] * reference[0] + quat[1] * reference[1] + quat[2] * reference[2] + quat[3] * reference[3]
    if dot < 0.0:
        for k in range(4):
            quat[k] = -quat[k]
    alpha = (3.0 - (quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3])) / 2.0
    for k in range(4):
        quat[k] *= alpha


@numba.njit(cache=True)
def integrate(q, v, scale, out):
    """``out`` = pinocchio ``integrate(model, q, scale * v)`` for [free-flyer, revolute joints] ((nq,), (nv,))."""
    eps = np.finfo(np.float64).eps
    v0, v1, v2 = scale * v[0], scale * v[1], scale * v[2]
    w0, w1, w2 = scale * v[3], scale * v[4], scale * v[5]
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    # exp6: the translation ...
    te2 = t2 + eps * eps
    te = np.sqrt(te2)
    st, ct = np.sin(te), np.cos(te)
    if te < _TAYLOR_PRECISION:
        alpha_wxv, alpha_w2 = 0.5 - te2 / 24.0, 1.0 / 6.0 - te2 / 120.0
    else:
        alpha_wxv, alpha_w2 = (1.0 - ct) / te2, (te - st) / te2 / te
    c0, c1, c2 = w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0  # w x v
    d0, d1, d2 = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0  # w x (w x v)
    translation = np.empty(3)
    translation[0] = v0 + alpha_wxv * c0 + alpha_w2 * d0
    translation[1] = v1 + alpha_wxv * c1 + alpha_w2 * d1
    translation[2] = v2 + alpha_wxv * c2 + alpha_w2 * d2
    # ... and exp3's quaternion
    step_quat = np.empty(4)
    t = np.sqrt(t2 + eps * eps)
    if t2 > _TAYLOR_PRECISION:
        half_sin = np.sin(0.5 * t) / t
        step_quat[0], step_quat[1], step_quat[2], step_quat[3] = (
            w0 * half_sin,
            w1 * half_sin,
            w2 * half_sin,
            np.cos(0.5 * t),
        )
    else:
        q2 = t2 / 4.0
        s = 0.5 * (1.0 - q2 / 6.0 + q2 * q2 / 120.0)
        step_quat[0], step_quat[1], step_quat[2], step_quat[3] = w0 * s, w1 * s, w2 * s, 1.0 - q2 / 2.0 + q2 * q2 / 24.0
    quat = q[3:7]
    moved = np.empty(3)
    _quat_rotate(quat, translation, moved)
    for r in range(3):
        out[r] = moved[r] + q[r]
    result = np.empty(4)
    _quat_multiply(quat, step_quat, result)
    _finish_quaternion(result, quat)
    for k in range(4):
        out[3 + k] = result[k]
    for i in range(7, q.shape[0]):
        out[i] = q[i] + scale * v[i - 1]


@numba.njit(cache=True)
def extrapolate(q_before, q_last, out):
    """``out`` = q_last moved on by the change from q_before to it (the free-flyer by the same pose increment in its
    own frame: q_last * (q_before^-1 * q_last); the joints by their last change)."""
    inverse = np.empty(4)
    inverse[0], inverse[1], inverse[2], inverse[3] = -q_before[3], -q_before[4], -q_before[5], q_before[6]
    relative = np.empty(4)
    _quat_multiply(inverse, q_last[3:7], relative)
    delta = np.empty(3)
    for r in range(3):
        delta[r] = q_last[r] - q_before[r]
    local = np.empty(3)
    _quat_rotate(inverse, delta, local)  # the translation increment in the previous frame's base frame
    moved = np.empty(3)
    _quat_rotate(q_last[3:7], local, moved)
    for r in range(3):
        out[r] = q_last[r] + moved[r]
    result = np.empty(4)
    _quat_multiply(q_last[3:7], relative, result)
    _finish_quaternion(result, q_last[3:7])
    for k in range(4):
        out[3 + k] = result[k]
    for i in range(7, q_last.shape[0]):
        out[i] = 2.0 * q_last[i] - q_before[i]


def solve_frames(
    tree: tuple[np.ndarray, ...],
    pos: np.ndarray,
    rot: np.ndarray,
    pos_weight: np.ndarray,
    ori_weight: np.ndarray,
    regularization: np.ndarray,
    max_iterations: np.ndarray,
    q_out: np.ndarray,
    converged: np.ndarray,
    iterations: np.ndarray,
    limits: tuple[np.ndarray, ...],
    settings: tuple[float | bool, ...],
    start: int,
    merge_with: np.ndarray,
    merge_from: int,
    avoidance: tuple[object, ...],
) -> tuple[int, int]:
    """Solve frames ``start`` .. T - 1 (``start`` >= 1; the frames before it solved) into ``q_out``, ``converged``,
    ``iterations`` ((T, nq), (T,), (T,)); (the frame after the last one solved, DONE or NEEDS_PLACO: then that frame
    is left to placo's loop).

    Args:
        tree: ``KinematicTree.arrays``.
        pos, rot: (T, K, 3), (T, K, 3, 3) the frames' targets.
        pos_weight, ori_weight: (S, K) each stage's task weights; regularization: (S,) its joint regularization
            (placo's magnitude times the damping); max_iterations: (S,) its step budget per frame (0: skipped).
        limits: (lower, upper, max_step, step_bound) (J,) the joints' position limits (rad), the box's velocity
            budget per frame (rad) and placo's per-step bound (rad).
        settings: (tol, adaptive, reversal_shrink, reversal_factor, recovery_factor, max_factor, extrapolate,
            merge_tol) (see ``PlacoRetargetSolver._iterate``).
        merge_with: (T, nq) an earlier solution to stop on (see ``PlacoRetargetSolver._solve_frames``), or (0, nq).
        avoidance: (avoid, ``ConvexShapes.arrays``, candidates, ``PairSearch.arrays``, select_m, margin_m, trigger_m,
            weight).
    """
    t, outcome = _solve_frames(
        tree,
        pos,
        rot,
        pos_weight,
        ori_weight,
        regularization,
        max_iterations,
        q_out,
        converged,
        iterations,
        limits,
        settings,
        start,
        merge_with,
        merge_from,
        avoidance,
    )
    return int(t), int(outcome)


@numba.njit(cache=True)
def _solve_frames(
    tree,
    pos,
    rot,
    pos_weight,
    ori_weight,
    regularization,
    max_iterations,
    q_out,
    converged,
    iterations,
    limits,
    settings,
    start,
    merge_with,
    merge_from,
    avoidance,
):
    """:func:`solve_frames`, compiled."""
    parent, placement_rotation, placement_translation, axis, q_index, v_index, frame_joint, frame_rot, frame_tr = tree
    lower, upper, max_step, step_bound = limits
    tol, adaptive, reversal_shrink, reversal_factor, recovery_factor, max_factor, extrap, merge_tol = settings
    avoid, shapes, candidates, search, select_m, margin, trigger, row_weight = avoidance
    directions, hints = search[0], search[1]
    num_frames, nq = q_out.shape
    nv = nq - 1
    num_joints = nq - 7
    box_lower = np.empty(num_joints)
    box_upper = np.empty(num_joints)
    q = np.empty(nq)
    q_next = np.empty(nq)
    previous = np.empty(nv)
    no_pairs = np.zeros(0, dtype=np.int64)
    for t in range(start, num_frames):
        for j in range(num_joints):
            box_lower[j] = max(q_out[t - 1, 7 + j] - max_step[j], lower[j])
            box_upper[j] = min(q_out[t - 1, 7 + j] + max_step[j], upper[j])
        if extrap and t >= 2:
            extrapolate(q_out[t - 2], q_out[t - 1], q)
            for j in range(num_joints):
                q[7 + j] = min(max(q[7 + j], box_lower[j]), box_upper[j])
        else:
            q[:] = q_out[t - 1]
        ok = True
        iterations[t] = 0
        for s in range(max_iterations.shape[0]):
            if max_iterations[s] == 0:
                continue
            ratio, has_previous, previous_sq = 1.0, False, 0.0
            near = no_pairs
            ok = False
            steps = max_iterations[s]
            for i in range(max_iterations[s]):
                if avoid and i == 0:
                    near = np.flatnonzero(close_pairs_at(tree, q, shapes, candidates, search, select_m))
                holding = near.shape[0] > 0
                step, settled = _step(
                    parent,
                    placement_rotation,
                    placement_translation,
                    axis,
                    q_index,
                    v_index,
                    frame_joint,
                    frame_rot,
                    frame_tr,
                    q,
                    pos[t],
                    rot[t],
                    pos_weight[s],
                    ori_weight[s],
                    regularization[s] * ratio,
                    box_lower,
                    box_upper,
                    step_bound,
                    shapes,
                    candidates,
                    near,
                    directions,
                    hints,
                    margin,
                    trigger,
                    row_weight,
                )
                if not settled:
                    return t, NEEDS_PLACO
                integrate(q, step, 1.0, q_next)
                q[:] = q_next
                largest = 0.0
                for v in range(nv):
                    largest = max(largest, abs(step[v]))
                if largest * (1.0 if holding else ratio) < tol:
                    ok, steps = True, i + 1
                    break
                if not adaptive:
                    continue
                dot = 0.0
                for v in range(nv):
                    dot += step[v] * previous[v]
                if has_previous and dot < -reversal_shrink * previous_sq:
                    integrate(q, step, -0.5, q_next)  # back to the midpoint of this step
                    q[:] = q_next
                    ratio = min(ratio * reversal_factor, max_factor)
                elif not holding:
                    ratio = max(1.0, ratio / recovery_factor)
                previous[:] = step
                has_previous = True
                previous_sq = 0.0
                for v in range(nv):
                    previous_sq += step[v] * step[v]
            iterations[t] += steps
        converged[t] = ok
        q_out[t] = q
        if merge_with.shape[0] and t >= merge_from:
            largest = 0.0
            for i in range(nq):
                largest = max(largest, abs(q_out[t, i] - merge_with[t, i]))
            if largest < merge_tol:
                return t + 1, DONE
    return num_frames, DONE
