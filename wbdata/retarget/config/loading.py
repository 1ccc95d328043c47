"""Finding retarget configs: the packaged ones in ``schemas/retarget/`` by name, a file by path, or the one that
applies to a capture source (its ``applies_to``)."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

from wbdata.errors import SchemaError
from wbdata.schema import load_yaml, schemas_root

from .content import CONFIG_KIND, RetargetConfig
from .contract import parse_config

CONFIG_DIR = "retarget"


def config_dir() -> Path:
    """Directory of the packaged retarget configs (``schemas/retarget/``)."""
    return schemas_root() / CONFIG_DIR


def packaged_config_names() -> tuple[str, ...]:
    """Names (file stems) of the packaged files of kind ``wbdata.retarget_config``, sorted.

    Other contracts in the same directory (the artifact-step parameters) are skipped by their ``schema`` kind.
    """
    names = []
    for path in sorted(config_dir().glob("*.yaml")):
        stat = path.stat()
        if _schema_kind(str(path), stat.st_mtime_ns, stat.st_size) == CONFIG_KIND:
            names.append(path.stem)
    return tuple(names)


@cache
def _schema_kind(path: str, mtime_ns: int, size: int) -> object:
    """The ``schema`` key of a YAML file (cached while the file is unchanged: choosing a config per clip read every
    packaged file several times, ~0.12 s)."""
    return load_yaml(path).get("schema")


@cache
def _load_cached(path: str, mtime_ns: int, size: int) -> RetargetConfig:
    return parse_config(load_yaml(path), path)


def load_config(name_or_path: str | Path) -> RetargetConfig:
    """A packaged config by name (``"smpl24_pico"``) or a config file by path.

    A string that names an existing file, or ends in ``.yaml``/``.yml``, or contains a path separator is a path.

    Raises:
        SchemaError: unknown name (listing the packaged ones), missing file, or an invalid config.
    """
    text = str(name_or_path)
    as_path = Path(text).expanduser()
    if isinstance(name_or_path, Path) or as_path.is_file() or as_path.suffix in (".yaml", ".yml") or "/" in text:
        path = as_path.resolve()
        if not path.is_file():
            raise SchemaError(path, "<file>", "file not found")
    else:
        path = config_dir() / f"{text}.yaml"
        if not path.is_file() or text not in packaged_config_names():
            raise SchemaError(
                f"<config {text}>",
                "name",
                f"no packaged retarget config '{text}' (known: {', '.join(packaged_config_names())})",
            )
    stat = path.stat()
    config = _load_cached(str(path), stat.st_mtime_ns, stat.st_size)
    if config.name != path.stem and path.parent == config_dir():
        raise SchemaError(path, "name", f"expected '{path.stem}' (the file stem), found '{config.name}'")
    return config


def config_for_source(source: Mapping[str, Any]) -> RetargetConfig:
    """The packaged config whose ``applies_to`` matches a HumanMotion ``source`` (format, and skeleton if given).

    An entry naming the skeleton beats one naming only the format.

    Raises:
        SchemaError: no config or two equally specific configs match (naming them), or the source has no format.
    """
    fmt = source.get("format")
    skeleton = source.get("skeleton")
    if not isinstance(fmt, str):
        raise SchemaError(
            "<human motion source>", "format", "missing: cannot choose a retarget config (pass one explicitly)"
        )
    matches: dict[int, list[str]] = {}
    for name in packaged_config_names():
        config = load_config(name)
        for entry_format, entry_skeleton in config.applies_to:
            if entry_format != fmt:
                continue
            if entry_skeleton is None:
                matches.setdefault(1, []).append(name)
            elif entry_skeleton == skeleton:
                matches.setdefault(2, []).append(name)
    if not matches:
        what = f"format '{fmt}'" + (f", skeleton '{skeleton}'" if skeleton else "")
        raise SchemaError(
            config_dir(),
            "applies_to",
            f"no packaged retarget config applies to {what} "
            f"(configs: {', '.join(packaged_config_names())}); pass one explicitly",
        )
    best = matches[max(matches)]
    if len(set(best)) > 1:
        raise SchemaError(
            config_dir(),
            "applies_to",
            f"configs {', '.join(sorted(set(best)))} all apply to format '{fmt}'"
            + (f", skeleton '{skeleton}'" if skeleton else ""),
        )
    return load_config(best[0])


def resolve_config(config: RetargetConfig | str | Path | None, source: Mapping[str, Any]) -> RetargetConfig:
    """``config`` as a RetargetConfig: as is, loaded by name/path, or (None) chosen by ``source``."""
    if isinstance(config, RetargetConfig):
        return config
    if config is None:
        return config_for_source(source)
    return load_config(config)
