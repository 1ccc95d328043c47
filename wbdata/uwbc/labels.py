"""The UWBC labeller: a RobotMotion -> UWBC labels (56-D per frame), per-field validity, per-controller masks,
residual fields, the manipulation stream and (optionally) the coordination gate.

Every shared field is computed from the reference motion by its physical definition in
``schemas/uwbc/uwbc1.yaml`` (frames, units, Euler convention), vectorised over frames:

===============  =========================================================================================
base_lin_vel     d/dt of the pelvis origin (central differences), rotated into H(t)
base_ang_vel     log(R(t-1)^T R(t+1)) / 2dt (body frame), rotated into H(t) by the pelvis tilt R_H^T R
heading          (sin, cos) of psi(t) - psi(E)
pelvis_xy        pelvis origin (x, y) in E
pelvis_height    pelvis origin z (absolute, ground at z = 0)
pelvis_tilt      roll, pitch of R_H^T R = Ry(pitch) Rx(roll)
torso_orient     roll, pitch, yaw of R_pelvis^T R_torso from the waist joints of the embedded model
lower_q/dq       SDK joints 0..14 and their central-difference velocities
===============  =========================================================================================

Validity (``uwbc_valid``): a field is valid where the frame is valid, and derivative fields only where their
difference stencil is valid too; unassigned residual slots and residuals no requested profile consumes are never
valid. Residual slots are derived per profile with that profile's thresholds (``Labels.residuals``, the one labels
type: :class:`wbdata.labels.Labels`). Profiles are
taken in name order whatever order they are given in, so nothing labelled depends on a command line's order; the
stored ``uwbc`` carries, per residual slot, the derivation of the first profile by name that consumes it
(``Labels.residual_source``). A dataset chooses its target profile explicitly at publish time
(``Labels.for_dataset``). A profile's mask activates a slot when the profile consumes it AND the motion provides
it (valid on at least one frame). Values are never clipped; :mod:`wbdata.uwbc.ranges` reports out-of-range ones.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from wbdata.errors import SchemaError
from wbdata.labels import Labels, label_file_contract
from wbdata.motion import RobotMotion
from wbdata.robot.description import g1, model_hash
from wbdata.rotations import heading_rad, matrix_to_rpy, unit_quat_wxyz_to_matrix
from wbdata.uwbc.derivatives import angular_velocity_body_rad_s, derivative_valid, time_derivative
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.gate import compute_gate
from wbdata.uwbc.gate_map import GateMap, GateParams
from wbdata.uwbc.kinematics import (
    EpisodeFrame,
    JointChain,
    chain_rotation,
    episode_frame,
    heading_rate_rad_s,
    rotate_into_heading,
    tilt_matrix,
    waist_chain,
)
from wbdata.uwbc.manipulation import manipulation_stream
from wbdata.uwbc.profiles import Profile
from wbdata.uwbc.residuals import ResidualInputs, derive_profile_residuals
from wbdata.uwbc.spec import LOWER_JOINT_COUNT, UwbcSpec, default_spec

#: Recorded in every label file: the derivatives are raw central differences (UWBC spec: any smoothing is a
#: named, versioned option).
SMOOTHING = "none"


@dataclass(frozen=True, eq=False)
class _Reference:
    """Per-frame kinematics of the reference motion that the fields are built from (float64)."""

    rot_world: np.ndarray  # (T, 3, 3) pelvis orientation
    heading_world: np.ndarray  # (T,) psi, rad
    tilt: np.ndarray  # (T, 3, 3) R_H^T R
    episode: EpisodeFrame
    lin_vel_heading: np.ndarray  # (T, 3) m/s
    ang_vel_heading: np.ndarray  # (T, 3) rad/s


def _reference(motion: RobotMotion) -> _Reference:
    rot = unit_quat_wxyz_to_matrix(motion.root_quat_world_wxyz)
    psi = heading_rad(rot)
    tilt = tilt_matrix(rot, psi)
    lin_world = time_derivative(motion.root_pos_world_m, motion.fps)
    ang_body = angular_velocity_body_rad_s(motion.root_quat_world_wxyz, motion.fps)
    # omega_H = R_H^T omega_world = R_H^T R omega_body = tilt omega_body
    ang_heading = np.einsum("tij,tj->ti", tilt, ang_body)
    return _Reference(
        rot,
        psi,
        tilt,
        episode_frame(motion.root_pos_world_m, psi, np.asarray(motion.frame_valid, bool)),
        rotate_into_heading(lin_world, psi),
        ang_heading,
    )


FieldFn = Callable[[RobotMotion, _Reference, JointChain], np.ndarray]

#: Shared field name -> its derivation ((T, width) float64). The slot table must list exactly these fields.
FIELD_DERIVATIONS: Mapping[str, FieldFn] = {
    "base_lin_vel": lambda m, r, c: r.lin_vel_heading,
    "base_ang_vel": lambda m, r, c: r.ang_vel_heading,
    "heading": lambda m, r, c: r.episode.heading_sin_cos(r.heading_world),
    "pelvis_xy": lambda m, r, c: r.episode.planar_position(m.root_pos_world_m),
    "pelvis_height": lambda m, r, c: m.root_pos_world_m[:, 2:3],
    "pelvis_tilt": lambda m, r, c: matrix_to_rpy(r.tilt)[:, :2],
    "torso_orient": lambda m, r, c: matrix_to_rpy(chain_rotation(c, m.joint_pos_rad)),
    "lower_q": lambda m, r, c: m.joint_pos_rad[:, :LOWER_JOINT_COUNT],
    "lower_dq": lambda m, r, c: time_derivative(m.joint_pos_rad[:, :LOWER_JOINT_COUNT], m.fps),
}


def check_spec_supported(spec: UwbcSpec) -> None:
    """The slot table must describe exactly the shared fields this labeller derives (names and widths)."""
    names = [f.name for f in spec.fields]
    for f in spec.fields:
        if f.name not in FIELD_DERIVATIONS:
            raise SchemaError(
                spec.slots_path,
                f"fields[{f.name}]",
                f"the labeller has no derivation for this field (known: {', '.join(FIELD_DERIVATIONS)})",
            )
    missing = sorted(set(FIELD_DERIVATIONS) - set(names))
    if missing:
        raise SchemaError(spec.slots_path, "fields", f"field '{missing[0]}' is missing")


def _shared_fields(
    motion: RobotMotion, spec: UwbcSpec, ref: _Reference, chain: JointChain
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The shared slots as (T, width) value blocks and (T, width) validity blocks, in slot order."""
    frame_valid = np.asarray(motion.frame_valid, bool)
    stencil_valid = derivative_valid(frame_valid)
    values, valid = [], []
    for f in spec.fields:
        block = FIELD_DERIVATIONS[f.name](motion, ref, chain)
        if block.shape != (motion.num_frames, f.width):
            raise SchemaError(
                spec.slots_path,
                f"fields[{f.name}].slots",
                f"the derivation gives {block.shape[1]} components, the slot table {f.width}",
            )
        values.append(block)
        valid.append(np.broadcast_to((stencil_valid if f.time_derivative else frame_valid)[:, None], block.shape))
    return values, valid


def _residual_inputs(motion: RobotMotion, ref: _Reference) -> ResidualInputs:
    return ResidualInputs(
        planar_speed_m_s=np.hypot(ref.lin_vel_heading[:, 0], ref.lin_vel_heading[:, 1]),
        heading_rate_rad_s=heading_rate_rad_s(ref.ang_vel_heading, ref.tilt),
        pelvis_height_m=motion.root_pos_world_m[:, 2],
        pelvis_pitch_rad=np.arcsin(np.clip(-ref.tilt[:, 2, 0], -1.0, 1.0)),
        velocity_valid=derivative_valid(np.asarray(motion.frame_valid, bool)),
        pose_valid=np.asarray(motion.frame_valid, bool),
    )


def _gate(
    motion: RobotMotion, gate_map: GateMap, gate_params: GateParams | None
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any]]:
    """The coordination gate (:func:`wbdata.uwbc.gate.compute_gate`) as the (T,) gate and its parts (arm 0 = left),
    float32 as stored, and the parameters it ran with (the map's record; ``build`` does not change results)."""
    params = gate_params if gate_params is not None else GateParams.defaults()
    result = compute_gate(motion, gate_map, params)
    parts = {
        "g_arm": result.g_arm,
        "c_arm": result.c_arm,
        "c_ref_arm": result.c_ref_arm,
        "direction_torso": result.direction_torso,
        "direction_valid": np.asarray(result.direction_valid, bool),
    }
    parameters = {
        **gate_map.parameters_record(),
        "params": {k: v for k, v in params.as_dict().items() if k != "build"},
    }
    gate = np.asarray(result.gate, np.float32)
    stored = {k: v if v.dtype == bool else np.asarray(v, np.float32) for k, v in parts.items()}
    return gate, stored, parameters


@lru_cache(maxsize=1)
def _g1_model_hash() -> str:
    """model_hash of the packaged G1 (hashing the whole description costs ~25 ms; it is immutable)."""
    return model_hash(g1())


@lru_cache(maxsize=1)
def _default_chain() -> JointChain:
    return waist_chain(g1())


def label_motion(
    motion: RobotMotion,
    profiles: Sequence[Profile],
    *,
    gate_map: GateMap | None = None,
    gate_params: GateParams | None = None,
    hand_model: Any = None,
    spec: UwbcSpec | None = None,
    chain: JointChain | None = None,
) -> Labels:
    """Label one robot motion.

    Args:
        motion: the reference motion (root = pelvis, Z-up world, SDK joint order, uniformly sampled at fps).
        profiles: controller profiles (:func:`wbdata.uwbc.profiles.load_profiles`); at least one. Their order does
            not matter: they are labelled in name order.
        gate_map: a :class:`wbdata.uwbc.gate_map.GateMap` to compute the coordination gate with, or None.
        gate_params: its :class:`~wbdata.uwbc.gate_map.GateParams` (default: the packaged ones).
        hand_model: hand model (object or id) of the manipulation stream; None = the motion's own, if any.
        spec: the slot table (default: the packaged uwbc-1).
        chain: the pelvis -> torso waist chain (default: from the packaged G1 model).

    Raises:
        LabelError: no profile, duplicate profiles, hand data that do not match ``hand_model``.
    """
    spec = spec or default_spec()
    check_spec_supported(spec)
    if not profiles:
        raise LabelError("label_motion needs at least one controller profile")
    profiles = sorted(profiles, key=lambda p: p.name)
    names = tuple(p.name for p in profiles)
    if len(set(names)) != len(names):
        raise LabelError(f"profiles given twice: {', '.join(names)}")
    chain = chain or _default_chain()
    num_frames = motion.num_frames
    ref = _reference(motion)

    shared_values, shared_valid = _shared_fields(motion, spec, ref, chain)

    inputs = _residual_inputs(motion, ref)
    start = spec.residual_start
    residual_values = np.zeros((num_frames, spec.dim - start))
    residual_valid = np.zeros((num_frames, spec.dim - start), bool)
    residuals: dict[str, np.ndarray] = {}
    residuals_valid: dict[str, np.ndarray] = {}
    residual_source: dict[str, str] = {}
    for profile in profiles:
        res, res_valid = derive_profile_residuals(inputs, spec, profile)
        residuals[profile.name] = res.astype(np.float32)
        residuals_valid[profile.name] = res_valid
        for rname in profile.residuals:
            if rname in residual_source:
                continue
            col = spec.residual(rname).slot - start
            residual_source[rname] = profile.name
            residual_values[:, col], residual_valid[:, col] = res[:, col], res_valid[:, col]
    uwbc = np.concatenate(shared_values + [residual_values], axis=1, dtype=np.float32, casting="same_kind")
    valid = np.concatenate(shared_valid + [residual_valid], axis=1)

    masks = {}
    shared_available = valid[:, :start].any(axis=0)
    for profile in profiles:
        available = np.concatenate([shared_available, residuals_valid[profile.name].any(axis=0)])
        masks[profile.name] = profile.consumed & available

    manip = manipulation_stream(motion, spec, hand_model)
    frame_valid = np.asarray(motion.frame_valid, bool)
    gate = np.full(num_frames, np.nan, np.float32)
    gate_parts: dict[str, np.ndarray] = {}
    gate_parameters = None
    if gate_map is not None:
        gate, gate_parts, gate_parameters = _gate(motion, gate_map, gate_params)
    meta = {
        "format": label_file_contract().format,
        "spec": spec.name,
        "spec_revision": spec.revision,
        "spec_hash": spec.content_hash,
        "slot_names": list(spec.slot_names),
        "slot_units": list(spec.slot_units),
        "profiles": {p.name: {"content_hash": p.content_hash, "control_rate_hz": p.control_rate_hz} for p in profiles},
        "residual_source": residual_source,
        "model_hash": _g1_model_hash(),
        "smoothing": SMOOTHING,
        "fps": motion.fps,
        "episode_frame": {
            "frame": ref.episode.frame,
            "origin_world_m": ref.episode.origin_world_m.tolist(),
            "heading_world_rad": ref.episode.heading_world_rad,
        },
        "hand_model": manip.hand_model,
        "manipulation_units": list(manip.units),
        "gate": gate_parameters,
    }
    return Labels(
        uwbc=uwbc,
        uwbc_valid=valid,
        masks=masks,
        manipulation=manip.values.astype(np.float32),
        manipulation_names=manip.names,
        gate=gate,
        fps=motion.fps,
        manipulation_valid=manip.valid,
        gate_valid=frame_valid & np.isfinite(gate),
        gate_parts=gate_parts,
        residuals=residuals,
        residuals_valid=residuals_valid,
        slot_names=spec.slot_names,
        meta=meta,
        source="<labels of a motion>",
    )
