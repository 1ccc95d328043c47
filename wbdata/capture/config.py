"""The ingest contract, ``schemas/capture/ingest.yaml``: the ingest options (:class:`IngestConfig`) and the input
size guards (:class:`InputLimits`, its ``limits:`` section).

Both are :class:`~wbdata.schema.Contract` models: the values (defaults included) live only in the YAML; a user
``--config`` file is overlaid on the packaged options, and every error names the file and the dotted key.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import pydantic
from pydantic import NonNegativeFloat, PositiveFloat, PositiveInt

from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_contract, load_yaml, parse_contract, schemas_root

INGEST_SCHEMA = "capture/ingest.yaml"
INGEST_KIND = "wbdata.ingest_config"
FLAG_ONLY = "unpickling can only be turned on with the --trust-pickle flag, not from a config file"


class InputLimits(Contract):
    """``limits:`` of ``schemas/capture/ingest.yaml`` (counts, bytes, Hz, m, deg; see the file for each field)."""

    max_lines: PositiveInt
    max_joints: PositiveInt
    max_hierarchy_depth: PositiveInt
    max_declared_array_bytes: PositiveInt
    max_npz_expansion_ratio: PositiveFloat
    npz_ratio_floor_bytes: PositiveInt
    min_fps: PositiveFloat
    max_fps: PositiveFloat
    max_frames: PositiveInt
    max_abs_position_m: PositiveFloat
    max_abs_angle_deg: PositiveFloat

    @pydantic.model_validator(mode="after")
    def _fps_range(self) -> InputLimits:
        if not self.min_fps < self.max_fps:
            raise ValueError("min_fps must be below max_fps")
        return self


class IngestOptions(Contract):
    """The keys of ``schemas/capture/ingest.yaml`` and of a user ``--config`` file (see the YAML for each)."""

    target_fps: PositiveFloat | None
    default_fps_unfixed_rate: PositiveFloat
    max_gap_s: PositiveFloat
    gap_policy: Literal["split", "reject"]
    min_segment_s: NonNegativeFloat
    max_invalid_fraction: float = pydantic.Field(ge=0.0, le=1.0)
    frozen_after_s: PositiveFloat
    pico_handedness: Literal["right", "left"]
    smpl_model_dir: str | None
    robot_csv_fps: PositiveFloat
    max_joint_speed_m_s: PositiveFloat
    lead_in_window_s: PositiveFloat


class IngestConfig(IngestOptions):
    """How captures are read: the ingest options plus ``trust_pickle``, which only the ``--trust-pickle`` flag sets
    (never a file). Build it with :meth:`defaults`, then :meth:`with_user_file` / :meth:`with_overrides`."""

    trust_pickle: bool

    @classmethod
    def from_mapping(cls, values: dict[str, Any], source: str | Path = "ingest config") -> IngestConfig:
        """Validate a complete mapping (e.g. the ``as_dict()`` a stage config stored); SchemaError names the key."""
        return parse_contract(cls, values, source)

    @classmethod
    def defaults(cls) -> IngestConfig:
        """The packaged options, with ``WBDATA_SMPL_MODELS`` applied when set and the file names no directory."""
        values = _packaged_file().model_dump(exclude={"limits"})
        if os.environ.get("WBDATA_SMPL_MODELS") and not values.get("smpl_model_dir"):
            values["smpl_model_dir"] = os.environ["WBDATA_SMPL_MODELS"]
        return cls.from_mapping({**values, "trust_pickle": False}, schemas_root() / INGEST_SCHEMA)

    def with_user_file(self, path: str | Path) -> IngestConfig:
        """A copy with the keys of a user YAML file (``--config``) applied; unknown keys and ``trust_pickle`` (only
        the ``--trust-pickle`` flag may turn unpickling on) are a SchemaError naming the file and key."""
        values = load_yaml(path)
        if "trust_pickle" in values:
            raise SchemaError(path, "trust_pickle", FLAG_ONLY)
        return self.from_mapping({**self.as_dict(), **values}, path)

    def with_overrides(self, **overrides: Any) -> IngestConfig:
        """A copy with the non-None overrides applied (validated)."""
        return self.from_mapping({**self.as_dict(), **{k: v for k, v in overrides.items() if v is not None}})

    def as_dict(self) -> dict[str, Any]:
        return self.model_dump()

    @property
    def smpl_model_path(self) -> Path | None:
        return Path(self.smpl_model_dir) if self.smpl_model_dir else None


class _IngestFile(IngestOptions):
    """The whole packaged file: the options and the ``limits:`` section."""

    limits: InputLimits


@lru_cache(maxsize=1)
def _packaged_file() -> _IngestFile:
    return load_contract(_IngestFile, INGEST_SCHEMA, kind=INGEST_KIND)


def input_limits() -> InputLimits:
    """The packaged input size guards (``limits:`` of ``schemas/capture/ingest.yaml``), validated with the file."""
    return _packaged_file().limits
