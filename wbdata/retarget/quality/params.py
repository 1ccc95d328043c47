"""The quality thresholds and measurement parameters (``schemas/retarget/quality.yaml``): the packaged values, or
them with a caller's overrides."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType
from typing import Any

from pydantic import NonNegativeFloat, PositiveInt

from wbdata.errors import SchemaError
from wbdata.retarget.artifact_params import (
    OVERRIDE_SOURCE,
    packaged_section,
    params_from_mapping,
)
from wbdata.schema import Contract, schemas_root

from .report import metric_names

QUALITY_FILE = "retarget/quality.yaml"
QUALITY_KIND = "wbdata.retarget_quality"


class MeasureParams(Contract):
    """See ``schemas/retarget/quality.yaml`` (section ``measure``)."""

    joint_limit_epsilon_rad: NonNegativeFloat
    self_penetration_depth_m: NonNegativeFloat
    self_collision_stride: PositiveInt


class Threshold(Contract):
    """A metric above ``suspect`` makes the clip suspect, above ``reject`` rejects it."""

    suspect: NonNegativeFloat
    reject: NonNegativeFloat

    def check(self) -> list[tuple[str, str]]:
        if self.reject < self.suspect:
            return [("reject", f"expected >= suspect ({self.suspect}), found {self.reject}")]
        return []


@dataclass(frozen=True)
class QualityParams:
    measure: MeasureParams
    thresholds: Mapping[str, Threshold]


def _thresholds(values: Any, source: str) -> dict[str, Threshold]:
    if not isinstance(values, Mapping):
        raise SchemaError(source, "thresholds", f"expected a mapping, found {type(values).__name__}")
    known = metric_names()
    out = {}
    for name, entry in values.items():
        if name not in known:
            raise SchemaError(source, f"thresholds.{name}", f"unknown metric (known: {', '.join(known)})")
        out[name] = params_from_mapping(Threshold, entry, source, f"thresholds.{name}")
    return out


@cache
def _packaged_quality_params() -> QualityParams:
    source = str(schemas_root() / QUALITY_FILE)
    measure = params_from_mapping(
        MeasureParams, packaged_section(QUALITY_FILE, QUALITY_KIND, "measure"), source, "measure"
    )
    thresholds = _thresholds(packaged_section(QUALITY_FILE, QUALITY_KIND, "thresholds"), source)
    return QualityParams(measure, MappingProxyType(thresholds))


def quality_params(params: QualityParams | Mapping[str, Any] | None = None) -> QualityParams:
    """Packaged parameters; or them with ``{"measure": {...}, "thresholds": {...}}`` overrides (partial: a given
    threshold entry replaces that metric's entry; ``None`` as an entry removes it); or an instance as is.

    Raises:
        SchemaError: naming the file (``<params>`` for overrides) and the bad key.
    """
    if isinstance(params, QualityParams):
        return params
    base = _packaged_quality_params()
    if params is None:
        return base
    if not isinstance(params, Mapping):
        raise SchemaError(
            OVERRIDE_SOURCE, "<root>", f"expected None, a mapping or QualityParams, found {type(params).__name__}"
        )
    unknown = sorted(set(params) - {"measure", "thresholds"})
    if unknown:
        raise SchemaError(OVERRIDE_SOURCE, unknown[0], "unknown key (known: measure, thresholds)")
    measure = params_from_mapping(
        MeasureParams, base.measure.model_dump() | dict(params.get("measure", {})), OVERRIDE_SOURCE, "measure"
    )
    merged = {k: v.model_dump() for k, v in base.thresholds.items()}
    overrides = params.get("thresholds", {})
    if not isinstance(overrides, Mapping):
        raise SchemaError(OVERRIDE_SOURCE, "thresholds", f"expected a mapping, found {type(overrides).__name__}")
    for name, entry in overrides.items():
        if entry is None:
            merged.pop(name, None)
        else:
            merged[name] = entry
    return QualityParams(measure, _thresholds(merged, OVERRIDE_SOURCE))
