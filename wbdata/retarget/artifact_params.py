"""Typed parameters of the retarget artifact steps, read from a section of a versioned YAML contract.

Each step (contacts, ground, foot lock, smoothing, quality) declares a frozen dataclass of its parameters; the
defaults live in ``schemas/retarget/artifacts.yaml`` (or ``quality.yaml``), not in code. :func:`resolve_params`
turns a step's ``params`` argument into that dataclass:

- ``None``: the section of the packaged YAML;
- a mapping: the packaged section with these keys overridden (a partial override is fine);
- an instance of the dataclass: used as is.

Validation names the file (``<params>`` for a caller's mapping) and the bad key, e.g.
``schemas/retarget/artifacts.yaml: key 'contacts.exit_height_m': expected >= contacts.enter_height_m``.
Constraints are declared per field in ``dataclasses.field(metadata=...)``: ``gt``/``ge``/``le`` bounds and
``choices`` for strings; a dataclass may add cross-field checks in a ``check(self) -> list[(field, reason)]`` method.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from functools import cache
from typing import Any, TypeVar

from wbdata.errors import SchemaError
from wbdata.schema import load_schema, schemas_root

ARTIFACTS_FILE = "retarget/artifacts.yaml"
ARTIFACTS_KIND = "wbdata.retarget_artifacts"
OVERRIDE_SOURCE = "<params>"

P = TypeVar("P")


@cache
def _packaged(relative_path: str, kind: str) -> dict[str, Any]:
    return load_schema(relative_path, kind)


def packaged_section(relative_path: str, kind: str, section: str) -> dict[str, Any]:
    """A copy of one top-level section of a packaged contract (``schemas/<relative_path>``)."""
    data = _packaged(relative_path, kind)
    if section not in data:
        raise SchemaError(schemas_root() / relative_path, section, "missing")
    value = data[section]
    if not isinstance(value, dict):
        raise SchemaError(schemas_root() / relative_path, section, f"expected a mapping, found {type(value).__name__}")
    return dict(value)


def _convert(value: Any, typ: Any, source: str, key: str) -> Any:
    if typ in (float, "float"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SchemaError(source, key, f"expected a number, found {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise SchemaError(source, key, f"expected a finite number, found {value}")
        return value
    if typ in (int, "int"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SchemaError(source, key, f"expected an integer, found {type(value).__name__} {value!r}")
        return value
    if typ in (str, "str"):
        if not isinstance(value, str):
            raise SchemaError(source, key, f"expected a string, found {type(value).__name__} {value!r}")
        return value
    if typ in (bool, "bool"):
        if not isinstance(value, bool):
            raise SchemaError(source, key, f"expected true/false, found {value!r}")
        return value
    raise TypeError(f"unsupported parameter type {typ!r} for {key}")  # a programming error, not bad input


def _check_bounds(value: Any, meta: Mapping[str, Any], source: str, key: str) -> None:
    if "choices" in meta and value not in meta["choices"]:
        raise SchemaError(source, key, f"expected one of {', '.join(map(str, meta['choices']))}, found {value!r}")
    if "gt" in meta and not value > meta["gt"]:
        raise SchemaError(source, key, f"expected > {meta['gt']}, found {value}")
    if "ge" in meta and not value >= meta["ge"]:
        raise SchemaError(source, key, f"expected >= {meta['ge']}, found {value}")
    if "le" in meta and not value <= meta["le"]:
        raise SchemaError(source, key, f"expected <= {meta['le']}, found {value}")


def params_from_mapping(cls: type[P], values: Mapping[str, Any], source: str, section: str) -> P:
    """Build the parameter dataclass ``cls`` from ``values``; every field required, no unknown key.

    Raises:
        SchemaError: naming ``source`` and ``<section>.<key>``.
    """
    if not isinstance(values, Mapping):
        raise SchemaError(source, section, f"expected a mapping, found {type(values).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields), key=str)
    if unknown:
        raise SchemaError(source, f"{section}.{unknown[0]}", f"unknown key (known: {', '.join(fields)})")
    missing = [name for name in fields if name not in values]
    if missing:
        raise SchemaError(source, f"{section}.{missing[0]}", "missing")
    converted = {}
    for name, f in fields.items():
        key = f"{section}.{name}"
        converted[name] = _convert(values[name], f.type, source, key)
        _check_bounds(converted[name], f.metadata, source, key)
    obj = cls(**converted)
    check = getattr(obj, "check", None)
    if check is not None:
        for name, reason in check():
            raise SchemaError(source, f"{section}.{name}", reason)
    return obj


def resolve_params(
    cls: type[P],
    params: P | Mapping[str, Any] | None,
    *,
    section: str,
    relative_path: str = ARTIFACTS_FILE,
    kind: str = ARTIFACTS_KIND,
) -> P:
    """The parameters of one step: packaged defaults, a partial override mapping on top of them, or an instance.

    Raises:
        SchemaError: the packaged file or the override is invalid (names the file or ``<params>``, and the key).
    """
    if isinstance(params, cls):
        return params
    defaults = _packaged_params(cls, section, relative_path, kind)
    if params is None:
        return defaults
    if not isinstance(params, Mapping):
        raise SchemaError(
            OVERRIDE_SOURCE, section, f"expected None, a mapping or {cls.__name__}, found {type(params).__name__}"
        )
    merged = dataclasses.asdict(defaults) | dict(params)
    return params_from_mapping(cls, merged, OVERRIDE_SOURCE, section)


@cache
def _packaged_params(cls: type[P], section: str, relative_path: str, kind: str) -> P:
    source = str(schemas_root() / relative_path)
    return params_from_mapping(cls, packaged_section(relative_path, kind, section), source, section)
