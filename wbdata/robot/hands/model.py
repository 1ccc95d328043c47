"""A validated robot hand model (:class:`HandModel`, :class:`HandJoint`): joints per side in SDK order, units,
limits, derivations from the captured hand and the open pose."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

SCHEMA_KIND = "wbdata.hand_model"
SCHEMA_VERSION = 1
HANDS_DIR = "hands"
SIDES = ("left", "right")
UNITS = ("rad", "normalized")
#: Derivation kind -> (min, max) number of hand26 joints in its chain (max None = no bound). The kinds' meaning
#: (documented and implemented in ``wbdata/retarget/hands.py``):
#: - ``flexion``: signed flexion about the palm's lateral axis at each interior joint of the chain, averaged;
#: - ``bone_angle``: unsigned angle between consecutive bones at each interior joint of the chain, averaged;
#: - ``thumb_opposition``: elevation of the bone joints[0] -> joints[1] out of the palm plane, toward the palm.
DERIVATION_KINDS: Mapping[str, tuple[int, int | None]] = MappingProxyType(
    {"flexion": (3, None), "bone_angle": (3, None), "thumb_opposition": (2, 2)}
)


@dataclass(frozen=True)
class HandJoint:
    """One actuated joint of a hand model.

    Attributes:
        name: joint name (the hand URDF's actuated joint; for Dex3 the official G1 URDF's).
        sdk_name: the motor name of the hand SDK as unitree_IL_lerobot names it (e.g. ``kLeftHandThumb0``).
        side: ``'left'`` or ``'right'``.
        unit: ``'rad'`` or ``'normalized'``.
        limits: (lower, upper) in ``unit``.
        derive_kind: one of :data:`DERIVATION_KINDS`.
        derive_joints: the hand26 joint chain the kind is applied to.
        gain: joint unit per rad of derived angle; offset: joint unit (value at derived angle 0).
        urdf_angle_rad: normalized joints only, where known: (URDF angle at command 0, URDF angle at command 1), rad.
    """

    name: str
    sdk_name: str
    side: str
    unit: str
    limits: tuple[float, float]
    derive_kind: str
    derive_joints: tuple[str, ...]
    gain: float
    offset: float
    urdf_angle_rad: tuple[float, float] | None = None

    @property
    def open_value(self) -> float:
        """The joint's value for a flat open hand (every derived angle 0): ``clip(offset, limits)``."""
        return float(min(max(self.offset, self.limits[0]), self.limits[1]))


@dataclass(frozen=True)
class HandModel:
    """A validated hand model: H joints, the left hand's then the right hand's, each side in SDK order.

    Attributes:
        name: model id (the file stem; ``RobotMotion.hand_model``).
        title: human-readable name.
        lerobot_robot_type: the ``robot_type`` of unitree_IL_lerobot datasets with this hand (``Unitree_G1_Dex3``).
        joints: (H,) joints, left then right.
        source: JSON-able provenance of names, order, limits and maps.
        path: the file it was loaded from.
    """

    name: str
    title: str
    lerobot_robot_type: str
    joints: tuple[HandJoint, ...]
    source: Mapping[str, Any]
    path: str

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """(H,) joint names, left then right (``RobotMotion.hand_joint_names``)."""
        return tuple(j.name for j in self.joints)

    @property
    def sdk_names(self) -> tuple[str, ...]:
        return tuple(j.sdk_name for j in self.joints)

    def side_joints(self, side: str) -> tuple[HandJoint, ...]:
        """The joints of one side, in SDK order."""
        if side not in SIDES:
            raise KeyError(f"side must be one of {SIDES}, got {side!r}")
        return tuple(j for j in self.joints if j.side == side)

    @cached_property
    def side_index(self) -> np.ndarray:
        """(H,) int: 0 for left joints, 1 for right (the hand index of ``HumanMotion`` hand arrays)."""
        return _frozen(np.array([SIDES.index(j.side) for j in self.joints], dtype=np.int64))

    @cached_property
    def lower(self) -> np.ndarray:
        """(H,) lower limits, in each joint's unit."""
        return _frozen(np.array([j.limits[0] for j in self.joints]))

    @cached_property
    def upper(self) -> np.ndarray:
        """(H,) upper limits, in each joint's unit."""
        return _frozen(np.array([j.limits[1] for j in self.joints]))

    @cached_property
    def open_pose(self) -> np.ndarray:
        """(H,) the joint values of a flat open hand (see :attr:`HandJoint.open_value`)."""
        return _frozen(np.array([j.open_value for j in self.joints]))

    def urdf_angles_rad(self, values: np.ndarray) -> np.ndarray:
        """(..., H) joint values in the model's units -> the hand URDF's joint angles, rad.

        ``rad`` joints pass through; ``normalized`` joints map linearly from their ``urdf_angle_rad`` pair.
        Raises ValueError naming the first normalized joint without a known URDF angle.
        """
        values = np.asarray(values, dtype=np.float64)
        if values.shape[-1:] != (self.num_joints,):
            raise ValueError(
                f"expected (..., {self.num_joints}) values of hand model '{self.name}', got {values.shape}"
            )
        out = values.copy()
        for k, joint in enumerate(self.joints):
            if joint.unit == "rad":
                continue
            if joint.urdf_angle_rad is None:
                raise ValueError(f"hand model '{self.name}': joint '{joint.name}' has no urdf_angle_rad")
            at_0, at_1 = joint.urdf_angle_rad
            out[..., k] = at_0 + values[..., k] * (at_1 - at_0)
        return out


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr
