"""The QA recording contract (``schemas/qa/rerun_recording.yaml``, ``wbdata.qa_recording`` version 1).

:func:`load_qa_config` validates the file and returns a frozen :class:`QaConfig`: the timeline names, the 3D style
(RGBA colours, radii in m) and the time-series panels of the blueprint. Panel series are entity paths of
:mod:`wbdata.qa.entities`: ``uwbc/<field>`` must name a shared field of the UWBC slot table, anything else one of
:data:`wbdata.qa.entities.SERIES_ROOTS`. Every error is a :class:`~wbdata.errors.SchemaError` naming the file and
the bad key.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

from pydantic import AfterValidator, Field, PositiveFloat

from wbdata.errors import SchemaError
from wbdata.qa.entities import SERIES_ROOTS, UWBC
from wbdata.schema import Contract, load_yaml, parse_contract, schemas_root

CONFIG_KIND = "wbdata.qa_recording"
CONFIG_VERSION = 1
DEFAULT_CONFIG = "qa/rerun_recording.yaml"

Name = Annotated[str, Field(pattern=r"\S")]


def _rgba(value: list[int]) -> tuple[int, int, int, int]:
    if any(not 0 <= v <= 255 for v in value):
        raise ValueError("expected [r, g, b, a] integers in 0..255")
    return tuple(value)  # type: ignore[return-value]


#: An RGBA colour, 0-255 per channel.
Rgba = Annotated[list[int], Field(min_length=4, max_length=4), AfterValidator(_rgba)]


class Style(Contract):
    """Colours (RGBA, 0-255) and radii (m, > 0) of the 3D entities; attribute names are the YAML keys."""

    robot_link_rgba: Rgba
    robot_bone_rgba: Rgba
    human_joint_rgba: Rgba
    human_bone_rgba: Rgba
    hand_joint_rgba: Rgba
    hand_bone_rgba: Rgba
    target_rgba: Rgba
    error_rgba: Rgba
    robot_link_radius_m: PositiveFloat
    robot_bone_radius_m: PositiveFloat
    human_joint_radius_m: PositiveFloat
    human_bone_radius_m: PositiveFloat
    hand_joint_radius_m: PositiveFloat
    hand_bone_radius_m: PositiveFloat
    target_radius_m: PositiveFloat
    error_radius_m: PositiveFloat


class Panel(Contract):
    """One time-series view: its title and the entity paths it shows (each with its sub-entities)."""

    name: Name
    series: Annotated[list[Name], Field(min_length=1), AfterValidator(tuple)]


class QaConfigFile(Contract):
    """The file without its ``schema``/``version`` envelope."""

    timeline: Name
    frame_timeline: Name
    style: Style
    panels: list[Panel]
    tabs: list[Panel]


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


def _check_series(source: Path, path: str, key: str, uwbc_fields: tuple[str, ...]) -> None:
    if path in SERIES_ROOTS:
        return
    if path.startswith(f"{UWBC}/") and path.count("/") == 1:
        if path.split("/", 1)[1] not in uwbc_fields:
            raise SchemaError(source, key, f"'{path}' names no shared UWBC field (fields: {', '.join(uwbc_fields)})")
        return
    raise SchemaError(
        source, key, f"unknown series '{path}' (expected uwbc/<field> or one of {', '.join(SERIES_ROOTS)})"
    )


def parse_qa_config(data: Any, source: str | Path, uwbc_fields: tuple[str, ...]) -> QaConfig:
    """Validate a parsed QA recording contract (with its ``schema``/``version`` envelope).

    Args:
        uwbc_fields: the shared field names of the UWBC slot table (``uwbc/<field>`` series must name one).

    Raises:
        SchemaError: naming ``source`` and the bad key.
    """
    source = Path(source)
    if not isinstance(data, dict):
        raise SchemaError(source, "<root>", "expected a mapping")
    if data.get("schema") != CONFIG_KIND:
        raise SchemaError(source, "schema", f"expected '{CONFIG_KIND}', found {data.get('schema')!r}")
    if data.get("version") != CONFIG_VERSION:
        raise SchemaError(source, "version", f"expected {CONFIG_VERSION}, found {data.get('version')!r}")
    file = parse_contract(QaConfigFile, {k: v for k, v in data.items() if k not in ("schema", "version")}, source)
    if file.timeline == file.frame_timeline:
        raise SchemaError(source, "frame_timeline", f"must differ from timeline ('{file.timeline}')")
    for key in ("panels", "tabs"):
        for i, panel in enumerate(getattr(file, key)):
            for j, series in enumerate(panel.series):
                _check_series(source, series, f"{key}[{i}].series[{j}]", uwbc_fields)
    return QaConfig(file.timeline, file.frame_timeline, file.style, tuple(file.panels), tuple(file.tabs), str(source))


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
