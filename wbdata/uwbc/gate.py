"""The coordination gate g(t) of a robot motion (UWBC spec "Coordination gate g(t)"; paper Eqs. task_direction ..
gate), vectorised over frames.

For each arm a (index 0 = left, 1 = right), at frame t:

1. ``p_a(t)``: wrist (``<arm>_wrist_yaw_link``) origin in the torso frame, from the arm's 7 joints;
   ``v_a(t) = (p_a(t) - p_a(t-1)) * fps`` (backward difference, m/s); ``d_a = v_a / |v_a|`` where
   ``|v_a| >= min_speed_m_s`` and both frames are valid ("measured"). Otherwise the last measured direction is held
   for at most ``hold_frames`` frames ("held"), never across an invalid frame and never at an invalid frame; when
   there is no direction (frame 0, stillness beyond the hold, invalid frames) ``g_a = 0``.
2. ``C_a = J_a Qdot^2 J_a^T + lambda^2 I`` with the 3x7 position Jacobian of the current configuration in the torso
   frame and Qdot = diag(the arm joints' velocity limits); ``c_a = (d_a^T C_a^-1 d_a)^(-1/2)`` (m/s).
3. ``c_ref_a``: the maximum over the samples the map keeps in the cell of ``p_a(t)`` (pose-aware maps: and of the
   end-effector axis) of ``(d_a^T C_k^-1 d_a)^(-1/2)``, along the exact task direction (``gate_map.py``). Where the
   map has no reference (position outside the sampled workspace), ``g_a = 0`` (no evidence of reduced
   manipulability) and ``reference_valid`` is False.
4. ``g_a = 1 - clip(c_a / (c_ref_a + epsilon_m_s), 0, 1)``; ``g = max(g_L, g_R)``.

Undefined quantities are NaN (``c_arm`` and ``direction_torso`` without a direction, ``c_ref_arm`` without a direction
or a reference); ``g_arm`` and ``gate`` are always finite, in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbdata.motion import RobotMotion
from wbdata.uwbc.arm_kinematics import (
    ARMS,
    BLOCK_CONFIGURATIONS,
    arm_kinematics_components,
    directional_capability,
    velocity_capability,
)
from wbdata.uwbc.gate_map import GateMap, GateMapError, GateParams


@dataclass(frozen=True)
class GateResult:
    """The gate of every frame of a motion; arm axis 0 = left, 1 = right; torso frame, metres, seconds.

    Attributes:
        gate: (T,) g = max over the arms of g_arm, in [0, 1].
        g_arm: (T, 2) per-arm gate, in [0, 1] (0 where the arm has no direction or no reference).
        c_arm: (T, 2) c = (d^T C^-1 d)^(-1/2) of the current configuration along the task direction, m/s; NaN without
            a direction.
        c_ref_arm: (T, 2) the map's reference c_ref, m/s; NaN without a direction or outside the map.
        direction_torso: (T, 2, 3) unit task direction d (measured or held); NaN without a direction.
        direction_valid: (T, 2) bool, a direction is defined (measured or held).
        direction_held: (T, 2) bool, the direction is held from an earlier frame (speed below the threshold).
        reference_valid: (T, 2) bool, the map has a reference at this position (only where direction_valid).
        wrist_pos_torso_m: (T, 2, 3) p, the wrist position, m.
        wrist_speed_m_s: (T, 2) |v| of the backward difference, m/s; NaN at frame 0 and where frame t or t-1 is
            invalid.
    """

    gate: np.ndarray
    g_arm: np.ndarray
    c_arm: np.ndarray
    c_ref_arm: np.ndarray
    direction_torso: np.ndarray
    direction_valid: np.ndarray
    direction_held: np.ndarray
    reference_valid: np.ndarray
    wrist_pos_torso_m: np.ndarray
    wrist_speed_m_s: np.ndarray


def task_directions(
    pos_m: np.ndarray, frame_valid: np.ndarray, fps: float, min_speed_m_s: float, hold_frames: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Task directions of one end effector from its positions (paper Eq. task_direction, with the spec's hold).

    Args:
        pos_m: (T, 3) positions, m (any fixed frame; the gate uses the torso frame).
        frame_valid: (T,) bool.
        fps: sample rate, Hz.
        min_speed_m_s: below this speed the direction is not measured, m/s.
        hold_frames: a direction is held for at most this many frames after the last measured one.

    Returns:
        direction (T, 3) unit, NaN where undefined; valid (T,) bool; held (T,) bool; speed (T,) m/s (NaN at frame 0
        and across invalid frames).
    """
    num_frames = len(pos_m)
    frames = np.arange(num_frames)
    velocity = np.full((num_frames, 3), np.nan)
    velocity[1:] = (pos_m[1:] - pos_m[:-1]) * fps
    pair_valid = np.zeros(num_frames, bool)
    pair_valid[1:] = frame_valid[1:] & frame_valid[:-1]
    velocity[~pair_valid] = np.nan
    speed = np.linalg.norm(velocity, axis=1)
    with np.errstate(invalid="ignore"):
        measured = pair_valid & (speed >= min_speed_m_s) & (speed > 0.0)
    last_measured = np.maximum.accumulate(np.where(measured, frames, -1))
    last_invalid = np.maximum.accumulate(np.where(frame_valid, -1, frames))
    held = (
        ~measured
        & frame_valid
        & (last_measured >= 0)
        & (last_measured > last_invalid)
        & (frames - last_measured <= hold_frames)
    )
    valid = measured | held
    direction = np.full((num_frames, 3), np.nan)
    source = last_measured[valid]
    direction[valid] = velocity[source] / speed[source, None]
    return direction, valid, held, speed


def arm_gate(c_m_s: np.ndarray, c_ref_m_s: np.ndarray, epsilon_m_s: float) -> np.ndarray:
    """(N,) g = 1 - clip(c / (c_ref + epsilon), 0, 1) (paper Eq. arm_gate); 0 where c or c_ref is NaN."""
    with np.errstate(invalid="ignore"):
        g = 1.0 - np.clip(c_m_s / (c_ref_m_s + epsilon_m_s), 0.0, 1.0)
    return np.where(np.isfinite(g), g, 0.0)


def _check_params(gate_map: GateMap, params: GateParams) -> None:
    if params.map_fields() != gate_map.params.map_fields():
        raise GateMapError(
            f"the gate map {gate_map.key[:12]} was built with map parameters "
            f"{gate_map.params.map_fields()}, the gate was asked for {params.map_fields()}"
        )


def compute_gate(motion: RobotMotion, gate_map: GateMap, params: GateParams) -> GateResult:
    """The coordination gate of every frame of ``motion`` (see the module docstring for the exact definition).

    Args:
        motion: the robot motion (its arm joints 15..28 in SDK order, ``fps``, ``frame_valid``).
        gate_map: the manipulability map (from :func:`~wbdata.uwbc.gate_map.load_or_build_gate_map`).
        params: the gate parameters; their ``map`` section must be the one the map was built with (lambda of c
            and c_ref must agree).

    Raises:
        GateMapError: ``params`` and ``gate_map`` disagree on the map parameters.
    """
    _check_params(gate_map, params)
    num_frames = motion.num_frames
    valid_frames = np.asarray(motion.frame_valid, bool)
    shape2 = (num_frames, len(ARMS))
    out = {name: np.full(shape2, np.nan) for name in ("c_arm", "c_ref_arm", "wrist_speed_m_s")}
    out.update({name: np.zeros(shape2, bool) for name in ("direction_valid", "direction_held", "reference_valid")})
    g_arm = np.zeros(shape2)
    direction_all = np.full((num_frames, len(ARMS), 3), np.nan)
    pos_all = np.empty((num_frames, len(ARMS), 3))
    pose_aware = gate_map.params.pose_aware
    axis_index = gate_map.orientation_axis_index
    for a, arm in enumerate(ARMS):
        chain = gate_map.chains[arm]
        q = motion.joint_pos_rad[:, chain.joint_columns]
        entries = np.empty((6, num_frames))
        axis = np.empty((num_frames, 3)) if pose_aware else None
        for start in range(0, num_frames, BLOCK_CONFIGURATIONS):
            block = slice(start, start + BLOCK_CONFIGURATIONS)
            p, jac, axes = arm_kinematics_components(chain, q[block], with_axes=True)
            pos_all[block, a] = p.T
            entries[:, block] = velocity_capability(jac, chain.velocity_limit_rad_s, gate_map.params.damping_lambda_m_s)
            if axis is not None:
                axis[block] = axes[axis_index].T
        direction, valid, held, speed = task_directions(
            pos_all[:, a], valid_frames, motion.fps, params.min_speed_m_s, params.hold_frames
        )
        c = directional_capability(entries[:, valid], direction[valid])
        c_ref = gate_map.lookup(arm, pos_all[valid, a], direction[valid], None if axis is None else axis[valid])
        out["c_arm"][valid, a] = c
        out["c_ref_arm"][valid, a] = c_ref
        out["reference_valid"][valid, a] = np.isfinite(c_ref)
        g_arm[valid, a] = arm_gate(c, c_ref, params.epsilon_m_s)
        out["direction_valid"][:, a] = valid
        out["direction_held"][:, a] = held
        out["wrist_speed_m_s"][:, a] = speed
        direction_all[:, a] = direction
    return GateResult(
        gate=g_arm.max(axis=1), g_arm=g_arm, direction_torso=direction_all, wrist_pos_torso_m=pos_all, **out
    )


#: Quantiles of :func:`gate_distribution`.
DISTRIBUTION_QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def gate_distribution(gate: np.ndarray, valid: np.ndarray) -> dict[str, float | int | dict[str, float] | None]:
    """Summary of g over the frames where ``valid`` (a task direction is defined): how often the gate says anything.

    Args:
        gate: (T,) g in [0, 1].
        valid: (T,) bool, e.g. ``direction_valid.any(axis=1)``.

    Returns:
        JSON-able ``{"frames": n, "fraction_zero": P(g == 0), "fraction_above_half": P(g > 0.5), "mean": ...,
        "quantiles": {"q10": ..., "q25": ..., "q50": ..., "q75": ..., "q90": ...}}`` over those frames (NaN gates
        are left out); the statistics are None when there is no such frame.
    """
    g = np.asarray(gate, dtype=np.float64)
    valid = np.asarray(valid, bool)
    if g.shape != valid.shape or g.ndim != 1:
        raise ValueError(f"gate and valid: expected equal (T,) shapes, got {g.shape} and {valid.shape}")
    g = g[valid & np.isfinite(g)]
    names = [f"q{round(100 * q)}" for q in DISTRIBUTION_QUANTILES]
    if len(g) == 0:
        return {
            "frames": 0,
            "fraction_zero": None,
            "fraction_above_half": None,
            "mean": None,
            "quantiles": {name: None for name in names},
        }
    return {
        "frames": int(len(g)),
        "fraction_zero": float(np.mean(g == 0.0)),
        "fraction_above_half": float(np.mean(g > 0.5)),
        "mean": float(g.mean()),
        "quantiles": dict(zip(names, (float(v) for v in np.quantile(g, DISTRIBUTION_QUANTILES)))),
    }


def format_gate_distribution(summary: dict) -> str:
    """One line of text for a :func:`gate_distribution` summary."""
    if not summary["frames"]:
        return "no frame with a task direction"
    q = summary["quantiles"]
    return (
        f"{summary['frames']} frames with a task direction: g = 0 on {100 * summary['fraction_zero']:.1f}%, "
        f"g > 0.5 on {100 * summary['fraction_above_half']:.1f}%, mean {summary['mean']:.3f}, quantiles "
        + " ".join(f"{k} {v:.3f}" for k, v in q.items())
    )
