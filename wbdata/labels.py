"""The UWBC labels of one robot motion: :class:`Labels`, the one type the labeller returns, the label file holds and
a dataset publishes.

Per frame (T frames at ``fps`` Hz, the motion's): the D = 56 UWBC slots (``schemas/uwbc/uwbc1.yaml``: names,
units, frames) with per-slot validity, each labelled controller profile's mask and its own derivation of the R = 10
residual slots, the manipulation stream (M columns: 14 arm joint targets in rad, SDK joints 15..28, then the hand
model's joints) and the coordination gate g(t) with its parts (arm 0 = left; capabilities in m/s, directions in the
torso frame). Provenance (spec, profile and robot model hashes, smoothing, episode frame, residual sources, gate
parameters, range reports) is the JSON ``meta`` record.

Like the motion types (:mod:`wbdata.motion`), Labels validate on construction (dtypes, shapes, a positive rate)
and store as a pickle-free npz with a JSON metadata record; the keys, dtypes and shapes of that file are the
contract ``schemas/labels/uwbc_labels.yaml`` (format ``wbdata.uwbc_labels/2``; ``/1`` files read too). Errors
name the file (``source``) and the key.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, NamedTuple

import numpy as np

from wbdata.errors import LabelValidationError
from wbdata.io import load_npz_meta, load_npz_safe, save_npz_atomic
from wbdata.motion import RobotMotion
from wbdata.schema import Contract, load_contract

LABEL_FILE_CONTRACT = "labels/uwbc_labels.yaml"
#: The placeholder of per-profile keys in the contract (``mask_{profile}``).
PROFILE_KEY = "{profile}"
#: The gate parts (``gate_<part>``) a label file may carry, besides ``gate`` and ``gate_valid``.
GATE_PARTS = ("g_arm", "c_arm", "c_ref_arm", "direction_torso", "direction_valid")
#: Older label files name the slots ``uwbc_names``.
SLOT_NAMES_ALIAS = "uwbc_names"


class LabelKey(Contract):
    """One npz key of the label file (see the contract's header)."""

    dtype: Literal["float32", "float64", "bool", "str"]
    accepts: str
    shape: list[str | int]
    required: bool
    doc: str


class LabelFileContract(Contract):
    """``schemas/labels/uwbc_labels.yaml``: the label file's format, dimensions and keys."""

    format: str
    readable_formats: list[str]
    dims: dict[str, str]
    keys: dict[str, LabelKey]

    def key(self, name: str) -> LabelKey:
        """The entry of the npz key ``name``; a per-profile key by its template (``mask_amo`` -> ``mask_{profile}``,
        the longest matching prefix: ``residuals_valid_amo`` -> ``residuals_valid_{profile}``)."""
        if name in self.keys:
            return self.keys[name]
        prefixes = [k.split(PROFILE_KEY)[0] for k in self.keys if PROFILE_KEY in k]
        prefix = max((p for p in prefixes if name.startswith(p) and len(name) > len(p)), key=len, default=None)
        if prefix is None:
            raise KeyError(f"'{name}' is not a key of the label file contract")
        return self.keys[prefix + PROFILE_KEY]

    def write_order(self, profiles: tuple[str, ...]) -> list[str]:
        """Every key name in the contract's order, per-profile keys expanded profile by profile."""
        order: list[str] = []
        group: list[str] = []
        for name in [*self.keys, ""]:
            if PROFILE_KEY in name:
                group.append(name)
                continue
            order += [g.replace(PROFILE_KEY, p) for p in profiles for g in group]
            group = []
            if name:
                order.append(name)
        return order


@lru_cache(maxsize=1)
def label_file_contract() -> LabelFileContract:
    """The packaged label file contract (loaded once)."""
    return load_contract(LabelFileContract, LABEL_FILE_CONTRACT, kind="wbdata.label_file")


def _conform(source: str, key: str, value: Any, spec: LabelKey, dims: dict[str, int]) -> np.ndarray:
    """``value`` as an array of the contract's dtype, after checking its dtype kind and its shape against ``dims``
    (a dimension seen for the first time is bound there); raises naming the source and key."""
    arr = np.asarray(value)
    if arr.dtype.kind not in spec.accepts:
        raise LabelValidationError(f"{source}: key '{key}': expected dtype kind {spec.accepts!r}, found {arr.dtype}")
    want = [d if isinstance(d, int) else dims.get(d) for d in spec.shape]
    if arr.ndim != len(want) or any(w is not None and w != a for w, a in zip(want, arr.shape)):
        shown = ", ".join(str(d if isinstance(d, int) else dims.get(d, d)) for d in spec.shape)
        raise LabelValidationError(
            f"{source}: key '{key}': expected shape ({shown}{',' if len(want) == 1 else ''}), found {arr.shape}"
        )
    for d, a in zip(spec.shape, arr.shape):
        if isinstance(d, str):
            dims.setdefault(d, int(a))
    arr = arr.astype(np.str_ if spec.dtype == "str" else spec.dtype, copy=False)
    # read-only, but in its memory order: the labeller's Fortran-ordered columns are stored as they are, so a label
    # file's bytes do not depend on whether its labels were computed or read back
    arr.setflags(write=False)
    return arr


def _names(source: str, key: str, names: Any, count: int, what: str) -> tuple[str, ...]:
    out = tuple(str(n) for n in names)
    if len(out) != count:
        raise LabelValidationError(f"{source}: key '{key}': {len(out)} names for {count} {what}")
    return out


@dataclass(frozen=True, eq=False, kw_only=True)
class Labels:
    """The UWBC labels of one motion (module docstring); validated on construction.

    Attributes:
        uwbc: (T, D) float32 UWBC labels, units per slot (``slot_names``); the residual slots hold, per slot, the
            derivation of the first profile by name that consumes it (``residual_source``).
        uwbc_valid: (T, D) bool, per-slot validity.
        masks: profile -> (D,) bool: consumed by the profile AND provided by the motion (profiles in name order).
        manipulation: (T, M) float32: 14 arm joint targets (rad, SDK 15..28), then the hand model's joints.
        manipulation_names: (M,) column names.
        gate: (T,) float32 coordination gate g(t) in [0, 1]; NaN everywhere when not computed.
        fps: label rate, Hz (the labelled motion's).
        manipulation_valid: (T, M) bool, or None (a label file without it).
        gate_valid: (T,) bool (default: where ``gate`` is finite).
        gate_parts: part (:data:`GATE_PARTS`) -> ``g_arm`` / ``c_arm`` / ``c_ref_arm`` (T, 2) float32 (c in m/s),
            ``direction_torso`` (T, 2, 3) float32 unit task direction (torso frame), ``direction_valid`` (T, 2)
            bool; arm 0 = left; empty without a gate.
        residuals: profile -> (T, R) float32: the last R slots as that profile derives them (empty for a label file
            without them).
        residuals_valid: profile -> (T, R) bool.
        slot_names: (D,) slot names, or () when unknown.
        meta: JSON-able provenance (the label file's metadata record).
        source: where the labels came from (a path, or a description), for error messages.
    """

    uwbc: np.ndarray
    uwbc_valid: np.ndarray
    masks: Mapping[str, np.ndarray]
    manipulation: np.ndarray
    manipulation_names: tuple[str, ...]
    gate: np.ndarray
    fps: float
    manipulation_valid: np.ndarray | None = None
    gate_valid: np.ndarray | None = None
    gate_parts: Mapping[str, np.ndarray] = field(default_factory=dict)
    residuals: Mapping[str, np.ndarray] = field(default_factory=dict)
    residuals_valid: Mapping[str, np.ndarray] = field(default_factory=dict)
    slot_names: tuple[str, ...] = ()
    meta: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<labels>"

    def __post_init__(self) -> None:
        contract, src, set_ = label_file_contract(), self.source, object.__setattr__
        dims: dict[str, int] = {}

        def conform(key: str, value: Any) -> np.ndarray:
            return _conform(src, key, value, contract.key(key), dims)

        set_(self, "uwbc", conform("uwbc", self.uwbc))
        set_(self, "uwbc_valid", conform("uwbc_valid", self.uwbc_valid))
        manipulation = conform("manipulation", self.manipulation)
        set_(self, "manipulation", manipulation)
        names = _names(src, "manipulation_names", self.manipulation_names, manipulation.shape[1], "columns")
        set_(self, "manipulation_names", names)
        if self.manipulation_valid is not None:
            set_(self, "manipulation_valid", conform("manipulation_valid", self.manipulation_valid))
        fps = float(self.fps)
        if not math.isfinite(fps) or fps <= 0:
            raise LabelValidationError(f"{src}: key 'fps': expected a positive rate, found {self.fps}")
        set_(self, "fps", fps)
        if self.slot_names:
            set_(self, "slot_names", _names(src, "slot_names", self.slot_names, dims["D"], "slots"))
        masks = {str(p): conform(f"mask_{p}", self.masks[p]) for p in sorted(self.masks)}
        set_(self, "masks", MappingProxyType(masks))
        if set(self.residuals) != set(self.residuals_valid):
            raise LabelValidationError(f"{src}: residuals and residuals_valid name different profiles")
        residuals, residuals_valid = {}, {}
        for p in sorted(self.residuals):
            residuals[p] = conform(f"residuals_{p}", self.residuals[p])
            residuals_valid[p] = conform(f"residuals_valid_{p}", self.residuals_valid[p])
        if dims.get("R", 0) > dims["D"]:
            raise LabelValidationError(f"{src}: key 'residuals_{p}': {dims['R']} residual slots of {dims['D']}")
        set_(self, "residuals", MappingProxyType(residuals))
        set_(self, "residuals_valid", MappingProxyType(residuals_valid))
        gate = conform("gate", self.gate)
        set_(self, "gate", gate)
        set_(
            self, "gate_valid", conform("gate_valid", np.isfinite(gate) if self.gate_valid is None else self.gate_valid)
        )
        parts = {}
        for name, value in self.gate_parts.items():
            if name not in GATE_PARTS:
                raise LabelValidationError(
                    f"{src}: key 'gate_{name}': unknown gate part (known: {', '.join(GATE_PARTS)})"
                )
            parts[name] = conform(f"gate_{name}", value)
        set_(self, "gate_parts", MappingProxyType(parts))
        set_(self, "meta", MappingProxyType(dict(self.meta)))

    # ---- views ---------------------------------------------------------------------------------------------
    @property
    def num_frames(self) -> int:
        return int(self.uwbc.shape[0])

    @property
    def profiles(self) -> tuple[str, ...]:
        """The labelled profiles (those with a mask), in name order."""
        return tuple(self.masks)

    @property
    def has_gate(self) -> bool:
        """Whether the coordination gate was computed (its parts are present, or some frame has a value)."""
        return bool(self.gate_parts) or bool(np.isfinite(self.gate).any())

    @property
    def residual_width(self) -> int:
        """R, the number of residual slots (the last R of D); 0 without per-profile residuals."""
        return next((int(r.shape[1]) for r in self.residuals.values()), 0)

    @property
    def residual_source(self) -> dict[str, str]:
        """Residual field -> the profile whose derivation ``uwbc`` stores (from ``meta``; {} when unrecorded)."""
        return dict(self.meta.get("residual_source") or {})

    @property
    def hand_model(self) -> str:
        """Hand model id of the manipulation stream ("" for arms only or when unrecorded)."""
        return str(self.meta.get("hand_model") or "")

    @property
    def manipulation_units(self) -> tuple[str, ...]:
        """Unit of each manipulation column (from ``meta``; () when unrecorded)."""
        return tuple(self.meta.get("manipulation_units") or ())

    def active_slots(self) -> dict[str, list[str]]:
        """Profile -> the names of the slots its mask activates (slot indices as strings when ``slot_names`` is
        empty)."""
        names = self.slot_names or tuple(str(i) for i in range(self.uwbc.shape[1]))
        return {p: [names[i] for i in np.flatnonzero(mask)] for p, mask in self.masks.items()}

    def uwbc_for(self, profile: str) -> tuple[np.ndarray, np.ndarray]:
        """(T, D) float32 labels and (T, D) bool validity with ``profile``'s own residual derivation in the residual
        slots.

        Raises:
            LabelValidationError: the profile was not labelled (naming the labelled ones).
        """
        if profile not in self.residuals:
            raise LabelValidationError(
                f"{self.source}: no profile '{profile}' in these labels (profiles: {', '.join(self.profiles)})"
            )
        start = self.uwbc.shape[1] - self.residual_width
        values, valid = self.uwbc.copy(), self.uwbc_valid.copy()
        values[:, start:], valid[:, start:] = self.residuals[profile], self.residuals_valid[profile]
        return values, valid

    def for_dataset(self, profiles: tuple[str, ...], target_profile: str) -> Labels:
        """These labels as a dataset publishes them: ``uwbc`` / ``uwbc_valid`` with ``target_profile``'s own
        residual derivation in the residual slots, masks and residuals of exactly ``profiles`` (in name order).

        Raises:
            LabelValidationError: the target is not one of ``profiles``, or a profile without a mask or residuals in
                these labels (naming it).
        """
        names = tuple(sorted(profiles))
        if target_profile not in names:
            raise LabelValidationError(
                f"{self.source}: target profile '{target_profile}' is not one of the dataset's "
                f"profiles ({', '.join(names)})"
            )
        for name in names:
            if name not in self.masks or name not in self.residuals:
                have = ", ".join(sorted(set(self.masks) & set(self.residuals))) or "none"
                raise LabelValidationError(
                    f"{self.source}: no mask for profile '{name}' or no residuals (the labels "
                    f"have: {have}); label it with that profile"
                )
        uwbc, valid = self.uwbc_for(target_profile)
        return self.replace(
            uwbc=uwbc,
            uwbc_valid=valid,
            masks={n: self.masks[n] for n in names},
            residuals={n: self.residuals[n] for n in names},
            residuals_valid={n: self.residuals_valid[n] for n in names},
            meta={**self.meta, "target_profile": target_profile},
        )

    @cached_property
    def profile_residuals(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(T, P*R) float32 values and bool validity: every profile's residual slots side by side, profiles in name
        order (the ``label.uwbc_residuals`` column); None without per-profile residuals. Computed once: both the
        values and the validity feature read it."""
        if not self.residuals:
            return None
        names = sorted(self.residuals)
        return (
            np.concatenate([self.residuals[n] for n in names], axis=1),
            np.concatenate([self.residuals_valid[n] for n in names], axis=1),
        )

    def replace(self, **changes: Any) -> Labels:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_meta(self, **entries: Any) -> Labels:
        """A copy whose metadata record has ``entries`` added (or replaced)."""
        return self.replace(meta={**self.meta, **entries})

    # ---- storage -------------------------------------------------------------------------------------------
    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The label file's arrays (in the contract's key order) and its JSON metadata record."""
        arrays: dict[str, np.ndarray] = {
            "uwbc": self.uwbc,
            "uwbc_valid": self.uwbc_valid,
            "manipulation": self.manipulation,
            "manipulation_names": np.array(self.manipulation_names, dtype=np.str_),
            "fps": np.array(self.fps, dtype=np.float64),
            "gate": self.gate,
            "gate_valid": np.asarray(self.gate_valid),  # never None once constructed
        }
        if self.manipulation_valid is not None:
            arrays["manipulation_valid"] = self.manipulation_valid
        if self.slot_names:
            arrays["slot_names"] = np.array(self.slot_names, dtype=np.str_)
        for p in self.masks:
            arrays[f"mask_{p}"] = self.masks[p]
        for p in self.residuals:
            arrays[f"residuals_{p}"] = self.residuals[p]
            arrays[f"residuals_valid_{p}"] = self.residuals_valid[p]
        arrays.update({f"gate_{name}": value for name, value in self.gate_parts.items()})
        order = label_file_contract().write_order(tuple(sorted(set(self.masks) | set(self.residuals))))
        meta = {"format": label_file_contract().format, **self.meta}
        return {k: arrays[k] for k in order if k in arrays}, meta

    def save(self, path: str | Path) -> None:
        """Write as a pickle-free npz (the contract's keys), atomically."""
        arrays, meta = self.to_arrays()
        save_npz_atomic(path, arrays, meta)

    @classmethod
    def load(cls, path: str | Path, data: bytes | None = None) -> Labels:
        """Read a label file (never unpickles); from ``data``, the file's bytes already read, when given (``path``
        then only names the file in errors).

        Raises:
            LabelValidationError: unreadable, another format, or a key missing / of the wrong dtype or shape (naming
                the file and key).
        """
        src = str(path)
        try:
            arrays, meta = load_npz_safe(path if data is None else data)
        except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            raise LabelValidationError(f"{src}: cannot read as a label npz: {exc}") from None
        contract = label_file_contract()
        if "format" in meta and meta["format"] not in contract.readable_formats:
            raise LabelValidationError(f"{src}: not a UWBC label file (format {meta['format']!r})")
        for key, spec in contract.keys.items():
            if spec.required and key not in arrays:
                raise LabelValidationError(f"{src}: key '{key}': missing (not a `wbdata label-uwbc` file?)")
        dims: dict[str, int] = {}

        def names(key: str, contract_key: str) -> tuple[str, ...]:
            return tuple(str(n) for n in _conform(src, key, arrays[key], contract.key(contract_key), dims))

        slot_key = "slot_names" if "slot_names" in arrays else SLOT_NAMES_ALIAS
        by_prefix = {
            prefix: {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}
            for prefix in ("mask_", "residuals_valid_", "residuals_")
        }
        residuals = {k: v for k, v in by_prefix["residuals_"].items() if not k.startswith("valid_")}
        return cls(
            uwbc=arrays["uwbc"],
            uwbc_valid=arrays["uwbc_valid"],
            masks=by_prefix["mask_"],
            manipulation=arrays["manipulation"],
            manipulation_names=names("manipulation_names", "manipulation_names"),
            gate=arrays["gate"],
            fps=float(_conform(src, "fps", arrays["fps"], contract.key("fps"), dims)),
            manipulation_valid=arrays.get("manipulation_valid"),
            gate_valid=arrays.get("gate_valid"),
            gate_parts={p: arrays[f"gate_{p}"] for p in GATE_PARTS if f"gate_{p}" in arrays},
            residuals=residuals,
            residuals_valid=by_prefix["residuals_valid_"],
            slot_names=names(slot_key, "slot_names") if slot_key in arrays else (),
            meta=meta,
            source=src,
        )


def is_label_file(path: str | Path) -> bool:
    """Whether ``path`` is an npz whose metadata names a readable label format (only the metadata is decoded)."""
    try:
        return load_npz_meta(path).get("format") in label_file_contract().readable_formats
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError):
        return False


class LabelResult(NamedTuple):
    """What :func:`wbdata.api.label` made of one robot motion: the motion at the label rate (the input itself when
    it was at that rate already) and its labels, frame for frame. A pair, so ``publish([label(motion)], ...)``
    publishes it as it is."""

    motion: RobotMotion
    labels: Labels
