"""The named per-frame arrays of an episode that features are built from (``SOURCES``), the roles each may fill
(``SOURCE_ROLES``), and the naming rules of their components (``NAME_RULES``). The feature spec
(``schemas/dataset/lerobot_g1.yaml``) picks and orders them, so a new column is a YAML edit as long as its source
exists."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import DatasetError
from wbdata.errors import WbdataError
from wbdata.robot.hands import hand_model
from wbdata.uwbc.spec import default_spec

if TYPE_CHECKING:
    from wbdata.dataset.feature_spec import FeatureSpec


def column(arr: np.ndarray | None) -> np.ndarray | None:
    if arr is None:
        return None
    arr = np.asarray(arr)
    return arr.reshape(len(arr), -1)


def _first(pair: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray | None:
    return None if pair is None else pair[0]


def _second(pair: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray | None:
    return None if pair is None else pair[1]


def action_slots(ep: EpisodeInput) -> tuple[int, ...]:
    """The UWBC slots LeRobot's ``action`` carries for ``ep`` (``EpisodeInput.action_slots``; None = all)."""
    dim = int(ep.labels.uwbc.shape[1])
    return tuple(range(dim)) if ep.action_slots is None else tuple(ep.action_slots)


def _manipulation_valid(ep: EpisodeInput) -> np.ndarray:
    """(T, M) bool: the manipulation stream's validity (every frame valid for a label file without it)."""
    valid = ep.labels.manipulation_valid
    return np.ones(ep.labels.manipulation.shape, bool) if valid is None else np.asarray(valid, bool)


def _action_manipulation(ep: EpisodeInput) -> np.ndarray:
    """(T, M) the manipulation stream with 0 where it is invalid (LeRobot's ``action``, first part)."""
    return np.where(_manipulation_valid(ep), ep.labels.manipulation, 0).astype(np.float32)


def _action_uwbc(ep: EpisodeInput) -> np.ndarray:
    """(T, len(action_slots)) the published UWBC slots of ``action``, 0 where a slot is invalid."""
    slots = list(action_slots(ep))
    return np.where(ep.labels.uwbc_valid[:, slots], ep.labels.uwbc[:, slots], 0).astype(np.float32)


def _action_valid(ep: EpisodeInput) -> np.ndarray:
    """(T, M + len(action_slots)) bool: validity of every ``action`` column."""
    return np.concatenate([_manipulation_valid(ep), ep.labels.uwbc_valid[:, list(action_slots(ep))]], axis=1)


#: Source name -> the (T, k) array of an episode, or None when the episode has no such data.
SOURCES: Mapping[str, Callable[[EpisodeInput], np.ndarray | None]] = {
    "robot.joint_pos_rad": lambda ep: ep.motion.joint_pos_rad,
    "robot.hand_joint_pos": lambda ep: ep.motion.hand_joint_pos,
    "robot.root_pos_world_m": lambda ep: ep.motion.root_pos_world_m,
    "robot.root_quat_world_wxyz": lambda ep: ep.motion.root_quat_world_wxyz,
    "robot.frame_valid": lambda ep: ep.motion.frame_valid,
    "robot.joint_vel_rad_s": lambda ep: ep.observation.joint_vel_rad_s,
    "robot.imu_gravity_pelvis": lambda ep: ep.observation.gravity_pelvis,
    "robot.imu_ang_vel_pelvis_rad_s": lambda ep: ep.observation.ang_vel_pelvis_rad_s,
    "robot.odometry_heading_sin_cos_episode": lambda ep: ep.observation.heading_sin_cos_episode,
    "robot.odometry_pelvis_xy_episode_m": lambda ep: ep.observation.pelvis_xy_episode_m,
    "robot.velocity_valid": lambda ep: ep.observation.velocity_valid,
    "labels.uwbc": lambda ep: ep.labels.uwbc,
    "labels.profile_residuals": lambda ep: _first(ep.labels.profile_residuals),
    "labels.profile_residuals_valid": lambda ep: _second(ep.labels.profile_residuals),
    "labels.uwbc_valid": lambda ep: ep.labels.uwbc_valid,
    "labels.manipulation": lambda ep: ep.labels.manipulation,
    "labels.manipulation_valid": lambda ep: ep.labels.manipulation_valid,
    "labels.action_manipulation": _action_manipulation,
    "labels.action_uwbc": _action_uwbc,
    "labels.action_valid": _action_valid,
    "labels.gate": lambda ep: ep.labels.gate,
    "labels.gate_valid": lambda ep: ep.labels.gate_valid,
    "labels.gate_g_arm": lambda ep: ep.labels.gate_parts.get("g_arm"),
    "labels.gate_c_arm": lambda ep: ep.labels.gate_parts.get("c_arm"),
    "labels.gate_c_ref_arm": lambda ep: ep.labels.gate_parts.get("c_ref_arm"),
}


_LABEL = ("label",)
#: Roles each source may fill. Only what the robot observes of itself at run time (joints, pelvis IMU, odometry in
#: the episode frame) is an observation and only the UWBC command and manipulation stream are actions (what LeRobot
#: feeds a policy); validity, gate, per-profile residuals and the world pose are labels or references, so they can
#: never be keyed observation.* / action.*.
SOURCE_ROLES: Mapping[str, tuple[str, ...]] = {
    "robot.joint_pos_rad": ("observation", "reference"),
    "robot.hand_joint_pos": ("observation", "reference"),
    "robot.root_pos_world_m": ("reference",),
    "robot.root_quat_world_wxyz": ("reference",),
    "robot.frame_valid": _LABEL,
    "robot.joint_vel_rad_s": ("observation", "reference"),
    "robot.imu_gravity_pelvis": ("observation",),
    "robot.imu_ang_vel_pelvis_rad_s": ("observation",),
    "robot.odometry_heading_sin_cos_episode": ("observation",),
    "robot.odometry_pelvis_xy_episode_m": ("observation",),
    "robot.velocity_valid": _LABEL,
    "labels.profile_residuals": _LABEL,
    "labels.profile_residuals_valid": _LABEL,
    "labels.uwbc": ("action", "label"),
    "labels.uwbc_valid": _LABEL,
    "labels.manipulation": ("action", "label"),
    "labels.manipulation_valid": _LABEL,
    "labels.action_manipulation": ("action",),
    "labels.action_uwbc": ("action",),
    "labels.action_valid": _LABEL,
    "labels.gate": _LABEL,
    "labels.gate_valid": _LABEL,
    "labels.gate_g_arm": _LABEL,
    "labels.gate_c_arm": _LABEL,
    "labels.gate_c_ref_arm": _LABEL,
}


def uwbc_slot_names(label_names: tuple[str, ...], dim: int) -> tuple[str, ...]:
    """Names of the UWBC slots: the packaged slot table's (``schemas/uwbc/uwbc1.yaml``).

    Raises:
        DatasetError: the labels have another number of slots, or the label file names its slots differently from
            the slot table (labelled with another table).
    """
    names = default_spec().slot_names
    if len(names) != dim:
        raise DatasetError(f"the labels have {dim} UWBC slots, the slot table {len(names)}")
    if label_names and tuple(label_names) != tuple(names):
        first = next(i for i, (a, b) in enumerate(zip(label_names, names)) if a != b)
        raise DatasetError(
            f"the label file names slot {first} {label_names[first]!r}, the slot table "
            f"{names[first]!r}: it was labelled with another slot table; label it again"
        )
    return tuple(names)


def hand_model_of(name: str) -> Any:
    """The packaged hand model ``name`` (schemas/hands/), None for no hand or a hand model not packaged here."""
    if not name:
        return None
    try:
        return hand_model(name)
    except WbdataError:
        return None


def _sdk_joint_q(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    return tuple(f"{n}.q" for n in spec.joint_sdk_order)


def _sdk_joint_dq(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    return tuple(f"{n}.dq" for n in spec.joint_sdk_order)


def _profile_residuals(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    """``<profile>.<residual slot name>`` for every profile (name order) and residual slot of the labels."""
    r = ep.labels.residual_width
    slots = uwbc_slot_names(ep.labels.slot_names, ep.labels.uwbc.shape[1])[-r:] if r else ()
    return tuple(f"{p}.{slot}" for p in sorted(ep.labels.residuals) for slot in slots)


def _hand_joint_q(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    """``<hand SDK motor name>.q`` when the motion's hand model is a packaged one with the same joints, else
    ``<hand joint name>.q``."""
    model = hand_model_of(ep.motion.hand_model)
    if model is not None and model.joint_names == ep.motion.hand_joint_names:
        return tuple(f"{n}.q" for n in model.sdk_names)
    return tuple(f"{n}.q" for n in ep.motion.hand_joint_names)


#: Source -> the names the source itself gives its components (recorded as ``info.source_names`` when the feature's
#: names differ, e.g. the URDF joint names behind ``kLeftHipPitch.q``).
SOURCE_NAMES: Mapping[str, Callable[[EpisodeInput], tuple[str, ...]]] = {
    "robot.joint_pos_rad": lambda ep: ep.motion.joint_names,
    "robot.joint_vel_rad_s": lambda ep: ep.motion.joint_names,
    "robot.hand_joint_pos": lambda ep: ep.motion.hand_joint_names,
}

NAME_RULES: Mapping[str, Callable[[EpisodeInput, FeatureSpec, int], tuple[str, ...]]] = {
    "sdk_joint_q": _sdk_joint_q,
    "sdk_joint_dq": _sdk_joint_dq,
    "hand_joint_q": _hand_joint_q,
    "profile_residuals": _profile_residuals,
    "uwbc_slots": lambda ep, spec, width: uwbc_slot_names(ep.labels.slot_names, width),
    "manipulation": lambda ep, spec, width: ep.labels.manipulation_names,
    "action_uwbc_slots": lambda ep, spec, width: tuple(
        uwbc_slot_names(ep.labels.slot_names, ep.labels.uwbc.shape[1])[i] for i in action_slots(ep)
    ),
    "action_columns": lambda ep, spec, width: (
        *ep.labels.manipulation_names,
        *(uwbc_slot_names(ep.labels.slot_names, ep.labels.uwbc.shape[1])[i] for i in action_slots(ep)),
    ),
}
