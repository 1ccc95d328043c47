"""The dataset's feature spec (``schemas/dataset/lerobot_g1.yaml``) and the columns it makes of an episode.

:func:`load_feature_spec` validates the YAML into a :class:`FeatureSpec` (errors name the file and the key).
:func:`resolve_schema` fixes the concrete dataset schema from the first episode (widths, names, which optional
parts exist, fps, robot type): a :class:`DatasetSchema`. :meth:`DatasetSchema.columns` turns every episode into its
per-frame columns and refuses an episode that does not fit the schema (naming the episode and feature).

Sources (``SOURCES``) are the named per-frame arrays a feature is built from; naming rules (``NAME_RULES``) give the
component names. The YAML picks and orders them, so a new column is a YAML edit as long as its source exists.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.video import ResolvedVideo, VideoDef, parse_video_defs, probe_video
from wbdata.errors import SchemaError, WbdataError
from wbdata.schema import load_yaml, schemas_root
from wbdata.skeleton import g1_joint_names

SPEC_KIND = "wbdata.dataset_features"
SPEC_VERSION = 2
DEFAULT_SPEC = "dataset/lerobot_g1.yaml"
#: Roles of a feature = the first word of its key. LeRobot takes keys starting with observation/action as policy
#: inputs/targets, so everything else must use another prefix.
ROLES = ("observation", "action", "label", "reference")
DTYPES = ("float32", "bool")
SUPPORTED_CODEBASE = "v3.0"
#: LeRobot's per-frame columns, written by the writer for every dataset (lerobot DEFAULT_FEATURES).
DEFAULT_FEATURES: dict[str, dict[str, Any]] = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}


def _column(arr: np.ndarray | None) -> np.ndarray | None:
    if arr is None:
        return None
    arr = np.asarray(arr)
    return arr.reshape(len(arr), -1)


def _first(pair: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray | None:
    return None if pair is None else pair[0]


def _second(pair: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray | None:
    return None if pair is None else pair[1]


#: Source name -> the (T, k) array of an episode, or None when the episode has no such data.
SOURCES: Mapping[str, Callable[[EpisodeInput], np.ndarray | None]] = {
    "robot.joint_pos_rad": lambda ep: ep.motion.joint_pos_rad,
    "robot.hand_joint_pos": lambda ep: ep.motion.hand_joint_pos,
    "robot.root_pos_world_m": lambda ep: ep.motion.root_pos_world_m,
    "robot.root_quat_world_wxyz": lambda ep: ep.motion.root_quat_world_wxyz,
    "robot.frame_valid": lambda ep: ep.motion.frame_valid,
    "robot.joint_vel_rad_s": lambda ep: ep.observation.joint_vel_rad_s,
    "robot.imu_gravity_pelvis": lambda ep: ep.observation.gravity_pelvis,
    "robot.imu_ang_vel_pelvis_rad_s": lambda ep: ep.observation.ang_vel_pelvis_rad_s,
    "robot.odometry_heading_sin_cos_episode": lambda ep: ep.observation.heading_sin_cos_episode,
    "robot.odometry_pelvis_xy_episode_m": lambda ep: ep.observation.pelvis_xy_episode_m,
    "robot.velocity_valid": lambda ep: ep.observation.velocity_valid,
    "labels.uwbc": lambda ep: ep.labels.uwbc,
    "labels.profile_residuals": lambda ep: _first(ep.labels.profile_residuals),
    "labels.profile_residuals_valid": lambda ep: _second(ep.labels.profile_residuals),
    "labels.uwbc_valid": lambda ep: ep.labels.uwbc_valid,
    "labels.manipulation": lambda ep: ep.labels.manipulation,
    "labels.manipulation_valid": lambda ep: ep.labels.manipulation_valid,
    "labels.gate": lambda ep: ep.labels.gate,
    "labels.gate_valid": lambda ep: ep.labels.gate_valid,
    "labels.gate_g_arm": lambda ep: ep.labels.gate_parts.get("g_arm"),
    "labels.gate_c_arm": lambda ep: ep.labels.gate_parts.get("c_arm"),
    "labels.gate_c_ref_arm": lambda ep: ep.labels.gate_parts.get("c_ref_arm"),
}


_LABEL = ("label",)
#: Roles each source may fill. Only what the robot observes of itself at run time (joints, pelvis IMU, odometry in
#: the episode frame) is an observation and only the UWBC command and manipulation stream are actions (what LeRobot
#: feeds a policy); validity, gate, per-profile residuals and the world pose are labels or references, so they can
#: never be keyed observation.* / action.*.
SOURCE_ROLES: Mapping[str, tuple[str, ...]] = {
    "robot.joint_pos_rad": ("observation", "reference"),
    "robot.hand_joint_pos": ("observation", "reference"),
    "robot.root_pos_world_m": ("reference",),
    "robot.root_quat_world_wxyz": ("reference",),
    "robot.frame_valid": _LABEL,
    "robot.joint_vel_rad_s": ("observation", "reference"),
    "robot.imu_gravity_pelvis": ("observation",),
    "robot.imu_ang_vel_pelvis_rad_s": ("observation",),
    "robot.odometry_heading_sin_cos_episode": ("observation",),
    "robot.odometry_pelvis_xy_episode_m": ("observation",),
    "robot.velocity_valid": _LABEL,
    "labels.profile_residuals": _LABEL,
    "labels.profile_residuals_valid": _LABEL,
    "labels.uwbc": ("action", "label"),
    "labels.uwbc_valid": _LABEL,
    "labels.manipulation": ("action", "label"),
    "labels.manipulation_valid": _LABEL,
    "labels.gate": _LABEL,
    "labels.gate_valid": _LABEL,
    "labels.gate_g_arm": _LABEL,
    "labels.gate_c_arm": _LABEL,
    "labels.gate_c_ref_arm": _LABEL,
}


@dataclass(frozen=True)
class PartDef:
    """One component block of a feature: a source and how its components are named."""

    source: str
    names: str | tuple[str, ...]
    optional: bool = False


@dataclass(frozen=True)
class FeatureDef:
    """One feature of the spec (see the YAML's header for the keys)."""

    key: str
    role: str
    dtype: str
    parts: tuple[PartDef, ...]
    optional: bool
    scalar: bool
    fill_nonfinite: float | None
    valid: str | None
    unit: str
    frame: str
    meaning: str


@dataclass(frozen=True)
class FeatureSpec:
    """The validated feature spec.

    Attributes:
        name: spec name (``lerobot_g1``).
        codebase_version: LeRobot format (``v3.0``).
        robot_type_default: info.json robot_type without a hand.
        chunks_size, data_files_size_in_mb, video_files_size_in_mb: LeRobot layout.
        max_episodes_per_file: episodes per data / episodes-parquet file before the next file starts.
        default_task: task string of episodes without an instruction.
        quantiles: the per-episode quantiles of the stats (fractions).
        joint_sdk_names: (29,) lerobot G1_29_JointIndex names, Unitree SDK order.
        features: the feature definitions, in column order.
        modality: the ``modality`` mapping of the YAML (meta/modality.json).
        path: the file it was loaded from.
        content_hash: sha256 of the parsed content (recorded in meta/lineage.json).
        videos: the camera video features (``videos``; wbdata/dataset/video.py), empty without.
    """

    name: str
    codebase_version: str
    robot_type_default: str
    chunks_size: int
    data_files_size_in_mb: int
    video_files_size_in_mb: int
    max_episodes_per_file: int
    default_task: str
    quantiles: tuple[float, ...]
    joint_sdk_names: tuple[str, ...]
    features: tuple[FeatureDef, ...]
    modality: Mapping[str, Any]
    path: str
    content_hash: str
    videos: tuple[VideoDef, ...] = ()

    @property
    def quantile_keys(self) -> tuple[str, ...]:
        """LeRobot's stat names of the quantiles (``q01``, ``q10``, ...)."""
        return tuple(f"q{round(q * 100):02d}" for q in self.quantiles)

    def with_layout(self, **changes: int) -> "FeatureSpec":
        """A copy with other layout numbers (``chunks_size``, ``data_files_size_in_mb``), e.g. for tests."""
        import dataclasses

        for key, value in changes.items():
            if key not in ("chunks_size", "data_files_size_in_mb", "video_files_size_in_mb", "max_episodes_per_file"):
                raise KeyError(f"not a layout setting: {key}")
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"{key}: expected a positive integer, found {value!r}")
        return dataclasses.replace(self, **changes)


# ------------------------------------------------------------------------------------------------- spec loading
class _Check:
    def __init__(self, source: str | Path):
        self.source = str(source)

    def fail(self, key: str, reason: str) -> SchemaError:
        return SchemaError(self.source, key, reason)

    def mapping(self, value: Any, key: str, required: set[str], optional: set[str] = frozenset()) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key or "<root>", f"expected a mapping, found {type(value).__name__}")
        missing = sorted(required - value.keys())
        if missing:
            raise self.fail(f"{key}.{missing[0]}" if key else missing[0], "missing")
        unknown = sorted(str(k) for k in value.keys() - required - optional)
        if unknown:
            raise self.fail(f"{key}.{unknown[0]}" if key else unknown[0], "unknown key")
        return value

    def text(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, found {value!r}")
        return value

    def positive_int(self, value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise self.fail(key, f"expected a positive integer, found {value!r}")
        return value

    def flag(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, found {value!r}")
        return value

    def names(self, value: Any, key: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
            raise self.fail(key, "expected a non-empty list of names")
        if len(set(value)) != len(value):
            raise self.fail(key, "names must be distinct")
        return tuple(value)


def _parse_part(ck: _Check, value: Any, key: str) -> PartDef:
    part = ck.mapping(value, key, {"source", "names"}, {"optional"})
    source = ck.text(part["source"], f"{key}.source")
    if source not in SOURCES:
        raise ck.fail(f"{key}.source", f"unknown source {source!r} (known: {', '.join(SOURCES)})")
    names = part["names"]
    if isinstance(names, str):
        if names not in NAME_RULES:
            raise ck.fail(f"{key}.names", f"unknown naming rule {names!r} (rules: {', '.join(NAME_RULES)}; or a list)")
    else:
        names = ck.names(names, f"{key}.names")
    return PartDef(source, names, ck.flag(part.get("optional", False), f"{key}.optional"))


def _parse_feature(ck: _Check, value: Any, index: int) -> FeatureDef:
    raw_key = value.get("key") if isinstance(value, dict) else None
    key = f"features[{raw_key}]" if isinstance(raw_key, str) else f"features[{index}]"
    entry = ck.mapping(
        value,
        key,
        {"key", "dtype", "parts", "unit", "frame", "meaning"},
        {"optional", "scalar", "fill_nonfinite", "valid"},
    )
    name = ck.text(entry["key"], f"{key}.key")
    if "/" in name:
        raise ck.fail(f"{key}.key", "LeRobot feature names cannot contain '/'")
    role = name.split(".", 1)[0]
    if role not in ROLES or "." not in name:
        raise ck.fail(
            f"{key}.key",
            f"the key must start with its role and a dot ({', '.join(r + '.' for r in ROLES)});"
            " per-frame labels must not start with observation or action",
        )
    dtype = entry["dtype"]
    if dtype not in DTYPES:
        raise ck.fail(f"{key}.dtype", f"expected one of {', '.join(DTYPES)}, found {dtype!r}")
    if not isinstance(entry["parts"], list) or not entry["parts"]:
        raise ck.fail(f"{key}.parts", "expected a non-empty list of parts")
    parts = tuple(_parse_part(ck, p, f"{key}.parts[{i}]") for i, p in enumerate(entry["parts"]))
    for i, part in enumerate(parts):
        if role not in SOURCE_ROLES[part.source]:
            raise ck.fail(
                f"{key}.key",
                f"source {part.source} (parts[{i}]) cannot be a {role} feature (allowed: "
                f"{', '.join(SOURCE_ROLES[part.source])}); per-frame labels must not start "
                "with observation or action",
            )
    if parts[0].optional:
        raise ck.fail(f"{key}.parts[0].optional", "the first part cannot be optional (make the feature optional)")
    scalar = ck.flag(entry.get("scalar", False), f"{key}.scalar")
    if scalar and (len(parts) != 1 or not isinstance(parts[0].names, tuple) or len(parts[0].names) != 1):
        raise ck.fail(f"{key}.scalar", "a scalar feature has one part with one name")
    fill = entry.get("fill_nonfinite")
    if fill is not None:
        if isinstance(fill, bool) or not isinstance(fill, (int, float)) or not math.isfinite(fill):
            raise ck.fail(f"{key}.fill_nonfinite", f"expected a finite number, found {fill!r}")
        if dtype != "float32":
            raise ck.fail(f"{key}.fill_nonfinite", "only float features can be filled")
        fill = float(fill)
    valid = entry.get("valid")
    if fill is not None and valid is None:
        raise ck.fail(f"{key}.valid", "a feature with fill_nonfinite names the bool feature that carries its validity")
    return FeatureDef(
        key=name,
        role=role,
        dtype=dtype,
        parts=parts,
        optional=ck.flag(entry.get("optional", False), f"{key}.optional"),
        scalar=scalar,
        fill_nonfinite=fill,
        valid=None if valid is None else ck.text(valid, f"{key}.valid"),
        unit=ck.text(entry["unit"], f"{key}.unit"),
        frame=ck.text(entry["frame"], f"{key}.frame"),
        meaning=ck.text(entry["meaning"], f"{key}.meaning"),
    )


def _parse_range(ck: _Check, value: Any, key: str) -> tuple[int, int]:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
        or not 0 <= value[0] < value[1]
    ):
        raise ck.fail(key, f"expected [start, stop) with 0 <= start < stop, found {value!r}")
    return value[0], value[1]


def _parse_modality_block(ck: _Check, value: Any, key: str, keys: set[str]) -> None:
    block = ck.mapping(value, key, {"original_key", "groups"}, {"hand_groups"})
    if block["original_key"] not in keys:
        raise ck.fail(f"{key}.original_key", f"not a feature of the spec: {block['original_key']!r}")
    groups = block["groups"]
    if groups != "uwbc_fields":
        if not isinstance(groups, dict) or not groups:
            raise ck.fail(f"{key}.groups", "expected a mapping name -> [start, stop) or 'uwbc_fields'")
        for name, rng in groups.items():
            _parse_range(ck, rng, f"{key}.groups.{name}")
    if "hand_groups" in block:
        hands = ck.mapping(block["hand_groups"], f"{key}.hand_groups", {"left", "right"})
        for side, name in hands.items():
            ck.text(name, f"{key}.hand_groups.{side}")


def parse_feature_spec(data: Any, source: str | Path) -> FeatureSpec:
    """Validate a parsed feature spec.

    Raises:
        SchemaError: naming the file and the bad key.
    """
    ck = _Check(source)
    data = ck.mapping(
        data,
        "",
        {
            "schema",
            "version",
            "name",
            "codebase_version",
            "robot_type",
            "layout",
            "default_task",
            "quantiles",
            "joint_sdk_names",
            "features",
            "modality",
        },
        {"videos"},
    )
    if data["schema"] != SPEC_KIND:
        raise ck.fail("schema", f"expected '{SPEC_KIND}', found {data['schema']!r}")
    if data["version"] != SPEC_VERSION:
        raise ck.fail("version", f"expected {SPEC_VERSION}, found {data['version']!r}")
    if data["codebase_version"] != SUPPORTED_CODEBASE:
        raise ck.fail(
            "codebase_version", f"only LeRobot {SUPPORTED_CODEBASE} is written, found {data['codebase_version']!r}"
        )
    robot_type = ck.mapping(data["robot_type"], "robot_type", {"default"})
    layout = ck.mapping(
        data["layout"],
        "layout",
        {"chunks_size", "data_files_size_in_mb", "video_files_size_in_mb", "max_episodes_per_file"},
    )
    quantiles = data["quantiles"]
    if (
        not isinstance(quantiles, list)
        or not quantiles
        or not all(isinstance(q, (int, float)) and not isinstance(q, bool) and 0 < q < 1 for q in quantiles)
        or sorted(quantiles) != quantiles
    ):
        raise ck.fail("quantiles", "expected an increasing list of fractions in (0, 1)")
    pairs = data["joint_sdk_names"]
    urdf = g1_joint_names()
    if not isinstance(pairs, list) or len(pairs) != len(urdf):
        raise ck.fail("joint_sdk_names", f"expected {len(urdf)} [urdf name, sdk name] pairs")
    for i, pair in enumerate(pairs):
        if not isinstance(pair, list) or len(pair) != 2 or pair[0] != urdf[i] or not isinstance(pair[1], str):
            raise ck.fail(
                f"joint_sdk_names[{i}]",
                f"expected [{urdf[i]}, <G1_29_JointIndex name>] (Unitree SDK order), found {pair!r}",
            )
    if not isinstance(data["features"], list) or not data["features"]:
        raise ck.fail("features", "expected a non-empty list")
    features = tuple(_parse_feature(ck, f, i) for i, f in enumerate(data["features"]))
    keys = [f.key for f in features]
    for f in features:
        if keys.count(f.key) > 1:
            raise ck.fail(f"features[{f.key}].key", "duplicate feature")
        if f.key in DEFAULT_FEATURES:
            raise ck.fail(f"features[{f.key}].key", "LeRobot writes this column itself")
        if f.valid is not None:
            target = next((g for g in features if g.key == f.valid), None)
            if target is None or target.dtype != "bool":
                raise ck.fail(f"features[{f.key}].valid", f"{f.valid!r} is not a bool feature of the spec")
    modality = ck.mapping(data["modality"], "modality", {"state", "action"})
    _parse_modality_block(ck, modality["state"], "modality.state", set(keys))
    if not isinstance(modality["action"], list) or not modality["action"]:
        raise ck.fail("modality.action", "expected a list of blocks")
    for i, block in enumerate(modality["action"]):
        _parse_modality_block(ck, block, f"modality.action[{i}]", set(keys))
    videos = parse_video_defs(data.get("videos"), str(source), set(keys))
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return FeatureSpec(
        name=ck.text(data["name"], "name"),
        codebase_version=data["codebase_version"],
        robot_type_default=ck.text(robot_type["default"], "robot_type.default"),
        chunks_size=ck.positive_int(layout["chunks_size"], "layout.chunks_size"),
        data_files_size_in_mb=ck.positive_int(layout["data_files_size_in_mb"], "layout.data_files_size_in_mb"),
        video_files_size_in_mb=ck.positive_int(layout["video_files_size_in_mb"], "layout.video_files_size_in_mb"),
        max_episodes_per_file=ck.positive_int(layout["max_episodes_per_file"], "layout.max_episodes_per_file"),
        default_task=ck.text(data["default_task"], "default_task"),
        quantiles=tuple(float(q) for q in quantiles),
        joint_sdk_names=tuple(p[1] for p in pairs),
        features=features,
        modality=modality,
        path=str(source),
        content_hash=hashlib.sha256(text.encode()).hexdigest(),
        videos=videos,
    )


def load_feature_spec(path: str | Path | None = None) -> FeatureSpec:
    """Load and validate a feature spec (default: the packaged ``schemas/dataset/lerobot_g1.yaml``, cached)."""
    if path is None:
        return _default_spec()
    return parse_feature_spec(load_yaml(path), path)


@lru_cache(maxsize=1)
def _default_spec() -> FeatureSpec:
    path = schemas_root() / DEFAULT_SPEC
    return parse_feature_spec(load_yaml(path), path)


# ------------------------------------------------------------------------------------------------- naming rules
def uwbc_slot_names(label_names: tuple[str, ...], dim: int) -> tuple[str, ...]:
    """Names of the UWBC slots: the packaged slot table's (``schemas/uwbc/uwbc1.yaml``) when it loads, else the
    names the label file carries, else ``slot_00`` .. ``slot_<dim-1>``.

    Raises:
        DatasetError: the label file names its slots differently from the slot table (labelled with another table).
    """
    try:
        from wbdata.uwbc.spec import default_spec

        names = default_spec().slot_names
    except (ImportError, WbdataError):
        names = None
    if names is not None:
        if len(names) != dim:
            raise DatasetError(f"the labels have {dim} UWBC slots, the slot table {len(names)}")
        if label_names and tuple(label_names) != tuple(names):
            first = next(i for i, (a, b) in enumerate(zip(label_names, names)) if a != b)
            raise DatasetError(
                f"the label file names slot {first} {label_names[first]!r}, the slot table "
                f"{names[first]!r}: it was labelled with another slot table; label it again"
            )
        return tuple(names)
    if label_names:
        return tuple(label_names)
    return tuple(f"slot_{i:02d}" for i in range(dim))


def _hand_model(name: str) -> Any:
    if not name:
        return None
    try:
        from wbdata.robot.hands import hand_model

        return hand_model(name)
    except (ImportError, WbdataError):
        return None


def _sdk_joint_q(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    return tuple(f"{n}.q" for n in spec.joint_sdk_names)


def _sdk_joint_dq(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    return tuple(f"{n}.dq" for n in spec.joint_sdk_names)


def _profile_residuals(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    """``<profile>.<residual slot name>`` for every profile (name order) and residual slot of the labels."""
    r = ep.labels.residual_width
    slots = uwbc_slot_names(ep.labels.slot_names, ep.labels.uwbc.shape[1])[-r:] if r else ()
    return tuple(f"{p}.{slot}" for p in sorted(ep.labels.residuals) for slot in slots)


def _hand_joint_q(ep: EpisodeInput, spec: FeatureSpec, width: int) -> tuple[str, ...]:
    """``<hand SDK motor name>.q`` when the motion's hand model is a packaged one with the same joints, else
    ``<hand joint name>.q``."""
    model = _hand_model(ep.motion.hand_model)
    if model is not None and model.joint_names == ep.motion.hand_joint_names:
        return tuple(f"{n}.q" for n in model.sdk_names)
    return tuple(f"{n}.q" for n in ep.motion.hand_joint_names)


#: Source -> the names the source itself gives its components (recorded as ``info.source_names`` when the feature's
#: names differ, e.g. the URDF joint names behind ``kLeftHipPitch.q``).
SOURCE_NAMES: Mapping[str, Callable[[EpisodeInput], tuple[str, ...]]] = {
    "robot.joint_pos_rad": lambda ep: ep.motion.joint_names,
    "robot.joint_vel_rad_s": lambda ep: ep.motion.joint_names,
    "robot.hand_joint_pos": lambda ep: ep.motion.hand_joint_names,
}

NAME_RULES: Mapping[str, Callable[[EpisodeInput, FeatureSpec, int], tuple[str, ...]]] = {
    "sdk_joint_q": _sdk_joint_q,
    "sdk_joint_dq": _sdk_joint_dq,
    "hand_joint_q": _hand_joint_q,
    "profile_residuals": _profile_residuals,
    "uwbc_slots": lambda ep, spec, width: uwbc_slot_names(ep.labels.slot_names, width),
    "manipulation": lambda ep, spec, width: ep.labels.manipulation_names,
}


# ------------------------------------------------------------------------------------------------- dataset schema
@dataclass(frozen=True)
class ResolvedFeature:
    """A feature of one dataset: fixed width and names.

    Attributes:
        definition: the spec entry.
        parts: the parts present in this dataset (optional parts absent from the first episode are dropped).
        names: (width,) component names.
        widths: width of each part.
        source_names: (width,) the names the sources give the components (e.g. URDF joint names).
    """

    definition: FeatureDef
    parts: tuple[PartDef, ...]
    names: tuple[str, ...]
    widths: tuple[int, ...]
    source_names: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        return self.definition.key

    @property
    def width(self) -> int:
        return len(self.names)

    @property
    def shape(self) -> list[int]:
        return [self.width]

    def info(self) -> dict[str, Any]:
        """The info.json entry: LeRobot's dtype/shape/names plus our unit/frame/meaning under ``info``."""
        d = self.definition
        info: dict[str, Any] = {"unit": d.unit, "frame": d.frame, "meaning": d.meaning}
        if self.source_names and self.source_names != self.names:
            info["source_names"] = list(self.source_names)
        return {"dtype": d.dtype, "shape": self.shape, "names": None if d.scalar else list(self.names), "info": info}


@dataclass(frozen=True)
class DatasetSchema:
    """The concrete schema of one dataset, fixed by its first episode.

    Attributes:
        spec: the feature spec.
        fps: the integer frame rate (LeRobot stores an int).
        robot_type: info.json robot_type.
        hand_model: the motions' hand model id ("" = no hand).
        hand_joint_names: (H,) hand joints of observation.state.
        uwbc_dim: UWBC slots (56).
        uwbc_slot_names: (uwbc_dim,) slot names.
        manipulation_names: (M,) manipulation columns.
        features: the resolved features, in column order.
        videos: the video features (those of the spec whose camera the first episode has).
        first_episode_id: the episode that fixed the schema (named in errors).
    """

    spec: FeatureSpec
    fps: int
    robot_type: str
    hand_model: str
    hand_joint_names: tuple[str, ...]
    uwbc_dim: int
    uwbc_slot_names: tuple[str, ...]
    manipulation_names: tuple[str, ...]
    features: tuple[ResolvedFeature, ...]
    first_episode_id: str = field(default="", compare=False)
    videos: tuple[ResolvedVideo, ...] = ()

    def feature(self, key: str) -> ResolvedFeature:
        for f in self.features:
            if f.key == key:
                return f
        raise KeyError(f"no feature '{key}' in this dataset (features: {', '.join(f.key for f in self.features)})")

    def info_features(self) -> dict[str, dict[str, Any]]:
        """info.json ``features``: ours in spec order, then LeRobot's default columns (as lerobot writes them)."""
        out = {f.key: f.info() for f in self.features}
        out.update({v.key: v.info(self.fps) for v in self.videos})
        out.update({k: dict(v, shape=list(v["shape"])) for k, v in DEFAULT_FEATURES.items()})
        return out

    def columns(self, episode: EpisodeInput) -> dict[str, np.ndarray]:
        """The episode's feature columns: key -> (T, width) float32/bool arrays (C-contiguous).

        Raises:
            DatasetError: the episode does not fit this dataset (other fps, hand, widths or names, a missing optional
                source that the first episode had, an unexpected non-finite value): names episode, feature, frame.
        """
        check_episode_fits(self, episode)
        out: dict[str, np.ndarray] = {}
        for feat in self.features:
            blocks = []
            for part, width in zip(feat.parts, feat.widths):
                arr = _column(SOURCES[part.source](episode))
                if arr is None:
                    raise DatasetError(
                        f"episode '{episode.episode_id}': feature {feat.key}: no {part.source} "
                        f"(the first episode, '{self.first_episode_id}', had it)"
                    )
                if arr.shape[1] != width:
                    raise DatasetError(
                        f"episode '{episode.episode_id}': feature {feat.key}: {part.source} has "
                        f"{arr.shape[1]} components, the dataset {width}"
                    )
                blocks.append(arr)
            values = np.concatenate(blocks, axis=1) if len(blocks) > 1 else blocks[0]
            out[feat.key] = _cast(values, feat.definition, episode.episode_id)
        for feat in self.spec.features:
            if feat.optional and not any(f.key == feat.key for f in self.features):
                if all(_column(SOURCES[p.source](episode)) is not None for p in feat.parts if not p.optional):
                    raise DatasetError(
                        f"episode '{episode.episode_id}': has {feat.key} but the first episode "
                        f"('{self.first_episode_id}') had not: publish episodes labelled the same way"
                    )
        return out


def _cast(values: np.ndarray, definition: FeatureDef, episode_id: str) -> np.ndarray:
    if definition.dtype == "bool":
        if values.dtype.kind != "b":
            raise DatasetError(
                f"episode '{episode_id}': feature {definition.key}: expected bool values, found {values.dtype}"
            )
        return np.ascontiguousarray(values)
    out = np.array(values, dtype=np.float32, order="C")
    bad = ~np.isfinite(out)
    if bad.any():
        if definition.fill_nonfinite is None:
            frame, comp = np.argwhere(bad)[0]
            raise DatasetError(
                f"episode '{episode_id}': feature {definition.key}: non-finite value at frame {frame}, component {comp}"
            )
        out[bad] = definition.fill_nonfinite
    return out


def integer_fps(fps: float, episode_id: str) -> int:
    """LeRobot stores an integer fps: ``fps`` rounded, or DatasetError when it is not (close to) an integer."""
    rounded = round(fps)
    if rounded <= 0 or abs(fps - rounded) > 1e-6 * max(1.0, fps):
        raise DatasetError(
            f"episode '{episode_id}': {fps:g} fps is not an integer rate; LeRobot v3.0 stores an "
            "integer fps (resample at ingest, e.g. --target-fps 30)"
        )
    return int(rounded)


def check_episode_fits(schema: DatasetSchema, episode: EpisodeInput) -> None:
    """Raise DatasetError (naming the episode) when ``episode`` cannot join a dataset of ``schema``."""
    where = f"episode '{episode.episode_id}'"
    fps = integer_fps(episode.motion.fps, episode.episode_id)
    if fps != schema.fps:
        raise DatasetError(
            f"{where}: {fps} fps, the dataset {schema.fps} fps (first episode "
            f"'{schema.first_episode_id}'); one dataset has one rate"
        )
    if episode.motion.hand_model != schema.hand_model or episode.motion.hand_joint_names != schema.hand_joint_names:
        raise DatasetError(
            f"{where}: hand model {episode.motion.hand_model or 'none'!r}, the dataset "
            f"{schema.hand_model or 'none'!r}; one dataset has one hand"
        )
    if episode.labels.uwbc.shape[1] != schema.uwbc_dim:
        raise DatasetError(f"{where}: {episode.labels.uwbc.shape[1]} UWBC slots, the dataset {schema.uwbc_dim}")
    if episode.labels.slot_names and episode.labels.slot_names != schema.uwbc_slot_names:
        uwbc_slot_names(episode.labels.slot_names, schema.uwbc_dim)  # raises naming the first differing slot
        raise DatasetError(f"{where}: its label file names the UWBC slots differently from the dataset's")
    if episode.labels.manipulation_names != schema.manipulation_names:
        raise DatasetError(
            f"{where}: manipulation columns {list(episode.labels.manipulation_names)} differ from the "
            f"dataset's {list(schema.manipulation_names)}"
        )
    cameras = {v.camera for v in schema.videos}
    if set(episode.videos) != cameras:
        _check_cameras(schema.spec, episode)
        raise DatasetError(
            f"{where}: cameras {sorted(episode.videos) or 'none'}, the dataset "
            f"{sorted(cameras) or 'none'} (first episode '{schema.first_episode_id}'); every episode "
            "of a dataset carries the same cameras"
        )


def _check_cameras(spec: FeatureSpec, episode: EpisodeInput) -> None:
    known = {v.camera for v in spec.videos}
    for camera in episode.videos:
        if camera not in known:
            raise DatasetError(
                f"episode '{episode.episode_id}': camera {camera!r} has no video feature in "
                f"{spec.path} (videos[].camera: {', '.join(sorted(known)) or 'none'})"
            )


def resolve_schema(spec: FeatureSpec, first: EpisodeInput) -> DatasetSchema:
    """Fix the dataset schema from its first episode (optional parts/features present there are kept).

    Raises:
        DatasetError: the first episode cannot be written (non-integer fps, videos, bad slot names).
    """
    _check_cameras(spec, first)
    videos = tuple(
        ResolvedVideo(v, *probe_video(first.videos[v.camera].path, f"episode '{first.episode_id}'"))
        for v in spec.videos
        if v.camera in first.videos
    )
    fps = integer_fps(first.motion.fps, first.episode_id)
    model = _hand_model(first.motion.hand_model)
    robot_type = model.lerobot_robot_type if model is not None else spec.robot_type_default
    features = []
    for feat in spec.features:
        arrays = [_column(SOURCES[p.source](first)) for p in feat.parts]
        if arrays[0] is None or any(a is None for a, p in zip(arrays, feat.parts) if not p.optional):
            if feat.optional:
                continue
            missing = next(p.source for a, p in zip(arrays, feat.parts) if a is None and not p.optional)
            raise DatasetError(f"episode '{first.episode_id}': feature {feat.key} needs {missing}")
        parts, widths, names, source_names = [], [], [], []
        for part, arr in zip(feat.parts, arrays):
            if arr is None:
                continue
            width = arr.shape[1]
            part_names = part.names if isinstance(part.names, tuple) else NAME_RULES[part.names](first, spec, width)
            if len(part_names) != width:
                raise DatasetError(
                    f"episode '{first.episode_id}': feature {feat.key}: {len(part_names)} names for "
                    f"the {width} components of {part.source}"
                )
            parts.append(part)
            widths.append(width)
            names.extend(part_names)
            source_names.extend(SOURCE_NAMES[part.source](first) if part.source in SOURCE_NAMES else part_names)
        if len(set(names)) != len(names):
            raise DatasetError(f"feature {feat.key}: duplicate component names")
        features.append(ResolvedFeature(feat, tuple(parts), tuple(names), tuple(widths), tuple(source_names)))
    schema = DatasetSchema(
        spec=spec,
        fps=fps,
        robot_type=robot_type,
        hand_model=first.motion.hand_model,
        hand_joint_names=first.motion.hand_joint_names,
        uwbc_dim=int(first.labels.uwbc.shape[1]),
        uwbc_slot_names=uwbc_slot_names(first.labels.slot_names, int(first.labels.uwbc.shape[1])),
        manipulation_names=first.labels.manipulation_names,
        features=tuple(features),
        first_episode_id=first.episode_id,
        videos=videos,
    )
    return schema


# ------------------------------------------------------------------------------------------------- modality.json
def _hand_sides(schema: DatasetSchema) -> dict[str, tuple[int, int]] | None:
    """Side -> [start, stop) within the hand joints (left first), or None when the sides are unknown."""
    if not schema.hand_joint_names:
        return {}
    model = _hand_model(schema.hand_model)
    if model is None or model.joint_names != schema.hand_joint_names:
        return None
    side = np.asarray(model.side_index)
    num_left = int((side == 0).sum())
    if not (np.all(side[:num_left] == 0) and np.all(side[num_left:] == 1)):
        return None
    return {"left": (0, num_left), "right": (num_left, len(side))}


def _groups(schema: DatasetSchema, block: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    key = block["original_key"]
    if not any(f.key == key for f in schema.features):
        return {}
    out: dict[str, dict[str, Any]] = {}
    if block["groups"] == "uwbc_fields":
        from wbdata.uwbc.spec import default_spec

        uspec = default_spec()
        for f in uspec.fields:
            out[f.name] = {"start": f.start, "end": f.stop, "original_key": key}
        for r in uspec.residuals:
            out[r.name] = {"start": r.slot, "end": r.slot + 1, "original_key": key}
        return out
    for name, (start, stop) in block["groups"].items():
        out[name] = {"start": start, "end": stop, "original_key": key}
    offset = max(v["end"] for v in out.values())
    width = schema.feature(key).width
    if "hand_groups" in block and width > offset:
        sides = _hand_sides(schema)
        if sides is None:
            out["hands"] = {"start": offset, "end": width, "original_key": key}
        else:
            for side, (start, stop) in sides.items():
                out[block["hand_groups"][side]] = {"start": offset + start, "end": offset + stop, "original_key": key}
    for name, group in out.items():
        if group["end"] > width:
            raise DatasetError(
                f"{schema.spec.path}: modality group {name} ends at {group['end']}, beyond the "
                f"{width} components of {key}"
            )
    return out


def modality_json(schema: DatasetSchema) -> dict[str, Any]:
    """meta/modality.json (GR00T style): index ranges of state and action groups, plus the joint name mapping."""
    mod = schema.spec.modality
    action: dict[str, Any] = {}
    for block in mod["action"]:
        action.update(_groups(schema, block))
    return {
        "state": _groups(schema, mod["state"]),
        "action": action,
        "video": {v.key.removeprefix("observation.images."): {"original_key": v.key} for v in schema.videos},
        "annotation": {"human.task_description": {"original_key": "task_index"}},
    }
