"""Ingest options (defaults in ``schemas/capture/ingest.yaml``), validated with errors that name the bad key."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbdata.errors import SchemaError
from wbdata.schema import load_schema, schemas_root


FLAG_ONLY = "unpickling can only be turned on with the --trust-pickle flag, not from a config file"


@dataclass(frozen=True)
class IngestConfig:
    """How captures are read. See ``schemas/capture/ingest.yaml`` for the meaning of each field."""

    target_fps: float | None = None
    default_fps_unfixed_rate: float = 50.0
    max_gap_s: float = 0.2
    gap_policy: str = "split"
    min_segment_s: float = 1.0
    max_invalid_fraction: float = 0.5
    frozen_after_s: float = 0.25
    pico_handedness: str = "right"
    trust_pickle: bool = False
    smpl_model_dir: str | None = None
    robot_csv_fps: float = 30.0
    max_joint_speed_m_s: float = 25.0
    lead_in_window_s: float = 0.25

    def __post_init__(self) -> None:
        src = "ingest config"
        if self.target_fps is not None and not (isinstance(self.target_fps, (int, float)) and self.target_fps > 0):
            raise SchemaError(src, "target_fps", f"expected a positive number or null, got {self.target_fps!r}")
        for key in (
            "default_fps_unfixed_rate",
            "max_gap_s",
            "frozen_after_s",
            "robot_csv_fps",
            "max_joint_speed_m_s",
            "lead_in_window_s",
        ):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and value > 0):
                raise SchemaError(src, key, f"expected a positive number, got {value!r}")
        if not (isinstance(self.min_segment_s, (int, float)) and self.min_segment_s >= 0):
            raise SchemaError(src, "min_segment_s", f"expected a number >= 0, got {self.min_segment_s!r}")
        if not (isinstance(self.max_invalid_fraction, (int, float)) and 0 <= self.max_invalid_fraction <= 1):
            raise SchemaError(
                src, "max_invalid_fraction", f"expected a number in [0, 1], got {self.max_invalid_fraction!r}"
            )
        if self.gap_policy not in ("split", "reject"):
            raise SchemaError(src, "gap_policy", f"expected 'split' or 'reject', got {self.gap_policy!r}")
        if self.pico_handedness not in ("right", "left"):
            raise SchemaError(src, "pico_handedness", f"expected 'right' or 'left', got {self.pico_handedness!r}")
        if not isinstance(self.trust_pickle, bool):
            raise SchemaError(src, "trust_pickle", "expected true or false")

    @classmethod
    def from_mapping(cls, values: dict[str, Any], source: str = "ingest config") -> "IngestConfig":
        """Build from a mapping; unknown keys are an error that names them."""
        known = {f.name for f in dataclasses.fields(cls)}
        for key in values:
            if key not in known:
                raise SchemaError(source, key, f"unknown key (known: {', '.join(sorted(known))})")
        return cls(**values)

    @classmethod
    def defaults(cls) -> "IngestConfig":
        """The packaged defaults, with ``WBDATA_SMPL_MODELS`` applied when set."""
        data = load_schema("capture/ingest.yaml", "wbdata.ingest_config")
        values = {k: v for k, v in data.items() if k not in ("schema", "version", "limits")}
        if "trust_pickle" in values:
            raise SchemaError(schemas_root() / "capture/ingest.yaml", "trust_pickle", FLAG_ONLY)
        if os.environ.get("WBDATA_SMPL_MODELS") and not values.get("smpl_model_dir"):
            values["smpl_model_dir"] = os.environ["WBDATA_SMPL_MODELS"]
        return cls.from_mapping(values, str(schemas_root() / "capture/ingest.yaml"))

    def with_user_file(self, path: str | Path) -> "IngestConfig":
        """A copy with the keys of a user YAML file (``--config``) applied; unknown keys and ``trust_pickle`` (only
        the ``--trust-pickle`` flag may turn unpickling on) are a SchemaError naming the file and key."""
        from wbdata.schema import load_yaml

        values = load_yaml(path)
        if not isinstance(values, dict):
            raise SchemaError(path, "<top level>", "expected a mapping of ingest options")
        if "trust_pickle" in values:
            raise SchemaError(path, "trust_pickle", FLAG_ONLY)
        return IngestConfig.from_mapping({**self.as_dict(), **values}, str(path))

    def with_overrides(self, **overrides: Any) -> "IngestConfig":
        """A copy with the non-None overrides applied."""
        return dataclasses.replace(self, **{k: v for k, v in overrides.items() if v is not None})

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def smpl_model_path(self) -> Path | None:
        return Path(self.smpl_model_dir) if self.smpl_model_dir else None
