"""The manipulation stream m(t): the 14 arm joint targets (Unitree SDK order 15..28) followed by the finger joint
angles of the configured hand model (``schemas/hands/<name>.yaml``, :mod:`wbdata.robot.hands`).

The arm joints are the slot table's ``manipulation.arm_joints``. The hand values are the RobotMotion's
``hand_joint_pos`` columns, reordered into the hand model's joint order (left hand, then right, each in the
hand SDK's order) and in the model's units per joint (``rad`` or ``normalized``). Deriving finger angles from
captured human hand joints is the retargeter's job; the labeller reads what the RobotMotion carries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbdata.motion import RobotMotion
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.spec import UwbcSpec


@dataclass(frozen=True)
class ManipulationStream:
    """m(t) of one motion.

    Attributes:
        values: (T, M) float64: 14 arm joint positions (rad), then the hand model's joints (its units).
        names: (M,) joint names.
        units: (M,) unit per column ('rad' or 'normalized').
        valid: (T, M) bool (the motion's frame validity).
        hand_model: hand model id, "" for arms only.
    """

    values: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    valid: np.ndarray
    hand_model: str


def _resolve_hand(motion: RobotMotion, hand_model):
    """The HandModel to use, or None for arms only."""
    from wbdata.robot.hands import HandModel
    from wbdata.robot.hands import hand_model as packaged_hand

    if hand_model is None:
        if not motion.hand_model or motion.hand_joint_pos is None:
            return None
        return packaged_hand(motion.hand_model)
    model = hand_model if isinstance(hand_model, HandModel) else packaged_hand(str(hand_model))
    if motion.hand_joint_pos is None:
        raise LabelError(
            f"hand model '{model.name}' was asked for, but the motion has no hand_joint_pos "
            "(retarget the capture with that hand first)"
        )
    if motion.hand_model and motion.hand_model != model.name:
        raise LabelError(
            f"hand model '{model.name}' was asked for, but the motion's hand_model is '{motion.hand_model}'"
        )
    return model


def manipulation_stream(motion: RobotMotion, spec: UwbcSpec, hand_model=None) -> ManipulationStream:
    """m(t) of ``motion``.

    Args:
        motion: the robot motion.
        spec: the slot table (its ``arm_joints``).
        hand_model: a HandModel, a packaged hand model id, or None (the motion's own hand model when it carries
            hand angles, else arms only).

    Raises:
        LabelError: a hand model was asked for that the motion's hand data do not provide.
    """
    columns = [motion.joint_names.index(n) for n in spec.arm_joints]
    values = [motion.joint_pos_rad[:, columns]]
    names = list(spec.arm_joints)
    units = ["rad"] * len(columns)
    model = _resolve_hand(motion, hand_model)
    if model is not None:
        have = list(motion.hand_joint_names)
        missing = [n for n in model.joint_names if n not in have]
        if missing:
            raise LabelError(f"the motion's hand_joint_names lack joint '{missing[0]}' of hand model '{model.name}'")
        for joint in model.joints:
            unit = motion.hand_joint_units[have.index(joint.name)]
            if unit != joint.unit:
                raise LabelError(
                    f"hand joint '{joint.name}' is in {unit!r} in the motion but in {joint.unit!r} in "
                    f"hand model '{model.name}'"
                )
        values.append(motion.hand_joint_pos[:, [have.index(n) for n in model.joint_names]])
        names += list(model.joint_names)
        units += [j.unit for j in model.joints]
    stacked = np.concatenate(values, axis=1)
    valid = np.repeat(np.asarray(motion.frame_valid, bool)[:, None], stacked.shape[1], axis=1)
    return ManipulationStream(stacked, tuple(names), tuple(units), valid, model.name if model else "")
