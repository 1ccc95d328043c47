"""Parameters of the coordination gate and its map (``schemas/uwbc/gate.yaml``, kind ``wbdata.uwbc_gate``): the
file contract (sections ``map``, ``gate``, ``build``) and the flat, validated :class:`GateParams`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, get_args

from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_contract, parse_contract, schemas_root

SCHEMA_FILE = "uwbc/gate.yaml"
SCHEMA_KIND = "wbdata.uwbc_gate"
#: 2: map keys orientation_bins, orientation_axis, samples_per_voxel, probe_directions replace direction_set and
#: num_directions.
SCHEMA_VERSION = 2
OrientationAxis = Literal["x", "y", "z"]
#: Axes of the end-effector frame that pose-aware voxels may bin (x of <arm>_wrist_yaw_link points along the hand).
ORIENTATION_AXES: tuple[str, ...] = get_args(OrientationAxis)


class MapSection(Contract):
    """The ``map`` section: what the map depends on (its cache key)."""

    voxel_size_m: PositiveFloat
    orientation_bins: PositiveInt
    orientation_axis: OrientationAxis
    num_samples: PositiveInt
    samples_per_voxel: PositiveInt
    probe_directions: int = Field(ge=3)
    damping_lambda_m_s: PositiveFloat
    seed: NonNegativeInt


class GateSection(Contract):
    epsilon_m_s: PositiveFloat
    min_speed_m_s: NonNegativeFloat
    hold_frames: NonNegativeInt


class BuildSection(Contract):
    batch_samples: PositiveInt


class GateParamsFile(Contract):
    """``schemas/uwbc/gate.yaml`` without its ``schema``/``version`` envelope."""

    map: MapSection
    gate: GateSection
    build: BuildSection


#: Section of schemas/uwbc/gate.yaml -> its keys (= GateParams fields). The "map" section forms the cache key.
SECTIONS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {name: tuple(info.annotation.model_fields) for name, info in GateParamsFile.model_fields.items()}  # type: ignore[union-attr]
)


@dataclass(frozen=True)
class GateParams:
    """Parameters of the gate and its map; meaning and units of each field in ``schemas/uwbc/gate.yaml``.

    Construct with :meth:`defaults` (the packaged file), :meth:`from_mapping` (a file's mapping) or
    :meth:`with_overrides`; every construction is validated by :class:`GateParamsFile`
    (:class:`~wbdata.errors.SchemaError` naming ``section.key``).
    """

    voxel_size_m: float
    orientation_bins: int
    orientation_axis: str
    num_samples: int
    samples_per_voxel: int
    probe_directions: int
    damping_lambda_m_s: float
    seed: int
    epsilon_m_s: float
    min_speed_m_s: float
    hold_frames: int
    batch_samples: int
    source: str = dataclasses.field(default="gate params", compare=False, repr=False)

    def __post_init__(self) -> None:
        checked = parse_contract(GateParamsFile, self.as_dict(), self.source)
        for section in SECTIONS:
            for key, value in getattr(checked, section).model_dump().items():
                object.__setattr__(self, key, value)  # ints given for floats become floats

    @property
    def pose_aware(self) -> bool:
        """True when voxels bin the end-effector orientation too (``orientation_bins > 1``)."""
        return self.orientation_bins > 1

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "gate params") -> GateParams:
        """From a mapping laid out like ``schemas/uwbc/gate.yaml`` (sections map / gate / build; ``schema`` and
        ``version`` keys are ignored here). Missing or unknown keys raise SchemaError naming them."""
        if isinstance(data, Mapping):
            data = {k: v for k, v in data.items() if k not in ("schema", "version")}
        return cls._of(parse_contract(GateParamsFile, data, source), str(source))

    @classmethod
    def defaults(cls) -> GateParams:
        """The packaged defaults, ``schemas/uwbc/gate.yaml``."""
        file = load_contract(GateParamsFile, SCHEMA_FILE, kind=SCHEMA_KIND, max_version=SCHEMA_VERSION)
        return cls._of(file, str(schemas_root() / SCHEMA_FILE))

    @classmethod
    def _of(cls, file: GateParamsFile, source: str) -> GateParams:
        values = {k: v for section in SECTIONS for k, v in getattr(file, section).model_dump().items()}
        return cls(**values, source=source)

    def with_overrides(self, **overrides: Any) -> GateParams:
        """A validated copy with the non-None overrides (field names, e.g. ``voxel_size_m=0.04``) applied."""
        known = {f.name for f in dataclasses.fields(self)} - {"source"}
        for key in overrides:
            if key not in known:
                raise SchemaError(self.source, key, f"unknown parameter (known: {', '.join(sorted(known))})")
        changes = {k: v for k, v in overrides.items() if v is not None}
        if not changes:
            return self
        source = self.source if self.source.endswith(" + overrides") else f"{self.source} + overrides"
        return dataclasses.replace(self, **changes, source=source)

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """The parameters in the schema's layout ``{section: {key: value}}`` (JSON-able)."""
        return {section: {key: getattr(self, key) for key in keys} for section, keys in SECTIONS.items()}

    def map_fields(self) -> dict[str, Any]:
        """The ``map`` section: the parameters the map depends on (part of its cache key)."""
        return self.as_dict()["map"]
