"""The file contract of a hand model (``wbdata.hand_model`` version 1) and :func:`parse_hand_model`: every key,
type and number is checked, errors name the file and the key (``joints.left[left_hand_index_0_joint].derive.joints[1]``)."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any

from pydantic import Field

from wbdata.errors import SchemaError
from wbdata.schema import Contract, named_entries, parse_contract
from wbdata.skeleton import hand26

from .model import DERIVATION_KINDS, SCHEMA_KIND, SCHEMA_VERSION, SIDES, UNITS, HandJoint, HandModel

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
