"""Loading the versioned data contracts in ``schemas/`` (YAML), with errors that name the file and the bad key.

One mechanism for every contract: a pydantic v2 model deriving from :class:`Contract`, loaded with
:func:`load_contract`. Defaults live in the YAML files, not in the models (a model field has no default unless the
key is optional in the contract itself)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import pydantic
import yaml

from wbdata.errors import SchemaError


def schemas_root() -> Path:
    """Directory of the packaged ``schemas/`` contracts."""
    return Path(str(resources.files("schemas")))


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Parse one YAML mapping with the safe loader; raises SchemaError naming the file on bad syntax."""
    path = Path(path)
    try:
        # The C loader when libyaml is present (4x faster on the robot description), else the pure-Python one.
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except FileNotFoundError:
        raise SchemaError(path, "<file>", "file not found") from None
    except yaml.YAMLError as exc:
        raise SchemaError(path, "<file>", f"invalid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise SchemaError(path, "<root>", "expected a mapping at the top level")
    return data


def load_schema(relative_path: str, kind: str, *, max_version: int = 1) -> dict[str, Any]:
    """Load ``schemas/<relative_path>`` and check its ``schema`` kind and ``version``.

    Args:
        relative_path: path under ``schemas/``, e.g. ``"skeletons/smpl24.yaml"``.
        kind: expected value of the ``schema`` key, e.g. ``"wbdata.skeleton"``.
        max_version: newest version this code understands.
    """
    path = schemas_root() / relative_path
    data = load_yaml(path)
    if data.get("schema") != kind:
        raise SchemaError(path, "schema", f"expected '{kind}', found {data.get('schema')!r}")
    version = data.get("version")
    if not isinstance(version, int) or not 1 <= version <= max_version:
        raise SchemaError(path, "version", f"expected an integer in 1..{max_version}, found {version!r}")
    return data


class Contract(pydantic.BaseModel):
    """Base of every typed data contract (a YAML file in ``schemas/`` or a user config): frozen, unknown keys
    refused, no NaN/inf, no silent type coercion (``"3"`` is not a number, ``true`` is not ``1``; an integer is
    accepted where a float is expected). Load one with :func:`load_contract` / :func:`parse_contract`; every
    validation failure becomes a :class:`SchemaError` naming the file and the dotted key."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


ContractT = TypeVar("ContractT", bound=pydantic.BaseModel)


def dotted_key(loc: tuple[int | str, ...]) -> str:
    """A pydantic error location as the dotted key our errors name: ``("solver", "tasks", 2, "weight")`` ->
    ``solver.tasks[2].weight``."""
    key = ""
    for part in loc:
        if isinstance(part, int):
            key += f"[{part}]"
        else:
            key += ("." if key else "") + str(part)
    return key or "<root>"


def parse_contract(model: type[ContractT], data: Any, source: str | Path, *, prefix: str = "") -> ContractT:
    """Validate ``data`` (parsed YAML/JSON) as ``model``; raises SchemaError(source, dotted key, reason) for the
    first problem pydantic reports. ``prefix`` is prepended to the key (a contract nested in a larger file)."""
    try:
        return model.model_validate(data)
    except pydantic.ValidationError as exc:
        error = exc.errors(include_url=False)[0]
        key = dotted_key(tuple(error["loc"]))
        if prefix:
            key = prefix if key == "<root>" else f"{prefix}.{key}"
        reason = error["msg"]
        if error["type"] not in ("missing", "extra_forbidden") and "input" in error:
            reason += f", found {error['input']!r}"
        if error["type"] == "missing":
            reason = "missing"
        elif error["type"] == "extra_forbidden":
            reason = "unknown key"
        raise SchemaError(source, key, reason) from None


def named_entries(entries: Any, source: str | Path, key: str) -> list[tuple[str, Any]]:
    """(error key, entry) per entry of the list ``entries``: ``key[name]`` where the entry has a string ``name``
    (errors then name the robot joint, the hand joint, the slot field), else ``key[index]``."""
    if not isinstance(entries, list):
        raise SchemaError(source, key, f"expected a list, found {type(entries).__name__}")
    out = []
    for i, entry in enumerate(entries):
        name = entry.get("name") if isinstance(entry, dict) else None
        out.append((f"{key}[{name}]" if isinstance(name, str) and name else f"{key}[{i}]", entry))
    return out


def load_contract(
    model: type[ContractT], path: str | Path, *, kind: str | None = None, max_version: int = 1
) -> ContractT:
    """Load the YAML file ``path`` (absolute, or relative to ``schemas/``) as ``model``.

    With ``kind``, the file's ``schema`` key must equal it and its ``version`` be an integer in 1..max_version;
    both keys are removed before validation (the model describes the content, not the envelope).
    """
    path = Path(path)
    if not path.is_absolute():
        path = schemas_root() / path
    data = load_yaml(path)
    if kind is not None:
        if data.get("schema") != kind:
            raise SchemaError(path, "schema", f"expected '{kind}', found {data.get('schema')!r}")
        version = data.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= max_version:
            raise SchemaError(path, "version", f"expected an integer in 1..{max_version}, found {version!r}")
        data = {k: v for k, v in data.items() if k not in ("schema", "version")}
    return parse_contract(model, data, path)
