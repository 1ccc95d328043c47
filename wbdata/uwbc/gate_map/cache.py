"""The on-disk cache of gate maps (``<cache_dir>/gate_maps/<key>.npz``) and :func:`default_gate_map`, the one way
commands and pipelines load the map of the packaged parameters."""

from __future__ import annotations

import dataclasses
import os
import warnings
from pathlib import Path

from wbdata.robot.description import RobotDescription, g1

from .build import build_gate_map
from .params import GateParams
from .voxel_map import GateMap, GateMapError, cache_key

CACHE_ENV = "WBDATA_CACHE"
CACHE_SUBDIR = "gate_maps"


def default_cache_dir() -> Path:
    """``$WBDATA_CACHE``, else ``~/.cache/wbdata``."""
    return Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "wbdata")


def cache_path(
    params: GateParams, cache_dir: str | Path | None = None, description: RobotDescription | None = None
) -> Path:
    """Where the map of ``params`` and ``description`` is cached: ``<cache_dir>/gate_maps/<key>.npz``."""
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return root / CACHE_SUBDIR / f"{cache_key(params, description)}.npz"


def load_or_build_gate_map(
    params: GateParams, cache_dir: str | Path | None = None, description: RobotDescription | None = None
) -> GateMap:
    """The cached map of ``params`` and ``description`` (default: the packaged G1); built and cached on a miss.

    A cache file that exists but cannot be used (corrupt, other format) is replaced by a fresh build, with a
    warning naming the file and the reason.

    Args:
        cache_dir: cache root (default :func:`default_cache_dir`); maps go to ``<cache_dir>/gate_maps/``.

    Raises:
        GateMapError: the cache file cannot be written (the message names it).
    """
    description = description or g1()
    path = cache_path(params, cache_dir, description)
    if path.is_file():
        try:
            cached = GateMap.load(path, description)
        except GateMapError as exc:
            warnings.warn(f"rebuilding the gate map: {exc}", stacklevel=2)
        else:
            # The file's params may differ from ``params`` only outside the map section (not part of the key).
            return dataclasses.replace(cached, params=params)
    built = build_gate_map(params, description)
    try:
        built.save(path)
    except OSError as exc:
        raise GateMapError(
            f"{path}: cannot write the gate map cache ({exc}); set ${CACHE_ENV} or pass cache_dir"
        ) from None
    return built


def default_gate_map(cache_dir: str | Path | None = None) -> tuple[GateMap, GateParams]:
    """The gate map of the packaged parameters (``schemas/uwbc/gate.yaml``) and the packaged G1, loaded from the
    cache under ``cache_dir`` (default :func:`default_cache_dir`) or built and cached; with the parameters. The one
    way commands and pipelines load the map."""
    params = GateParams.defaults()
    return load_or_build_gate_map(params, cache_dir), params
