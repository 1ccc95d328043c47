"""Residual fields (UWBC slots [46, 56)): the derivation kinds the registry (``schemas/uwbc/residuals.yaml``) names.

Each kind is a small pure function of per-frame motion quantities (:class:`ResidualInputs`) and the parameters a
controller profile gives it (``derivation.<field>`` of ``schemas/controllers/<profile>.yaml``); thresholds are never
constants here. A kind returns the values (float64, binary 0/1 or integer codes) and their per-frame validity.

Kinds
-----
``turning_in_place(min_abs_heading_rate_rad_s, max_planar_speed_m_s)``
    1 where |heading rate| >= min_abs_heading_rate_rad_s and planar speed < max_planar_speed_m_s.
``standing(max_planar_speed_m_s, max_abs_heading_rate_rad_s)``
    1 where planar speed < max_planar_speed_m_s and |heading rate| < max_abs_heading_rate_rad_s.

The turning rate they threshold is the heading rate psi_dot (d/dt of the pelvis heading): the quantity the
target-heading controllers (AMO, the SIMPLE fork of GEAR WBC) steer. It is not base_ang_vel.z (the world-z rate
psi_dot - phi_dot sin theta), which a pelvis that rolls while pitched moves without turning.
``locomotion_mode_rules(idle_max_planar_speed_m_s, run_min_planar_speed_m_s, squat_max_pelvis_height_m,
kneel_max_pelvis_height_m, crawl_min_pelvis_pitch_rad)``
    categorical, first matching rule: crawl, kneel, squat, run, walk, idle (see the registry's ``meaning``).
``constant(value)``
    the same value on every frame (valid where the frame is valid).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class ResidualInputs:
    """Per-frame quantities the residual derivations read (all (T,), from the labeller).

    Attributes:
        planar_speed_m_s: |(base_lin_vel.x, base_lin_vel.y)|, m/s.
        heading_rate_rad_s: psi_dot, the time derivative of the pelvis heading, rad/s
            (:func:`wbdata.uwbc.kinematics.heading_rate_rad_s`).
        pelvis_height_m: pelvis origin height above z = 0, m.
        pelvis_pitch_rad: pelvis pitch relative to the heading frame (positive = leaning forward), rad.
        velocity_valid: frames whose velocities are valid (difference stencil inside valid frames).
        pose_valid: frames whose pose is valid (the motion's frame_valid).
    """

    planar_speed_m_s: np.ndarray
    heading_rate_rad_s: np.ndarray
    pelvis_height_m: np.ndarray
    pelvis_pitch_rad: np.ndarray
    velocity_valid: np.ndarray
    pose_valid: np.ndarray


Derived = tuple[np.ndarray, np.ndarray]


def turning_in_place(x: ResidualInputs, p: Mapping[str, float], codes: Mapping[str, int]) -> Derived:
    """1 while turning in place: |heading rate| at or above the threshold, planar speed below its threshold."""
    flag = (np.abs(x.heading_rate_rad_s) >= p["min_abs_heading_rate_rad_s"]) & (
        x.planar_speed_m_s < p["max_planar_speed_m_s"]
    )
    return flag.astype(np.float64), x.velocity_valid.copy()


def standing(x: ResidualInputs, p: Mapping[str, float], codes: Mapping[str, int]) -> Derived:
    """1 while standing: planar speed and |heading rate| both below their thresholds."""
    flag = (x.planar_speed_m_s < p["max_planar_speed_m_s"]) & (
        np.abs(x.heading_rate_rad_s) < p["max_abs_heading_rate_rad_s"]
    )
    return flag.astype(np.float64), x.velocity_valid.copy()


def locomotion_mode_rules(x: ResidualInputs, p: Mapping[str, float], codes: Mapping[str, int]) -> Derived:
    """Categorical gait mode, first matching rule: crawl, kneel, squat, run, walk, idle (codes from the registry)."""
    height, speed = x.pelvis_height_m, x.planar_speed_m_s
    low = height < p["squat_max_pelvis_height_m"]
    conditions = [
        low & (x.pelvis_pitch_rad >= p["crawl_min_pelvis_pitch_rad"]),
        height < p["kneel_max_pelvis_height_m"],
        low,
        speed >= p["run_min_planar_speed_m_s"],
        speed >= p["idle_max_planar_speed_m_s"],
    ]
    choices = [codes[label] for label in ("crawl", "kneel", "squat", "run", "walk")]
    mode = np.select(conditions, choices, default=codes["idle"]).astype(np.float64)
    return mode, x.velocity_valid & x.pose_valid


def constant(x: ResidualInputs, p: Mapping[str, float], codes: Mapping[str, int]) -> Derived:
    """The profile's constant on every frame."""
    return np.full(x.pose_valid.shape, float(p["value"])), x.pose_valid.copy()


@dataclass(frozen=True)
class DerivationKind:
    """A derivation kind: its parameter names, the value type it produces and, for categorical kinds, the code
    labels it assigns (the registry entry's ``codes`` must have exactly these labels)."""

    name: str
    parameters: tuple[str, ...]
    value_type: str  # 'binary', 'categorical' or 'any' (the entry's own type)
    fn: Callable[[ResidualInputs, Mapping[str, float], Mapping[str, int]], Derived]
    code_labels: tuple[str, ...] = ()


DERIVATION_KINDS: dict[str, DerivationKind] = {
    k.name: k
    for k in (
        DerivationKind(
            "turning_in_place", ("min_abs_heading_rate_rad_s", "max_planar_speed_m_s"), "binary", turning_in_place
        ),
        DerivationKind("standing", ("max_planar_speed_m_s", "max_abs_heading_rate_rad_s"), "binary", standing),
        DerivationKind(
            "locomotion_mode_rules",
            (
                "idle_max_planar_speed_m_s",
                "run_min_planar_speed_m_s",
                "squat_max_pelvis_height_m",
                "kneel_max_pelvis_height_m",
                "crawl_min_pelvis_pitch_rad",
            ),
            "categorical",
            locomotion_mode_rules,
            ("idle", "walk", "run", "squat", "kneel", "crawl"),
        ),
        DerivationKind("constant", ("value",), "any", constant),
    )
}


def derive_residual(
    kind: str, inputs: ResidualInputs, parameters: Mapping[str, float], codes: Mapping[str, int] | None = None
) -> Derived:
    """Run one derivation kind: ((T,) float64 values, (T,) bool valid)."""
    return DERIVATION_KINDS[kind].fn(inputs, parameters, codes or {})


def derive_profile_residuals(inputs: ResidualInputs, spec: Any, profile: Any) -> tuple[np.ndarray, np.ndarray]:
    """Every residual slot as ``profile`` derives it.

    Returns:
        values: (T, R) float64 over the residual slots ``spec.residual_start .. spec.dim`` (0 where the profile
            consumes no field), valid: (T, R) bool (False where not consumed).
    """
    num_frames = inputs.pose_valid.shape[0]
    width = spec.dim - spec.residual_start
    values = np.zeros((num_frames, width))
    valid = np.zeros((num_frames, width), bool)
    for name in profile.residuals:
        entry = spec.residual(name)
        col = entry.slot - spec.residual_start
        values[:, col], valid[:, col] = derive_residual(
            entry.derivation_kind, inputs, profile.derivation[name], entry.codes
        )
    return values, valid
