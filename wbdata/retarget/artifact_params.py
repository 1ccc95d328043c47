"""Typed parameters of the retarget artifact steps, read from a section of a versioned YAML contract.

Each step (contacts, ground, foot lock, smoothing, quality) declares its parameters as a frozen
:class:`~wbdata.schema.Contract` (pydantic) model whose fields carry the bounds (``Field(ge=...)``,
``Literal[...]`` choices); the values live in ``schemas/retarget/artifacts.yaml`` (or ``quality.yaml``), not in
code. A model may add cross-field checks in a ``check(self) -> list[(field, reason)]`` method.
:func:`resolve_params` turns a step's ``params`` argument into that model:

- ``None``: the section of the packaged YAML;
- a mapping: the packaged section with these keys overridden (a partial override is fine);
- an instance of the model: used as is.

Validation names the file (``<params>`` for a caller's mapping) and the bad key, e.g.
``schemas/retarget/artifacts.yaml: key 'contacts.exit_height_m': expected >= enter_height_m (0.03), found 0.01``.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any, TypeVar

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_schema, parse_contract, schemas_root

ARTIFACTS_FILE = "retarget/artifacts.yaml"
ARTIFACTS_KIND = "wbdata.retarget_artifacts"
OVERRIDE_SOURCE = "<params>"

P = TypeVar("P", bound=Contract)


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


def params_from_mapping(cls: type[P], values: Any, source: str, section: str) -> P:
    """Validate ``values`` as the model ``cls`` (every field required, no unknown key), then its ``check()``.

    Raises:
        SchemaError: naming ``source`` and ``<section>.<key>``.
    """
    params = parse_contract(cls, values, source, prefix=section)
    check = getattr(params, "check", None)
    if check is not None:
        for name, reason in check():
            raise SchemaError(source, f"{section}.{name}", reason)
    return params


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
    return params_from_mapping(cls, defaults.model_dump() | dict(params), OVERRIDE_SOURCE, section)


@cache
def _packaged_params(cls: type[P], section: str, relative_path: str, kind: str) -> P:
    source = str(schemas_root() / relative_path)
    return params_from_mapping(cls, packaged_section(relative_path, kind, section), source, section)
