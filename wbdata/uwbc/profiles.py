"""Controller capability profiles (``schemas/controllers/<name>.yaml``): what a whole-body controller consumes.

A profile registers the UWBC fields and residual fields a controller consumes, their valid ranges, its control
rate, the parameters of the residual derivations, and the mapping between UWBC and the controller's native
command vector in both directions. Adding a controller is adding a file. :func:`load_profile` validates a file
against the slot table and residual registry (:mod:`wbdata.uwbc.spec`) and raises
:class:`~wbdata.errors.SchemaError` naming the file and the bad key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any

import numpy as np
import pydantic
from pydantic import Field, PositiveFloat

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_yaml, named_entries, parse_contract, schemas_root
from wbdata.uwbc.spec import UwbcSpec, content_hash, default_spec

PROFILE_KIND = "wbdata.controller_profile"
PROFILE_VERSION = 1
PROFILES_DIR = "controllers"
#: The controller profiles labelled by default (name order, which is the order labels are computed in).
DEFAULT_PROFILES: tuple[str, ...] = ("amo", "gear_wbc", "sonic")
#: Native-mapping ops: name -> (number of UWBC slots it names under ``slot``/``slots``, directions it may be used
#: in). The composing ops also name the pelvis tilt slots (``tilt: [roll, pitch]``) and the ``component`` they give.
NATIVE_OPS: dict[str, tuple[int, tuple[str, ...]]] = {
    "copy": (1, ("from_uwbc", "to_uwbc")),
    "affine": (1, ("from_uwbc", "to_uwbc")),
    "angle_of_sin_cos": (2, ("from_uwbc",)),
    "sin_cos": (2, ("to_uwbc",)),
    "code_map": (1, ("from_uwbc", "to_uwbc")),
    "heading_to_body": (3, ("from_uwbc",)),
    "body_to_heading": (3, ("to_uwbc",)),
    "rpy_compose_tilt": (3, ("from_uwbc",)),
    "rpy_remove_tilt": (3, ("to_uwbc",)),
}
#: The op of to_uwbc that inverts each from_uwbc op.
INVERSE_OP = {
    "copy": "copy",
    "affine": "affine",
    "angle_of_sin_cos": "sin_cos",
    "code_map": "code_map",
    "heading_to_body": "body_to_heading",
    "rpy_compose_tilt": "rpy_remove_tilt",
}
#: Composing ops -> the names of their ``component`` values (index = position in ``slots``).
COMPONENTS = {
    "heading_to_body": ("x", "y", "z"),
    "body_to_heading": ("x", "y", "z"),
    "rpy_compose_tilt": ("roll", "pitch", "yaw"),
    "rpy_remove_tilt": ("roll", "pitch", "yaw"),
}
#: Frames a native component can be expressed in (``frame:`` of each component): the UWBC frames, plus ``none``
#: for flags and codes. ``pelvis`` = the pelvis body frame (vectors) or relative to the pelvis (orientations).
NATIVE_FRAMES = ("heading", "pelvis", "episode", "world", "joint", "none")
#: The frame each composing from_uwbc op gives its value in.
OP_FRAME = {"heading_to_body": "pelvis", "rpy_compose_tilt": "heading"}
#: Pelvis tilt magnitude (rad) of the random frames the load-time round-trip check runs the mapping on.
ROUND_TRIP_TILT_RAD = 0.6
ROBOT_RANGES = ("position_limits", "velocity_limits")


@dataclass(frozen=True)
class NativeOp:
    """One direction of one native component's mapping.

    Attributes:
        op: a key of :data:`NATIVE_OPS`.
        slots: the UWBC slots the op names (read by from_uwbc, written by to_uwbc; the composing ops read all three
            slots of the vector / angle triple and write ``slots[component]``).
        scale, offset: affine only (n = scale * u + offset, or u = scale * n + offset).
        code_map: code_map only: integer code -> integer code.
        tilt: composing ops only: the pelvis tilt slots (roll, pitch) = (11, 12).
        component: composing ops only: index into ``slots`` of the component this native entry is.
    """

    op: str
    slots: tuple[int, ...]
    scale: float = 1.0
    offset: float = 0.0
    code_map: Mapping[int, int] = field(default_factory=lambda: MappingProxyType({}))
    tilt: tuple[int, ...] = ()
    component: int = -1

    @property
    def reads(self) -> tuple[int, ...]:
        """UWBC slots the value depends on (from_uwbc) or that the inverse needs (to_uwbc): slots + tilt."""
        return self.slots + self.tilt

    @property
    def writes(self) -> tuple[int, ...]:
        """UWBC slots a to_uwbc op writes."""
        return (self.slots[self.component],) if self.op in COMPONENTS else self.slots


@dataclass(frozen=True)
class NativeComponent:
    """One entry of the controller's native command vector: name, unit, the frame its value is expressed in (one of
    :data:`NATIVE_FRAMES`) and both mapping directions."""

    name: str
    unit: str
    frame: str
    from_uwbc: NativeOp
    to_uwbc: NativeOp


@dataclass(frozen=True, eq=False)
class Profile:
    """A validated controller capability profile.

    Attributes:
        name: profile id (= file stem, e.g. ``amo``).
        title: human-readable controller name.
        sources: where the facts come from (repository@commit).
        control_rate_hz: command rate of the controller, Hz.
        consumes: the UWBC field references it consumes, as written.
        residuals: the residual fields it consumes.
        consumed: (dim,) bool, read-only: the slots it consumes (shared + residual).
        range_lower, range_upper: (dim,) float64, read-only: valid range per slot in UWBC units (NaN = none).
        derivation: residual name -> parameter name -> value.
        native: the native command vector, in native order.
        context_slots: slots the native vector is computed from but that no component writes back (the pelvis
            tilt, the other components of a rotated vector): ``native_to_uwbc`` needs them from a UWBC context
            (the robot's measured state).
        derived_by_controller: UWBC fields the controller decides itself from its other commands (not consumed,
            never in its mask) -> reason.
        path: the file it was loaded from.
        content_hash: sha256 of the file's parsed content.
    """

    name: str
    title: str
    sources: tuple[str, ...]
    control_rate_hz: float
    consumes: tuple[str, ...]
    residuals: tuple[str, ...]
    consumed: np.ndarray
    range_lower: np.ndarray
    range_upper: np.ndarray
    derivation: Mapping[str, Mapping[str, float]]
    native: tuple[NativeComponent, ...]
    context_slots: tuple[int, ...]
    derived_by_controller: Mapping[str, str]
    path: str
    content_hash: str

    @property
    def native_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.native)

    @property
    def native_dim(self) -> int:
        return len(self.native)


Name = Annotated[str, Field(min_length=1)]
SlotIndex = int


class _OpFile(Contract):
    op: str


class _OneSlotFile(_OpFile):
    slot: SlotIndex


class AffineFile(_OneSlotFile):
    scale: float
    offset: float


class CodeMapFile(_OneSlotFile):
    map: Annotated[dict[int, int], Field(min_length=1)]


class _SlotsFile(_OpFile):
    slots: list[SlotIndex]


class ComposingFile(_SlotsFile):
    tilt: list[SlotIndex]
    component: str


#: The file model of each native op (the keys it takes besides ``op``).
OP_FILES: Mapping[str, type[_OpFile]] = MappingProxyType(
    {
        "copy": _OneSlotFile,
        "affine": AffineFile,
        "code_map": CodeMapFile,
        "angle_of_sin_cos": _SlotsFile,
        "sin_cos": _SlotsFile,
        **{op: ComposingFile for op in ("heading_to_body", "body_to_heading", "rpy_compose_tilt", "rpy_remove_tilt")},
    }
)


class NativeComponentFile(Contract):
    name: Name
    unit: Name
    frame: str
    from_uwbc: Any
    to_uwbc: Any


class NativeFile(Contract):
    components: list[Any]


class RobotRangeFile(Contract):
    from_robot: str


class ProfileFile(Contract):
    """A ``wbdata.controller_profile`` file without its envelope; native components are validated one by one
    (errors name them: ``native.components[vx].frame``)."""

    name: Name
    title: Name
    sources: list[Name] = []
    control_rate_hz: PositiveFloat
    consumes: list[Name]
    residuals: list[Name]
    valid_ranges: dict[str, Any]
    derivation: dict[str, dict[str, Any]]
    native: NativeFile
    derived_by_controller: dict[str, Name] = {}


class _Source:
    """The file being validated: every failure is a SchemaError naming it and the dotted key."""

    def __init__(self, source: str | Path):
        self.source = str(source)

    def fail(self, key: str, reason: str) -> SchemaError:
        return SchemaError(self.source, key or "<root>", reason)

    def names(self, names: list[str], key: str) -> tuple[str, ...]:
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise self.fail(key, f"duplicate name '{dup[0]}'")
        return tuple(names)

    def interval(self, value: Any, key: str) -> tuple[float, float]:
        """``[lower, upper]`` with lower < upper."""
        lo, hi = parse_contract(_Interval, {"v": value}, self.source, prefix=key).v
        if not lo < hi:
            raise self.fail(key, f"expected lower < upper, found [{lo}, {hi}]")
        return lo, hi


class _Interval(Contract):
    v: Annotated[list[float], Field(min_length=2, max_length=2)]


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _slot_list(ck: _Source, raw: list[int], key: str, width: int, spec: UwbcSpec) -> tuple[int, ...]:
    if len(raw) != width:
        raise ck.fail(key, f"expected a list of {width} slots, found {raw!r}")
    slots = tuple(raw)
    for s in slots:
        if not 0 <= s < spec.dim:
            raise ck.fail(key, f"slot {s} is outside [0, {spec.dim})")
    return slots


def _native_op(ck: _Source, value: Any, key: str, direction: str, spec: UwbcSpec) -> NativeOp:
    if not isinstance(value, dict) or value.get("op") not in NATIVE_OPS:
        found = value.get("op") if isinstance(value, dict) else value
        raise ck.fail(f"{key}.op", f"expected one of {', '.join(NATIVE_OPS)}, found {found!r}")
    op = value["op"]
    width, directions = NATIVE_OPS[op]
    if direction not in directions:
        raise ck.fail(f"{key}.op", f"op '{op}' cannot be used in {direction}")
    file = parse_contract(OP_FILES[op], value, ck.source, prefix=key)
    if isinstance(file, _OneSlotFile):
        slots = (file.slot,)
        if not 0 <= slots[0] < spec.dim:
            raise ck.fail(f"{key}.slot", f"slot {slots[0]} is outside [0, {spec.dim})")
    else:
        assert isinstance(file, _SlotsFile)
        slots = _slot_list(ck, file.slots, f"{key}.slots", width, spec)
    fields: dict[str, Any] = {}
    if isinstance(file, AffineFile):
        fields["scale"], fields["offset"] = file.scale, file.offset
        if file.scale == 0:
            raise ck.fail(f"{key}.scale", "an affine map needs a non-zero scale")
    if isinstance(file, CodeMapFile):
        fields["code_map"] = MappingProxyType(dict(file.map))
    if isinstance(file, ComposingFile):
        tilt = _slot_list(ck, file.tilt, f"{key}.tilt", 2, spec)
        expected_tilt = spec.resolve("pelvis_tilt")
        if tilt != expected_tilt:
            raise ck.fail(f"{key}.tilt", f"expected the pelvis_tilt slots {list(expected_tilt)}, found {list(tilt)}")
        names = COMPONENTS[op]
        if file.component not in names:
            raise ck.fail(f"{key}.component", f"expected one of {', '.join(names)}, found {file.component!r}")
        fields["tilt"], fields["component"] = tilt, names.index(file.component)
        fields_of = {spec.slot_names[s].partition(".")[0] for s in slots}
        if len(fields_of) != 1:
            raise ck.fail(f"{key}.slots", f"the three slots must be one UWBC field, found {sorted(fields_of)}")
        expected_field = {
            "heading_to_body": ("heading", "vector"),
            "body_to_heading": ("heading", "vector"),
            "rpy_compose_tilt": ("pelvis", "angles"),
            "rpy_remove_tilt": ("pelvis", "angles"),
        }[op]
        f = spec.field(fields_of.pop())
        if f.frame != expected_field[0] or tuple(f.slot_of(c) for c in f.components) != slots:
            raise ck.fail(
                f"{key}.slots",
                f"op '{op}' needs the three slots, in order, of a field in the "
                f"{expected_field[0]} frame, found {list(slots)} ({f.name}, {f.frame})",
            )
    return NativeOp(op, slots, **fields)


def _check_inverse(ck: _Source, key: str, fwd: NativeOp, inv: NativeOp, spec: UwbcSpec) -> None:
    """to_uwbc must undo from_uwbc on the same slots."""
    if inv.op != INVERSE_OP[fwd.op]:
        raise ck.fail(
            f"{key}.to_uwbc.op", f"from_uwbc op '{fwd.op}' is undone by '{INVERSE_OP[fwd.op]}', found '{inv.op}'"
        )
    if inv.slots != fwd.slots:
        raise ck.fail(f"{key}.to_uwbc", f"writes slots {list(inv.slots)}, but from_uwbc reads {list(fwd.slots)}")
    if (inv.tilt, inv.component) != (fwd.tilt, fwd.component):
        raise ck.fail(f"{key}.to_uwbc", "tilt and component must be those of from_uwbc")
    if fwd.op == "affine":
        # u = a' (a u + b) + b' is the identity iff a' a = 1 and a' b + b' = 0.
        if not (
            math.isclose(inv.scale * fwd.scale, 1.0, abs_tol=1e-12)
            and math.isclose(inv.scale * fwd.offset + inv.offset, 0.0, abs_tol=1e-12)
        ):
            raise ck.fail(f"{key}.to_uwbc", "scale/offset do not invert from_uwbc's affine map")
    if fwd.op == "code_map":
        entry = spec.residual_at(fwd.slots[0])
        if entry is None or entry.type != "categorical":
            raise ck.fail(
                f"{key}.from_uwbc.slot", f"code_map needs a categorical residual slot, slot {fwd.slots[0]} is not one"
            )
        codes = set(entry.codes.values())
        if set(fwd.code_map) != codes:
            raise ck.fail(
                f"{key}.from_uwbc.map",
                f"must map every code of '{entry.name}' ({sorted(codes)}), found {sorted(fwd.code_map)}",
            )
        for code, native in fwd.code_map.items():
            if inv.code_map.get(native) != code:
                raise ck.fail(f"{key}.to_uwbc.map", f"native code {native} must map back to {code}")
        if not set(inv.code_map.values()) <= codes:
            raise ck.fail(f"{key}.to_uwbc.map", f"maps to codes outside '{entry.name}' ({sorted(codes)})")


def _expected_frame(op: NativeOp, spec: UwbcSpec) -> str:
    """The frame a from_uwbc op gives its value in: the composing op's, else the frame of the UWBC field it reads
    (``none`` for residual slots)."""
    if op.op in OP_FRAME:
        return OP_FRAME[op.op]
    slot = op.slots[0]
    if slot >= spec.residual_start:
        return "none"
    return spec.field(spec.slot_names[slot].partition(".")[0]).frame


def _resolve(ck: _Source, spec: UwbcSpec, ref: Any, key: str) -> tuple[int, ...]:
    """The slots of a field reference (``FIELD`` or ``FIELD.COMPONENT``); SchemaError naming ``key`` if unknown."""
    try:
        return spec.resolve(str(ref))
    except KeyError as exc:
        raise ck.fail(key, str(exc.args[0])) from None


def _derived_by_controller(ck: _Source, raw: dict[str, str], consumed: np.ndarray, spec: UwbcSpec) -> dict[str, str]:
    """``derived_by_controller``: field -> reason; the fields must exist and must not be consumed."""
    out: dict[str, str] = {}
    for ref, reason in raw.items():
        key = f"derived_by_controller.{ref}"
        slots = _resolve(ck, spec, ref, key)
        if consumed[list(slots)].any():
            raise ck.fail(
                key, f"{ref!r} is consumed (consumes/residuals); a field the controller derives itself is not consumed"
            )
        out[str(ref)] = reason
    return out


def _native_components(ck: _Source, raw: NativeFile, consumed: np.ndarray, spec: UwbcSpec) -> list[NativeComponent]:
    """Parse ``native.components``: ops, their frames, what they read (consumed only) and write (each slot once)."""
    components: list[NativeComponent] = []
    written = np.zeros(spec.dim, bool)
    for key, raw_comp in named_entries(raw.components, ck.source, "native.components"):
        comp = parse_contract(NativeComponentFile, raw_comp, ck.source, prefix=key).model_dump()
        cname = comp["name"]
        if any(c.name == cname for c in components):
            raise ck.fail(f"{key}.name", f"duplicate native component '{cname}'")
        fwd = _native_op(ck, comp["from_uwbc"], f"{key}.from_uwbc", "from_uwbc", spec)
        inv = _native_op(ck, comp["to_uwbc"], f"{key}.to_uwbc", "to_uwbc", spec)
        _check_inverse(ck, key, fwd, inv, spec)
        for s in fwd.reads:
            if not consumed[s]:
                raise ck.fail(
                    f"{key}.from_uwbc", f"reads slot {s} ({spec.slot_names[s]}), which the profile does not consume"
                )
        frame = comp["frame"]
        if frame not in NATIVE_FRAMES:
            raise ck.fail(f"{key}.frame", f"expected one of {', '.join(NATIVE_FRAMES)}, found {frame!r}")
        expected = _expected_frame(fwd, spec)
        if frame != expected:
            raise ck.fail(
                f"{key}.frame",
                f"from_uwbc op '{fwd.op}' on slots {list(fwd.slots)} gives a value in the "
                f"'{expected}' frame, found '{frame}'",
            )
        for s in inv.writes:
            if written[s]:
                raise ck.fail(
                    f"{key}.to_uwbc", f"slot {s} ({spec.slot_names[s]}) is already written by another component"
                )
            written[s] = True
        components.append(NativeComponent(cname, comp["unit"], frame, fwd, inv))
    for c in components:
        if c.from_uwbc.op == "rpy_compose_tilt":
            group = {
                o.from_uwbc.component
                for o in components
                if o.from_uwbc.op == c.from_uwbc.op and o.from_uwbc.slots == c.from_uwbc.slots
            }
            if group != {0, 1, 2}:
                raise ck.fail(
                    f"native.components[{c.name}].from_uwbc",
                    "rpy_compose_tilt needs the roll, pitch and yaw components of its slots, each once",
                )
    return components


def _round_trip_sample(spec: UwbcSpec, num_frames: int = 64) -> np.ndarray:
    """(num_frames, dim) random valid UWBC values (seeded): unit (sin, cos) pairs, 0/1 flags, registered codes,
    pelvis tilt within +-ROUND_TRIP_TILT_RAD."""
    rng = np.random.default_rng(0)
    u = rng.uniform(-1.0, 1.0, size=(num_frames, spec.dim))
    psi = rng.uniform(-math.pi, math.pi, num_frames)
    sin_cos = spec.resolve("heading")
    u[:, sin_cos[0]], u[:, sin_cos[1]] = np.sin(psi), np.cos(psi)
    u[:, list(spec.resolve("pelvis_tilt"))] *= ROUND_TRIP_TILT_RAD
    for entry in spec.residuals:
        if entry.type == "binary":
            u[:, entry.slot] = rng.integers(0, 2, num_frames)
        elif entry.type == "categorical":
            u[:, entry.slot] = rng.choice(sorted(entry.codes.values()), num_frames)
    return u


def _check_round_trip(ck: _Source, components: list[NativeComponent], context: tuple[int, ...], spec: UwbcSpec) -> None:
    """to_uwbc must undo from_uwbc numerically, on random frames with a random pelvis tilt."""
    from wbdata.uwbc.native import components_from_uwbc, components_to_uwbc

    u = _round_trip_sample(spec)
    native = components_from_uwbc(components, u, "round-trip check")
    back, _ = components_to_uwbc(components, native, spec.dim, u, context, "round-trip check")
    for c in components:
        err = float(np.max(np.abs(back[:, list(c.to_uwbc.writes)] - u[:, list(c.to_uwbc.writes)])))
        if not err < 1e-9:
            raise ck.fail(
                f"native.components[{c.name}].to_uwbc",
                f"does not invert from_uwbc (round trip with a random pelvis tilt is off by {err:.3g})",
            )


def _robot_ranges(which: str, slots: tuple[int, ...], spec: UwbcSpec) -> list[tuple[float, float]]:
    """Per-slot ranges of a joint field from the embedded G1 model (URDF position / velocity limits)."""
    from wbdata.robot import g1

    description = g1()
    names = spec.slot_names
    out = []
    for s in slots:
        joint = description.joint(names[s].split(".", 1)[1])
        if which == "position_limits":
            out.append(tuple(joint.position_limits_rad))
        else:
            out.append((-joint.velocity_limit_rad_s, joint.velocity_limit_rad_s))
    return out


def parse_profile(data: Any, source: str | Path, spec: UwbcSpec | None = None) -> Profile:
    """Validate a parsed profile mapping against ``spec`` (default: the packaged uwbc-1).

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    spec = spec or default_spec()
    ck = _Source(source)
    if not isinstance(data, dict):
        raise ck.fail("<root>", "expected a mapping at the top level")
    if data.get("schema") != PROFILE_KIND:
        raise ck.fail("schema", f"expected '{PROFILE_KIND}', found {data.get('schema')!r}")
    if isinstance(data.get("version"), bool) or data.get("version") != PROFILE_VERSION:
        raise ck.fail("version", f"expected {PROFILE_VERSION}, found {data.get('version')!r}")
    file = parse_contract(ProfileFile, {k: v for k, v in data.items() if k not in ("schema", "version")}, source)
    name = file.name
    stem = Path(str(source)).stem
    if stem != name and Path(str(source)).suffix in (".yaml", ".yml"):
        raise ck.fail("name", f"must equal the file name stem '{stem}', found '{name}'")
    sources = ck.names(file.sources, "sources")
    rate = file.control_rate_hz

    consumed = np.zeros(spec.dim, bool)
    consumes = ck.names(file.consumes, "consumes")
    shared_names = {f.name for f in spec.fields}
    for i, ref in enumerate(consumes):
        if ref.partition(".")[0] not in shared_names:
            raise ck.fail(f"consumes[{i}]", f"unknown UWBC field {ref!r} (fields: {', '.join(sorted(shared_names))})")
        slots = _resolve(ck, spec, ref, f"consumes[{i}]")
        if consumed[list(slots)].any():
            raise ck.fail(f"consumes[{i}]", f"{ref!r} overlaps an earlier entry")
        consumed[list(slots)] = True

    residuals = ck.names(file.residuals, "residuals")
    for i, rname in enumerate(residuals):
        try:
            entry = spec.residual(rname)
        except KeyError as exc:
            raise ck.fail(f"residuals[{i}]", str(exc.args[0])) from None
        if name not in entry.consumers:
            raise ck.fail(
                f"residuals[{i}]",
                f"the residual registry ({spec.registry_path}) does not list '{name}' among the consumers of '{rname}'",
            )
        consumed[entry.slot] = True
    for entry in spec.residuals:
        if name in entry.consumers and entry.name not in residuals:
            raise ck.fail(
                "residuals",
                f"the residual registry lists '{name}' as a consumer of '{entry.name}', "
                "but the profile does not consume it",
            )

    lower = np.full(spec.dim, np.nan)
    upper = np.full(spec.dim, np.nan)
    for ref, value in file.valid_ranges.items():
        key = f"valid_ranges.{ref}"
        slots = _resolve(ck, spec, ref, key)
        if not consumed[list(slots)].all():
            raise ck.fail(key, f"{ref!r} is not consumed by this profile")
        if isinstance(value, dict):
            which = parse_contract(RobotRangeFile, value, source, prefix=key).from_robot
            if which not in ROBOT_RANGES:
                raise ck.fail(f"{key}.from_robot", f"expected one of {', '.join(ROBOT_RANGES)}, found {which!r}")
            slot_field = spec.field(str(ref).partition(".")[0])
            if slot_field.frame != "joint":
                raise ck.fail(f"{key}.from_robot", "robot limits apply to joint fields only")
            per_slot = _robot_ranges(which, slots, spec)
        else:
            per_slot = [ck.interval(value, key)] * len(slots)
        for s, (lo, hi) in zip(slots, per_slot):
            lower[s], upper[s] = lo, hi

    derivation_raw = file.derivation
    derivation: dict[str, Mapping[str, float]] = {}
    for rname in residuals:
        entry = spec.residual(rname)
        key = f"derivation.{rname}"
        if rname not in derivation_raw:
            raise ck.fail(key, f"missing (the parameters {list(entry.parameters)} of '{entry.derivation_kind}')")
        values = parse_contract(
            _parameters_model(entry.parameters), derivation_raw[rname], source, prefix=key
        ).model_dump()
        if entry.derivation_kind == "constant":
            allowed = {"binary": {0.0, 1.0}, "categorical": {float(c) for c in entry.codes.values()}}.get(entry.type)
            if allowed is not None and values["value"] not in allowed:
                raise ck.fail(f"{key}.value", f"expected one of {sorted(allowed)} for a {entry.type} field")
        else:
            for p, v in values.items():
                if v < 0:
                    raise ck.fail(f"{key}.{p}", f"thresholds are magnitudes, expected >= 0, found {v}")
        derivation[rname] = MappingProxyType(values)
    extra = sorted(set(derivation_raw) - set(residuals))
    if extra:
        raise ck.fail(f"derivation.{extra[0]}", "parameters for a residual the profile does not consume")

    derived = _derived_by_controller(ck, file.derived_by_controller, consumed, spec)
    components = _native_components(ck, file.native, consumed, spec)
    reads = np.zeros(spec.dim, bool)
    writes = np.zeros(spec.dim, bool)
    for c in components:
        reads[list(c.from_uwbc.reads)] = True
        writes[list(c.to_uwbc.writes)] = True
    missing = np.flatnonzero(consumed & ~reads)
    if missing.size:
        raise ck.fail(
            "native.components",
            f"consumed slot {missing[0]} ({spec.slot_names[missing[0]]}) is read by no "
            "native component's from_uwbc (a field the controller decides itself "
            "belongs under derived_by_controller, not consumes/residuals)",
        )
    context = tuple(int(s) for s in np.flatnonzero(reads & ~writes))
    _check_round_trip(ck, components, context, spec)

    return Profile(
        name=name,
        title=file.title,
        sources=sources,
        control_rate_hz=rate,
        consumes=consumes,
        residuals=residuals,
        consumed=_frozen(consumed),
        range_lower=_frozen(lower),
        range_upper=_frozen(upper),
        derivation=MappingProxyType(derivation),
        native=tuple(components),
        context_slots=context,
        derived_by_controller=MappingProxyType(derived),
        path=str(source),
        content_hash=content_hash(data),
    )


@cache
def _parameters_model(names: tuple[str, ...]) -> type[Contract]:
    """The contract of one residual's derivation parameters: exactly ``names``, each a number."""
    return pydantic.create_model("DerivationParameters", __base__=Contract, **{n: (float, ...) for n in names})


def profiles_dir() -> Path:
    """Directory of the packaged profiles, ``schemas/controllers/``."""
    return schemas_root() / PROFILES_DIR


def available_profiles() -> tuple[str, ...]:
    """Names of the packaged profiles (file stems in ``schemas/controllers/``), sorted."""
    return tuple(sorted(p.stem for p in profiles_dir().glob("*.yaml")))


def load_profile(name_or_path: str | Path, spec: UwbcSpec | None = None) -> Profile:
    """Load one profile: a packaged profile name (``amo``) or a path to a profile YAML file.

    Raises:
        SchemaError: unknown name (listing the available ones) or a malformed file.
    """
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        if spec is None:
            return _packaged(str(name_or_path))
        path = profiles_dir() / f"{name_or_path}.yaml"
        if not path.is_file():
            raise SchemaError(
                profiles_dir(),
                str(name_or_path),
                f"no such controller profile (available: {', '.join(available_profiles())})",
            )
    return parse_profile(load_yaml(path), path, spec)


@cache
def _packaged(name: str) -> Profile:
    path = profiles_dir() / f"{name}.yaml"
    if not path.is_file():
        raise SchemaError(
            profiles_dir(), name, f"no such controller profile (available: {', '.join(available_profiles())})"
        )
    return parse_profile(load_yaml(path), path, default_spec())


def load_profiles(names: list[str] | tuple[str, ...] | str, spec: UwbcSpec | None = None) -> list[Profile]:
    """Load several profiles: a list of names/paths, or a comma-separated string (``"sonic,amo,gear_wbc"``)."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    if not names:
        raise SchemaError("--profiles", "<list>", "expected at least one controller profile")
    profiles = [load_profile(n, spec) for n in names]
    seen: set[str] = set()
    for p in profiles:
        if p.name in seen:
            raise SchemaError("--profiles", p.name, "profile given twice")
        seen.add(p.name)
    return profiles
