"""The UWBC slot table (``schemas/uwbc/uwbc1.yaml``) and residual registry (``schemas/uwbc/residuals.yaml``).

:func:`load_spec` validates both files and returns a frozen :class:`UwbcSpec`: the shared fields with their slot
ranges, component names, units and frames; the registered residual fields with their types, codes, derivation
kinds and consumers; the manipulation stream's arm joints. Every error is a
:class:`~wbdata.errors.SchemaError` naming the file and the bad key.

References to slots (used by controller profiles): ``FIELD`` (all its slots), ``FIELD.COMPONENT`` (one slot, e.g.
``base_lin_vel.x``, ``lower_q.waist_yaw_joint``), or a residual field name (``turning_flag``).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any

from pydantic import Field, PositiveInt

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_yaml, named_entries, parse_contract, schemas_root
from wbdata.skeleton import g1_joint_names
from wbdata.uwbc.residuals import DERIVATION_KINDS

SLOTS_KIND = "wbdata.uwbc_slots"
REGISTRY_KIND = "wbdata.uwbc_residuals"
SCHEMA_VERSION = 1
DEFAULT_SLOTS = "uwbc/uwbc1.yaml"
FRAMES = ("heading", "episode", "world", "pelvis", "joint")
RESIDUAL_TYPES = ("continuous", "binary", "categorical")
#: The number of lower-body + waist joints at the head of the SDK order (indices 0..14).
LOWER_JOINT_COUNT = 15


@dataclass(frozen=True)
class SlotField:
    """One shared UWBC field.

    Attributes:
        name: field name (``base_lin_vel``).
        start, stop: half-open slot range.
        components: one name per slot.
        unit: SI unit of every component ("1" = dimensionless).
        frame: heading | episode | world | pelvis | joint.
        time_derivative: True for time derivatives (validity needs the difference stencil valid).
        meaning: the exact physical meaning.
    """

    name: str
    start: int
    stop: int
    components: tuple[str, ...]
    unit: str
    frame: str
    time_derivative: bool
    meaning: str

    @property
    def width(self) -> int:
        return self.stop - self.start

    def slot_of(self, component: str) -> int:
        return self.start + self.components.index(component)


@dataclass(frozen=True)
class ResidualEntry:
    """One registered residual field.

    Attributes:
        slot: its slot in [46, 56).
        name: field name.
        type: continuous | binary | categorical.
        codes: label -> integer code (categorical only; empty otherwise).
        unit, meaning: as registered.
        derivation_kind: a kind of :mod:`wbdata.uwbc.residuals`.
        parameters: the parameter names of that kind (values come from each consuming profile).
        parameters_location: where the values live (``derivation.<name>`` of each consuming profile).
        consumers: names of the profiles that consume it.
    """

    slot: int
    name: str
    type: str
    codes: Mapping[str, int]
    unit: str
    meaning: str
    derivation_kind: str
    parameters: tuple[str, ...]
    parameters_location: str
    consumers: tuple[str, ...]


@dataclass(frozen=True)
class UwbcSpec:
    """The validated slot table + residual registry.

    Attributes:
        name: ``uwbc-1``.
        dim: 56.
        residual_start: first residual slot (46).
        fields: the shared fields in slot order, covering [0, residual_start).
        residuals: the registered residual fields in slot order.
        arm_joints: the manipulation stream's 14 arm joints (SDK order 15..28).
        slots_path, registry_path: the files it was loaded from.
        content_hash: sha256 over both files' parsed content (recorded with every label file).
        revision: the spec's revision (bumped whenever a slot's or residual's meaning or derivation changes; the
            label files and datasets record it next to the name).
    """

    name: str
    dim: int
    residual_start: int
    fields: tuple[SlotField, ...]
    residuals: tuple[ResidualEntry, ...]
    arm_joints: tuple[str, ...]
    slots_path: str
    registry_path: str
    content_hash: str
    revision: int = 1

    def field(self, name: str) -> SlotField:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"no UWBC field '{name}' (fields: {', '.join(f.name for f in self.fields)})")

    def residual(self, name: str) -> ResidualEntry:
        for r in self.residuals:
            if r.name == name:
                return r
        raise KeyError(f"no residual field '{name}' (registered: {', '.join(r.name for r in self.residuals)})")

    def residual_at(self, slot: int) -> ResidualEntry | None:
        for r in self.residuals:
            if r.slot == slot:
                return r
        return None

    def resolve(self, ref: str) -> tuple[int, ...]:
        """Slots of a reference ``FIELD``, ``FIELD.COMPONENT`` or residual name; KeyError for an unknown one."""
        name, _, component = ref.partition(".")
        if any(r.name == ref for r in self.residuals):
            return (self.residual(ref).slot,)
        f = self.field(name)
        if not component:
            return tuple(range(f.start, f.stop))
        if component not in f.components:
            raise KeyError(f"field '{name}' has no component '{component}' (components: {', '.join(f.components)})")
        return (f.slot_of(component),)

    @property
    def slot_names(self) -> tuple[str, ...]:
        """(dim,) a name per slot: ``FIELD.COMPONENT`` for shared slots, the residual field name, or
        ``unassigned_<slot>`` for residual slots without a registered field."""
        names = [f"{f.name}.{c}" for f in self.fields for c in f.components]
        for slot in range(self.residual_start, self.dim):
            entry = self.residual_at(slot)
            names.append(entry.name if entry else f"unassigned_{slot}")
        return tuple(names)

    @property
    def slot_units(self) -> tuple[str, ...]:
        """(dim,) the unit of each slot ("" for unassigned residual slots)."""
        units = [f.unit for f in self.fields for _ in f.components]
        for slot in range(self.residual_start, self.dim):
            entry = self.residual_at(slot)
            units.append(entry.unit if entry else "")
        return tuple(units)


Name = Annotated[str, Field(min_length=1)]
#: A half-open ``[start, stop)`` slot range.
SlotRange = Annotated[list[int], Field(min_length=2, max_length=2)]


class FieldFile(Contract):
    name: Name
    slots: SlotRange
    components: Annotated[list[Name], Field(min_length=1)]
    unit: Name
    frame: str
    time_derivative: bool
    meaning: Name


class ManipulationFile(Contract):
    arm_joints: Annotated[list[Name], Field(min_length=1)]


class SlotsFile(Contract):
    """``schemas/uwbc/uwbc1.yaml`` (kind ``wbdata.uwbc_slots``) without its envelope; fields are validated one by one
    (errors name them: ``fields[heading].frame``)."""

    name: Name
    revision: PositiveInt = 1
    dim: PositiveInt
    shared_slots: SlotRange
    residual_slots: SlotRange
    fields: list[Any]
    residual_registry: Name
    manipulation: ManipulationFile
    conventions: Any = None


class DerivationFile(Contract):
    kind: str
    parameters: list[Name]
    parameters_location: Name


class ResidualFile(Contract):
    slot: int
    name: Name
    type: str
    unit: Name
    meaning: Name
    derivation: DerivationFile
    consumers: list[Name]
    codes: dict[str, int] | None = None


class RegistryFile(Contract):
    """``schemas/uwbc/residuals.yaml`` (kind ``wbdata.uwbc_residuals``) without its envelope."""

    slots: SlotRange
    entries: list[Any]


def content_hash(data: Any) -> str:
    """sha256 (hex) of a parsed YAML mapping as canonical JSON: independent of formatting, comments and key order."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _check_header(source: str | Path, data: Any, kind: str) -> dict[str, Any]:
    """``data`` without its ``schema``/``version`` envelope, which must be ``kind`` version 1."""
    if not isinstance(data, dict):
        raise SchemaError(source, "<root>", "expected a mapping at the top level")
    if data.get("schema") != kind:
        raise SchemaError(source, "schema", f"expected '{kind}', found {data.get('schema')!r}")
    found = data.get("version")
    if isinstance(found, bool) or found != SCHEMA_VERSION:
        raise SchemaError(source, "version", f"expected {SCHEMA_VERSION}, found {found!r}")
    return {k: v for k, v in data.items() if k not in ("schema", "version")}


def _slot_range(source: str | Path, value: list[int], key: str, lower: int, upper: int) -> tuple[int, int]:
    start, stop = value
    if not lower <= start < stop <= upper:
        raise SchemaError(source, key, f"expected {lower} <= start < stop <= {upper}, found [{start}, {stop}]")
    return start, stop


def _distinct(source: str | Path, names: list[str], key: str) -> tuple[str, ...]:
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SchemaError(source, key, f"duplicate name '{dup[0]}'")
    return tuple(names)


def _parse_fields(source: str | Path, entries: list[Any], shared_stop: int) -> tuple[SlotField, ...]:
    fields: list[SlotField] = []
    expected_start = 0
    for key, raw in named_entries(entries, source, "fields"):
        entry = parse_contract(FieldFile, raw, source, prefix=key)
        if "." in entry.name:
            raise SchemaError(source, f"{key}.name", "field names cannot contain '.'")
        if any(f.name == entry.name for f in fields):
            raise SchemaError(source, f"{key}.name", f"duplicate field '{entry.name}'")
        start, stop = _slot_range(source, entry.slots, f"{key}.slots", 0, shared_stop)
        if start != expected_start:
            raise SchemaError(
                source,
                f"{key}.slots",
                f"fields must be contiguous in slot order: expected start {expected_start}, found {start}",
            )
        components = _distinct(source, entry.components, f"{key}.components")
        if len(components) != stop - start:
            raise SchemaError(
                source, f"{key}.components", f"{len(components)} names for the {stop - start} slots [{start}, {stop})"
            )
        if entry.frame not in FRAMES:
            raise SchemaError(source, f"{key}.frame", f"expected one of {', '.join(FRAMES)}, found {entry.frame!r}")
        fields.append(
            SlotField(
                entry.name, start, stop, components, entry.unit, entry.frame, entry.time_derivative, entry.meaning
            )
        )
        expected_start = stop
    if expected_start != shared_stop:
        raise SchemaError(source, "fields", f"the shared fields end at slot {expected_start}, expected {shared_stop}")
    joints = g1_joint_names()[:LOWER_JOINT_COUNT]
    for f in fields:
        if f.frame == "joint" and f.components != joints:
            raise SchemaError(
                source,
                f"fields[{f.name}].components",
                f"joint fields must list the 15 lower-body + waist joints in Unitree SDK order ({', '.join(joints)})",
            )
    return tuple(fields)


def _parse_residual(source: str | Path, entry: ResidualFile, key: str) -> ResidualEntry:
    """One registry entry: its type, codes and derivation kind agree (slot ranges and duplicates are checked by the
    caller)."""
    if "." in entry.name:
        raise SchemaError(source, f"{key}.name", "residual names cannot contain '.'")
    rtype = entry.type
    if rtype not in RESIDUAL_TYPES:
        raise SchemaError(source, f"{key}.type", f"expected one of {', '.join(RESIDUAL_TYPES)}, found {rtype!r}")
    codes: dict[str, int] = {}
    if rtype == "categorical":
        if not entry.codes:
            raise SchemaError(source, f"{key}.codes", "a categorical field needs a mapping label -> integer code")
        codes = dict(entry.codes)
        if len(set(codes.values())) != len(codes):
            raise SchemaError(source, f"{key}.codes", "codes must be distinct")
    elif entry.codes is not None:
        raise SchemaError(source, f"{key}.codes", f"only categorical fields have codes (type is {rtype})")
    deriv, dkey = entry.derivation, f"{key}.derivation"
    if deriv.kind not in DERIVATION_KINDS:
        raise SchemaError(
            source, f"{dkey}.kind", f"unknown derivation kind {deriv.kind!r} (known: {', '.join(DERIVATION_KINDS)})"
        )
    kind = DERIVATION_KINDS[deriv.kind]
    params = _distinct(source, deriv.parameters, f"{dkey}.parameters")
    if set(params) != set(kind.parameters):
        raise SchemaError(
            source,
            f"{dkey}.parameters",
            f"kind '{deriv.kind}' takes exactly {list(kind.parameters)}, found {list(params)}",
        )
    if kind.value_type != "any" and kind.value_type != rtype:
        raise SchemaError(
            source,
            f"{key}.type",
            f"derivation kind '{deriv.kind}' produces {kind.value_type} values, the field is {rtype}",
        )
    if kind.code_labels and set(codes) != set(kind.code_labels):
        raise SchemaError(
            source,
            f"{key}.codes",
            f"kind '{deriv.kind}' assigns the labels {list(kind.code_labels)}, found {sorted(codes)}",
        )
    if deriv.parameters_location != f"derivation.{entry.name}":
        raise SchemaError(
            source,
            f"{dkey}.parameters_location",
            f"expected 'derivation.{entry.name}' (the consuming profiles' key), found {deriv.parameters_location!r}",
        )
    return ResidualEntry(
        slot=entry.slot,
        name=entry.name,
        type=rtype,
        codes=MappingProxyType(codes),
        unit=entry.unit,
        meaning=entry.meaning,
        derivation_kind=deriv.kind,
        parameters=params,
        parameters_location=deriv.parameters_location,
        consumers=_distinct(source, entry.consumers, f"{key}.consumers"),
    )


def _parse_registry(source: str | Path, data: Any, residual_range: tuple[int, int]) -> tuple[ResidualEntry, ...]:
    file = parse_contract(RegistryFile, _check_header(source, data, REGISTRY_KIND), source)
    slots = _slot_range(source, file.slots, "slots", 0, 10_000)
    if slots != residual_range:
        raise SchemaError(
            source, "slots", f"expected the slot table's residual_slots {list(residual_range)}, found {list(slots)}"
        )
    entries: list[ResidualEntry] = []
    for key, raw in named_entries(file.entries, source, "entries"):
        entry = parse_contract(ResidualFile, raw, source, prefix=key)
        if not residual_range[0] <= entry.slot < residual_range[1]:
            raise SchemaError(
                source,
                f"{key}.slot",
                f"expected a slot in [{residual_range[0]}, {residual_range[1]}), found {entry.slot}",
            )
        for other in entries:
            if other.slot == entry.slot:
                raise SchemaError(source, f"{key}.slot", f"slot {entry.slot} is already registered to '{other.name}'")
            if other.name == entry.name:
                raise SchemaError(source, f"{key}.name", f"duplicate residual '{entry.name}'")
        entries.append(_parse_residual(source, entry, key))
    return tuple(sorted(entries, key=lambda e: e.slot))


def parse_spec(slots_data: Any, slots_source: str | Path, registry_data: Any, registry_source: str | Path) -> UwbcSpec:
    """Validate a parsed slot table and residual registry.

    Raises:
        SchemaError: naming the file and the bad key.
    """
    source = slots_source
    file = parse_contract(SlotsFile, _check_header(source, slots_data, SLOTS_KIND), source)
    dim = file.dim
    shared = _slot_range(source, file.shared_slots, "shared_slots", 0, dim)
    if shared[0] != 0:
        raise SchemaError(source, "shared_slots", f"the shared slots start at 0, found {shared[0]}")
    residual_range = _slot_range(source, file.residual_slots, "residual_slots", 0, dim)
    if residual_range != (shared[1], dim):
        raise SchemaError(
            source,
            "residual_slots",
            f"expected [{shared[1]}, {dim}] (after the shared slots, up to dim), found {list(residual_range)}",
        )
    fields = _parse_fields(source, file.fields, shared[1])
    arm_joints = _distinct(source, file.manipulation.arm_joints, "manipulation.arm_joints")
    if arm_joints != g1_joint_names()[LOWER_JOINT_COUNT:]:
        raise SchemaError(
            source, "manipulation.arm_joints", "expected the 14 arm joints in Unitree SDK order (indices 15..28)"
        )
    residuals = _parse_registry(registry_source, registry_data, residual_range)
    return UwbcSpec(
        name=file.name,
        dim=dim,
        residual_start=residual_range[0],
        fields=fields,
        residuals=residuals,
        arm_joints=arm_joints,
        slots_path=str(slots_source),
        registry_path=str(registry_source),
        content_hash=content_hash({"slots": slots_data, "registry": registry_data}),
        revision=file.revision,
    )


def load_spec(slots_path: str | Path | None = None, registry_path: str | Path | None = None) -> UwbcSpec:
    """Load and validate the slot table and its residual registry.

    Args:
        slots_path: a ``wbdata.uwbc_slots`` YAML file; None for the packaged ``schemas/uwbc/uwbc1.yaml`` (cached).
        registry_path: the residual registry; None for the file the slot table names (``residual_registry``,
            relative to ``schemas/``).
    """
    if slots_path is None and registry_path is None:
        return default_spec()
    return _load(
        Path(slots_path) if slots_path else schemas_root() / DEFAULT_SLOTS,
        Path(registry_path) if registry_path else None,
    )


@lru_cache(maxsize=1)
def default_spec() -> UwbcSpec:
    """The packaged uwbc-1 spec (cached; immutable)."""
    return _load(schemas_root() / DEFAULT_SLOTS, None)


def _load(slots_path: Path, registry_path: Path | None) -> UwbcSpec:
    slots_data = load_yaml(slots_path)
    if registry_path is None:
        rel = slots_data.get("residual_registry")
        if not isinstance(rel, str) or not rel:
            raise SchemaError(slots_path, "residual_registry", f"expected a path under schemas/, found {rel!r}")
        registry_path = schemas_root() / rel
    return parse_spec(slots_data, slots_path, load_yaml(registry_path), registry_path)
