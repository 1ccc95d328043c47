"""Robot hand models (``schemas/hands/<name>.yaml``, ``wbdata.hand_model`` version 1): load, validate, query.

A hand model is the data contract of one dexterous hand on the G1: its actuated joints per side, in the order of
the hand's SDK (the order unitree_IL_lerobot stores them), each with its unit, position limits, and how its value
is derived from the captured OpenXR hand joints (``schemas/skeletons/hand26.yaml``):

- ``derive``: a *derivation kind* (one of :data:`DERIVATION_KINDS`, implemented in ``wbdata/retarget/hands.py``)
  applied to a chain of hand26 joints, giving a human angle in rad;
- ``map``: the linear map into the joint's unit, ``value = offset + gain * angle_rad``, clipped to ``limits``.

A flat open hand gives angle 0 for every kind, so the model's *open pose* is ``clip(offset, limits)``.

Units: ``rad`` (a joint angle of the robot's URDF) or ``normalized`` (the hand's SDK command in [0, 1]; the file
states per joint which end is open and, where public sources give it, the URDF angle at each end). Loading checks
every key, type and number and raises :class:`~wbdata.errors.SchemaError` naming the file and the bad key, e.g.
``joints.left[left_hand_index_0_joint].derive.joints[1]``. Adding a hand is adding a file.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Mapping

import numpy as np
from pydantic import Field

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_yaml, named_entries, parse_contract, schemas_root
from wbdata.skeleton import hand26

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


# --------------------------------------------------------------------------------------------------- validation


Name = Annotated[str, Field(min_length=1)]


class DeriveFile(Contract):
    kind: str
    joints: list[str]


class MapFile(Contract):
    gain: float
    offset: float


class UrdfAngleFile(Contract):
    at_0: float
    at_1: float


class HandJointFile(Contract):
    name: Name
    sdk_name: Name
    unit: str
    limits: Annotated[list[float], Field(min_length=2, max_length=2)]
    derive: DeriveFile
    map: MapFile
    urdf_angle_rad: UrdfAngleFile | None = None


class SidesFile(Contract):
    left: list[Any]
    right: list[Any]


class HandModelFile(Contract):
    """A ``wbdata.hand_model`` file without its envelope; joints are validated entry by entry (errors name them)."""

    name: Name
    title: Name
    lerobot_robot_type: Name
    joints: SidesFile
    source: dict[str, Any] = {}


def _derive(source: str, value: DeriveFile, key: str) -> tuple[str, tuple[str, ...]]:
    kind, chain = value.kind, value.joints
    if kind not in DERIVATION_KINDS:
        raise SchemaError(source, f"{key}.kind", f"expected one of {', '.join(DERIVATION_KINDS)}, found {kind!r}")
    lo, hi = DERIVATION_KINDS[kind]
    count = f"{lo}" if lo == hi else f"at least {lo}" if hi is None else f"{lo} to {hi}"
    if len(chain) < lo or (hi is not None and len(chain) > hi):
        raise SchemaError(
            source, f"{key}.joints", f"kind '{kind}' takes a list of {count} hand26 joint names, found {chain!r}"
        )
    known = hand26().joint_names
    for i, joint in enumerate(chain):
        if joint not in known:
            raise SchemaError(source, f"{key}.joints[{i}]", f"unknown hand26 joint {joint!r}")
    for i in range(1, len(chain)):
        if chain[i] == chain[i - 1]:
            raise SchemaError(
                source, f"{key}.joints[{i}]", f"repeats joint {chain[i]!r}: a bone needs two different joints"
            )
    return kind, tuple(chain)


def _joint(source: str, raw: Any, key: str, side: str) -> HandJoint:
    value = parse_contract(HandJointFile, raw, source, prefix=key)
    if value.unit not in UNITS:
        raise SchemaError(source, f"{key}.unit", f"expected one of {', '.join(UNITS)}, found {value.unit!r}")
    lower, upper = value.limits
    if not lower < upper:
        raise SchemaError(source, f"{key}.limits", f"expected lower < upper, found [{lower}, {upper}]")
    if value.unit == "normalized" and not (0.0 <= lower and upper <= 1.0):
        raise SchemaError(
            source, f"{key}.limits", f"a normalized joint's limits lie in [0, 1], found [{lower}, {upper}]"
        )
    kind, chain = _derive(source, value.derive, f"{key}.derive")
    if value.map.gain == 0.0:
        raise SchemaError(source, f"{key}.map.gain", "must not be 0 (the joint would ignore the captured hand)")
    urdf = None
    if value.urdf_angle_rad is not None:
        if value.unit != "normalized":
            raise SchemaError(source, f"{key}.urdf_angle_rad", "only normalized joints map to a URDF angle")
        urdf = (value.urdf_angle_rad.at_0, value.urdf_angle_rad.at_1)
        if urdf[0] == urdf[1]:
            raise SchemaError(source, f"{key}.urdf_angle_rad", "at_0 and at_1 must differ")
    return HandJoint(
        value.name,
        value.sdk_name,
        side,
        value.unit,
        (lower, upper),
        kind,
        chain,
        value.map.gain,
        value.map.offset,
        urdf,
    )


def parse_hand_model(data: dict[str, Any], source: str | Path, expected_name: str | None = None) -> HandModel:
    """Validate a parsed ``wbdata.hand_model`` mapping.

    Args:
        data: the parsed YAML.
        source: where it came from (named in errors).
        expected_name: the id the file must declare (its file stem), or None.

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    source = str(source)
    if not isinstance(data, dict):
        raise SchemaError(source, "<root>", "expected a mapping")
    for key in ("schema", "version"):
        if key not in data:
            raise SchemaError(source, key, "missing")
    if data["schema"] != SCHEMA_KIND:
        raise SchemaError(source, "schema", f"expected '{SCHEMA_KIND}', found {data['schema']!r}")
    if isinstance(data["version"], bool) or data["version"] != SCHEMA_VERSION:
        raise SchemaError(source, "version", f"expected {SCHEMA_VERSION}, found {data['version']!r}")
    file = parse_contract(HandModelFile, {k: v for k, v in data.items() if k not in ("schema", "version")}, source)
    if expected_name is not None and file.name != expected_name:
        raise SchemaError(source, "name", f"expected '{expected_name}' (the file name), found {file.name!r}")
    joints: list[HandJoint] = []
    for side in SIDES:
        entries = getattr(file.joints, side)
        if not entries:
            raise SchemaError(source, f"joints.{side}", "expected a non-empty list of joints")
        joints += [_joint(source, entry, key, side) for key, entry in named_entries(entries, source, f"joints.{side}")]
    left, right = len(file.joints.left), len(file.joints.right)
    if left != right:
        raise SchemaError(source, "joints.right", f"{right} joints, but the left hand has {left}")
    for attr in ("name", "sdk_name"):
        seen: set[str] = set()
        for joint in joints:
            value = getattr(joint, attr)
            if value in seen:
                raise SchemaError(source, f"joints.{joint.side}[{joint.name}].{attr}", f"duplicate {attr} {value!r}")
            seen.add(value)
    return HandModel(
        name=file.name,
        title=file.title,
        lerobot_robot_type=file.lerobot_robot_type,
        joints=tuple(joints),
        source=MappingProxyType(file.source),
        path=source,
    )


def load_hand_model(path: str | Path) -> HandModel:
    """Load and validate a hand model file (any path; its ``name`` must equal the file stem)."""
    path = Path(path)
    return parse_hand_model(load_yaml(path), path, expected_name=path.stem)


def hand_model_names() -> tuple[str, ...]:
    """Ids of the packaged hand models (``schemas/hands/*.yaml``), sorted."""
    return tuple(sorted(p.stem for p in (schemas_root() / HANDS_DIR).glob("*.yaml")))


@lru_cache(maxsize=None)
def hand_model(name: str) -> HandModel:
    """The packaged hand model ``name`` (cached; immutable). Raises SchemaError listing the known ids."""
    path = schemas_root() / HANDS_DIR / f"{name}.yaml"
    if not path.is_file():
        raise SchemaError(path, "<file>", f"no hand model '{name}'; available: {list(hand_model_names())}")
    return load_hand_model(path)
