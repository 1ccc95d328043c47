"""The QA recording contract (``schemas/qa/rerun_recording.yaml``, ``wbdata.qa_recording`` version 1).

:func:`load_qa_config` validates the file and returns a frozen :class:`QaConfig`: the timeline names, the 3D style
(RGBA colours, radii in m) and the time-series panels of the blueprint. Panel series are entity paths of
:mod:`wbdata.qa.entities`: ``uwbc/<field>`` must name a shared field of the UWBC slot table, anything else one of
:data:`wbdata.qa.entities.SERIES_ROOTS`. Every error is a :class:`~wbdata.errors.SchemaError` naming the file and
the bad key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from wbdata.errors import SchemaError
from wbdata.qa.entities import SERIES_ROOTS, UWBC
from wbdata.schema import load_yaml, schemas_root

CONFIG_KIND = "wbdata.qa_recording"
CONFIG_VERSION = 1
DEFAULT_CONFIG = "qa/rerun_recording.yaml"

#: The style keys, by kind (every one is required).
COLOR_KEYS = (
    "robot_link_rgba",
    "robot_bone_rgba",
    "human_joint_rgba",
    "human_bone_rgba",
    "hand_joint_rgba",
    "hand_bone_rgba",
    "target_rgba",
    "error_rgba",
)
RADIUS_KEYS = (
    "robot_link_radius_m",
    "robot_bone_radius_m",
    "human_joint_radius_m",
    "human_bone_radius_m",
    "hand_joint_radius_m",
    "hand_bone_radius_m",
    "target_radius_m",
    "error_radius_m",
)


@dataclass(frozen=True)
class Style:
    """Colours (RGBA, 0-255) and radii (m) of the 3D entities; attribute names are the YAML keys."""

    robot_link_rgba: tuple[int, int, int, int]
    robot_bone_rgba: tuple[int, int, int, int]
    human_joint_rgba: tuple[int, int, int, int]
    human_bone_rgba: tuple[int, int, int, int]
    hand_joint_rgba: tuple[int, int, int, int]
    hand_bone_rgba: tuple[int, int, int, int]
    target_rgba: tuple[int, int, int, int]
    error_rgba: tuple[int, int, int, int]
    robot_link_radius_m: float
    robot_bone_radius_m: float
    human_joint_radius_m: float
    human_bone_radius_m: float
    hand_joint_radius_m: float
    hand_bone_radius_m: float
    target_radius_m: float
    error_radius_m: float


@dataclass(frozen=True)
class Panel:
    """One time-series view: its title and the entity paths it shows (each with its sub-entities)."""

    name: str
    series: tuple[str, ...]


@dataclass(frozen=True)
class QaConfig:
    """The validated QA recording contract.

    Attributes:
        timeline: name of the duration timeline (s).
        frame_timeline: name of the frame-index timeline.
        style: 3D colours and radii.
        panels: time-series views stacked beside the 3D view, top to bottom.
        tabs: time-series views in tabs under them.
        path: the file it was loaded from.
    """

    timeline: str
    frame_timeline: str
    style: Style
    panels: tuple[Panel, ...]
    tabs: tuple[Panel, ...]
    path: str


def _fail(source: Path, key: str, reason: str) -> SchemaError:
    return SchemaError(source, key, reason)


def _text(source: Path, value: Any, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(source, key, f"expected a non-empty string, found {value!r}")
    return value


def _rgba(source: Path, value: Any, key: str) -> tuple[int, int, int, int]:
    if (
        not isinstance(value, list)
        or len(value) != 4
        or any(isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255 for v in value)
    ):
        raise _fail(source, key, f"expected [r, g, b, a] integers in 0..255, found {value!r}")
    return tuple(value)  # type: ignore[return-value]


def _radius(source: Path, value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise _fail(source, key, f"expected a positive number of metres, found {value!r}")
    return float(value)


def _series(source: Path, value: Any, key: str, uwbc_fields: tuple[str, ...]) -> str:
    path = _text(source, value, key)
    if path in SERIES_ROOTS:
        return path
    if path.startswith(f"{UWBC}/") and path.count("/") == 1:
        if path.split("/", 1)[1] not in uwbc_fields:
            raise _fail(source, key, f"'{path}' names no shared UWBC field (fields: {', '.join(uwbc_fields)})")
        return path
    raise _fail(source, key, f"unknown series '{path}' (expected uwbc/<field> or one of {', '.join(SERIES_ROOTS)})")


def _panels(source: Path, value: Any, key: str, uwbc_fields: tuple[str, ...]) -> tuple[Panel, ...]:
    if not isinstance(value, list):
        raise _fail(source, key, f"expected a list of panels, found {type(value).__name__}")
    panels = []
    for i, entry in enumerate(value):
        where = f"{key}[{i}]"
        if not isinstance(entry, dict):
            raise _fail(source, where, f"expected a mapping with name and series, found {type(entry).__name__}")
        unknown = sorted(set(entry) - {"name", "series"})
        if unknown:
            raise _fail(source, f"{where}.{unknown[0]}", "unknown key")
        for required in ("name", "series"):
            if required not in entry:
                raise _fail(source, f"{where}.{required}", "missing")
        series = entry["series"]
        if not isinstance(series, list) or not series:
            raise _fail(source, f"{where}.series", f"expected a non-empty list of entity paths, found {series!r}")
        panels.append(
            Panel(
                _text(source, entry["name"], f"{where}.name"),
                tuple(_series(source, s, f"{where}.series[{j}]", uwbc_fields) for j, s in enumerate(series)),
            )
        )
    return tuple(panels)


def parse_qa_config(data: Any, source: str | Path, uwbc_fields: tuple[str, ...]) -> QaConfig:
    """Validate a parsed QA recording contract.

    Args:
        uwbc_fields: the shared field names of the UWBC slot table (``uwbc/<field>`` series must name one).

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    source = Path(source)
    if not isinstance(data, dict):
        raise _fail(source, "<root>", "expected a mapping")
    if data.get("schema") != CONFIG_KIND:
        raise _fail(source, "schema", f"expected '{CONFIG_KIND}', found {data.get('schema')!r}")
    if data.get("version") != CONFIG_VERSION:
        raise _fail(source, "version", f"expected {CONFIG_VERSION}, found {data.get('version')!r}")
    known = {"schema", "version", "timeline", "frame_timeline", "style", "panels", "tabs"}
    for key in sorted(known - set(data)):
        raise _fail(source, key, "missing")
    for key in sorted(set(data) - known):
        raise _fail(source, str(key), "unknown key")
    style_data = data["style"]
    if not isinstance(style_data, dict):
        raise _fail(source, "style", f"expected a mapping, found {type(style_data).__name__}")
    for key in sorted(set(COLOR_KEYS + RADIUS_KEYS) - set(style_data)):
        raise _fail(source, f"style.{key}", "missing")
    for key in sorted(set(style_data) - set(COLOR_KEYS + RADIUS_KEYS)):
        raise _fail(source, f"style.{key}", "unknown key")
    style = Style(
        **{k: _rgba(source, style_data[k], f"style.{k}") for k in COLOR_KEYS},
        **{k: _radius(source, style_data[k], f"style.{k}") for k in RADIUS_KEYS},
    )
    timeline = _text(source, data["timeline"], "timeline")
    frame_timeline = _text(source, data["frame_timeline"], "frame_timeline")
    if timeline == frame_timeline:
        raise _fail(source, "frame_timeline", f"must differ from timeline ('{timeline}')")
    return QaConfig(
        timeline=timeline,
        frame_timeline=frame_timeline,
        style=style,
        panels=_panels(source, data["panels"], "panels", uwbc_fields),
        tabs=_panels(source, data["tabs"], "tabs", uwbc_fields),
        path=str(source),
    )


def load_qa_config(path: str | Path | None = None) -> QaConfig:
    """Load and validate a QA recording contract (None: the packaged ``schemas/qa/rerun_recording.yaml``, cached)."""
    if path is None:
        return default_qa_config()
    return _load(Path(path))


@lru_cache(maxsize=1)
def default_qa_config() -> QaConfig:
    """The packaged QA recording contract (cached; immutable)."""
    return _load(schemas_root() / DEFAULT_CONFIG)


def _load(path: Path) -> QaConfig:
    from wbdata.uwbc.spec import default_spec

    return parse_qa_config(load_yaml(path), path, tuple(f.name for f in default_spec().fields))
