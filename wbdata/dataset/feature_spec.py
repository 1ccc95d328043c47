"""The dataset's feature spec (``schemas/dataset/lerobot_g1.yaml``): the contract of which columns a dataset has.

:func:`load_feature_spec` validates the YAML into a :class:`FeatureSpec` (a :class:`wbdata.schema.Contract`; errors
name the file and the dotted key, a feature by its key: ``features[label.gate].parts[0].source``). The structure and
the per-field rules are the models below; the rules across fields (a feature's role may hold its sources, ``valid``
names a bool feature, the joint order is the URDF's, modality blocks name features) are :func:`_check_references`.
What columns an episode makes of a spec is :mod:`wbdata.dataset.columns`.
"""

from __future__ import annotations

import hashlib
import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

import av
import pydantic

from wbdata.dataset.metadata import DEFAULT_FEATURES
from wbdata.dataset.sources import NAME_RULES, SOURCE_ROLES, SOURCES
from wbdata.errors import SchemaError
from wbdata.schema import Contract, load_yaml, parse_contract, schemas_root
from wbdata.skeleton import g1_joint_names

SPEC_KIND = "wbdata.dataset_features"
SPEC_VERSION = 2
DEFAULT_SPEC = "dataset/lerobot_g1.yaml"
#: Roles of a feature = the first word of its key. LeRobot takes keys starting with observation/action as policy
#: inputs/targets, so everything else must use another prefix.
ROLES = ("observation", "action", "label", "reference")
CAMERA_PREFIX = "observation.images."
#: The feature LeRobot's policies take their action from (``PreTrainedConfig.action_feature``: exactly this name).
ACTION_KEY = "action"

Text = Annotated[str, pydantic.StringConstraints(min_length=1)]
PositiveInt = Annotated[int, pydantic.Field(gt=0)]
Fraction = Annotated[float, pydantic.Field(gt=0, lt=1)]
#: [start, stop) of a modality group (a YAML list of two integers).
Range = Annotated[tuple[Annotated[int, pydantic.Field(ge=0)], int], pydantic.Strict(False)]


#: A YAML list read as a non-empty tuple (only the container is lax: the items stay strict).
LIST = (pydantic.Strict(False), pydantic.Field(min_length=1))
Names = Annotated[tuple[Text, ...], *LIST]


class PartDef(Contract):
    """One component block of a feature: a source (``sources.SOURCES``) and how its components are named (a
    naming rule of ``sources.NAME_RULES`` or an explicit list)."""

    source: str
    names: Text | Names
    optional: bool = False

    @pydantic.field_validator("source")
    @classmethod
    def _known_source(cls, source: str) -> str:
        if source not in SOURCES:
            raise ValueError(f"unknown source {source!r} (known: {', '.join(SOURCES)})")
        return source

    @pydantic.field_validator("names")
    @classmethod
    def _known_names(cls, names: str | tuple[str, ...]) -> str | tuple[str, ...]:
        if isinstance(names, str) and names not in NAME_RULES:
            raise ValueError(f"unknown naming rule {names!r} (rules: {', '.join(NAME_RULES)}; or a list)")
        if isinstance(names, tuple) and len(set(names)) != len(names):
            raise ValueError("names must be distinct")
        return names


class FeatureDef(Contract):
    """One feature of the spec (see the YAML's header for the keys)."""

    key: Text
    dtype: Literal["float32", "bool"]
    parts: Annotated[tuple[PartDef, ...], *LIST]
    optional: bool = False
    scalar: bool = False
    fill_nonfinite: float | None = None
    valid: Text | None = None
    unit: Text
    frame: Text
    meaning: Text

    @pydantic.field_validator("key")
    @classmethod
    def _key_has_its_role(cls, key: str) -> str:
        if "/" in key:
            raise ValueError("LeRobot feature names cannot contain '/'")
        if key == ACTION_KEY:
            return key
        if key.split(".", 1)[0] not in ROLES or "." not in key:
            raise ValueError(
                f"the key must be {ACTION_KEY!r} or start with its role and a dot "
                f"({', '.join(r + '.' for r in ROLES)}); per-frame labels must not start with observation or action"
            )
        return key

    @property
    def role(self) -> str:
        return self.key.split(".", 1)[0]


class VideoDef(Contract):
    """One camera video feature of the spec (``videos[]``; written by :mod:`wbdata.dataset.video`).

    Attributes:
        key: feature key (``observation.images.head``); a LeRobot camera key.
        camera: the ``EpisodeInput.videos`` entry it is made from (``head``: the PICO headset camera).
        encoder: PyAV/FFmpeg encoder name (``libx264``).
        pix_fmt: encoded pixel format (``yuv420p``).
        gop: keyframe interval in frames (small = fast random access when decoding).
        crf: constant rate factor (quality; lower = better, larger files).
        preset: encoder speed preset.
        meaning: what the camera shows (info.json).
    """

    key: Annotated[str, pydantic.StringConstraints(pattern="^" + re.escape(CAMERA_PREFIX) + ".+")]
    camera: Text
    encoder: Text
    pix_fmt: Text
    gop: PositiveInt
    crf: Annotated[int, pydantic.Field(ge=0)]
    preset: Text
    meaning: Text

    @pydantic.field_validator("encoder")
    @classmethod
    def _available_encoder(cls, encoder: str) -> str:
        try:
            av.codec.Codec(encoder, "w")
        except Exception as exc:  # av.codec.codec.UnknownCodecError and friends
            raise ValueError(f"not an FFmpeg encoder available to PyAV: {exc}") from None
        return encoder

    def encoder_options(self) -> dict[str, str]:
        return {"crf": str(self.crf), "g": str(self.gop), "preset": self.preset}


class RobotType(Contract):
    default: Text


class Layout(Contract):
    chunks_size: PositiveInt
    data_files_size_in_mb: PositiveInt
    video_files_size_in_mb: PositiveInt
    max_episodes_per_file: PositiveInt


class HandGroups(Contract):
    left: Text
    right: Text


class ModalityBlock(Contract):
    """Groups of one feature (``original_key``), or of one of its parts (``part``: ranges relative to that part's
    first column; hand groups end where the part ends)."""

    original_key: Text
    groups: Literal["uwbc_fields"] | Annotated[dict[str, Range], pydantic.Field(min_length=1)]
    hand_groups: HandGroups | None = None
    part: Annotated[int, pydantic.Field(ge=0)] | None = None

    @pydantic.field_validator("groups")
    @classmethod
    def _ranges(cls, groups: Any) -> Any:
        for name, (start, stop) in ({} if groups == "uwbc_fields" else groups).items():
            if not start < stop:
                raise ValueError(f"group {name}: expected [start, stop) with 0 <= start < stop, found {[start, stop]}")
        return groups


class Modality(Contract):
    state: ModalityBlock
    action: Annotated[tuple[ModalityBlock, ...], *LIST]


class FeatureSpec(Contract):
    """The validated feature spec (the YAML's keys; the layout numbers are also properties).

    Attributes:
        name: spec name (``lerobot_g1``).
        codebase_version: LeRobot format (``v3.0``).
        robot_type: ``default``: info.json robot_type without a hand.
        layout: chunks_size, data_files_size_in_mb, video_files_size_in_mb, max_episodes_per_file.
        default_task: task string of episodes without an instruction.
        quantiles: the per-episode quantiles of the stats (fractions, increasing).
        joint_sdk_names: (29,) [URDF joint name, lerobot G1_29_JointIndex name] pairs, Unitree SDK order.
        features: the feature definitions, in column order.
        modality: the ``modality`` mapping of the YAML (meta/modality.json).
        videos: the camera video features, empty without.
        path: the file it was loaded from; content_hash: sha256 of the parsed content (meta/lineage.json).
    """

    kind: Literal["wbdata.dataset_features"] = pydantic.Field(alias="schema")
    version: Literal[2]
    name: Text
    codebase_version: Literal["v3.0"]
    robot_type: RobotType
    layout: Layout
    default_task: Text
    quantiles: Annotated[tuple[Fraction, ...], *LIST]
    joint_sdk_names: Annotated[tuple[Annotated[tuple[Text, Text], pydantic.Strict(False)], ...], *LIST]
    features: Annotated[tuple[FeatureDef, ...], *LIST]
    modality: Modality
    videos: Annotated[tuple[VideoDef, ...], pydantic.Strict(False)] = ()
    _path: str = pydantic.PrivateAttr("")
    _content_hash: str = pydantic.PrivateAttr("")

    @property
    def path(self) -> str:
        return self._path

    @property
    def content_hash(self) -> str:
        return self._content_hash

    @property
    def robot_type_default(self) -> str:
        return self.robot_type.default

    @property
    def chunks_size(self) -> int:
        return self.layout.chunks_size

    @property
    def data_files_size_in_mb(self) -> int:
        return self.layout.data_files_size_in_mb

    @property
    def video_files_size_in_mb(self) -> int:
        return self.layout.video_files_size_in_mb

    @property
    def max_episodes_per_file(self) -> int:
        return self.layout.max_episodes_per_file

    @property
    def joint_sdk_order(self) -> tuple[str, ...]:
        """(29,) the lerobot G1_29_JointIndex names in Unitree SDK order."""
        return tuple(sdk for _, sdk in self.joint_sdk_names)

    @property
    def quantile_keys(self) -> tuple[str, ...]:
        """LeRobot's stat names of the quantiles (``q01``, ``q10``, ...)."""
        return tuple(f"q{round(q * 100):02d}" for q in self.quantiles)

    def with_layout(self, **changes: int) -> FeatureSpec:
        """A copy with other layout numbers (``chunks_size``, ``data_files_size_in_mb``), e.g. for tests."""
        for key, value in changes.items():
            if key not in Layout.model_fields:
                raise KeyError(f"not a layout setting: {key}")
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"{key}: expected a positive integer, found {value!r}")
        return self.model_copy(update={"layout": self.layout.model_copy(update=changes)})


def _check_references(spec: FeatureSpec, source: str) -> None:
    """The rules across fields; SchemaError naming the file and the key."""

    def fail(key: str, reason: str) -> SchemaError:
        return SchemaError(source, key, reason)

    if list(spec.quantiles) != sorted(spec.quantiles):
        raise fail("quantiles", "expected an increasing list of fractions in (0, 1)")
    urdf = g1_joint_names()
    if len(spec.joint_sdk_names) != len(urdf):
        raise fail("joint_sdk_names", f"expected {len(urdf)} [urdf name, sdk name] pairs")
    for i, pair in enumerate(spec.joint_sdk_names):
        if pair[0] != urdf[i]:
            raise fail(
                f"joint_sdk_names[{i}]",
                f"expected [{urdf[i]}, <G1_29_JointIndex name>] (Unitree SDK order), found {list(pair)!r}",
            )
    by_key = {f.key: f for f in spec.features}
    for f in spec.features:
        where = f"features[{f.key}]"
        for i, part in enumerate(f.parts):
            if f.role not in SOURCE_ROLES[part.source]:
                raise fail(
                    f"{where}.key",
                    f"source {part.source} (parts[{i}]) cannot be a {f.role} feature (allowed: "
                    f"{', '.join(SOURCE_ROLES[part.source])}); per-frame labels must not start with observation "
                    "or action",
                )
        if f.parts[0].optional:
            raise fail(f"{where}.parts[0].optional", "the first part cannot be optional (make the feature optional)")
        if f.scalar and (len(f.parts) != 1 or not isinstance(f.parts[0].names, tuple) or len(f.parts[0].names) != 1):
            raise fail(f"{where}.scalar", "a scalar feature has one part with one name")
        if f.fill_nonfinite is not None and f.dtype != "float32":
            raise fail(f"{where}.fill_nonfinite", "only float features can be filled")
        if f.fill_nonfinite is not None and f.valid is None:
            raise fail(
                f"{where}.valid", "a feature with fill_nonfinite names the bool feature that carries its validity"
            )
        if sum(g.key == f.key for g in spec.features) > 1:
            raise fail(f"{where}.key", "duplicate feature")
        if f.key in DEFAULT_FEATURES:
            raise fail(f"{where}.key", "LeRobot writes this column itself")
        if f.valid is not None and (f.valid not in by_key or by_key[f.valid].dtype != "bool"):
            raise fail(f"{where}.valid", f"{f.valid!r} is not a bool feature of the spec")
    blocks = [("modality.state", spec.modality.state)]
    blocks += [(f"modality.action[{i}]", b) for i, b in enumerate(spec.modality.action)]
    for key, block in blocks:
        if block.original_key not in by_key:
            raise fail(f"{key}.original_key", f"not a feature of the spec: {block.original_key!r}")
        if block.part is not None and block.part >= len(by_key[block.original_key].parts):
            raise fail(f"{key}.part", f"{block.original_key} has {len(by_key[block.original_key].parts)} parts")
    for i, video in enumerate(spec.videos):
        if video.key in by_key or any(v.key == video.key for v in spec.videos[:i]):
            raise fail(f"videos[{i}].key", f"duplicate feature {video.key!r}")
        if any(v.camera == video.camera for v in spec.videos[:i]):
            raise fail(f"videos[{i}].camera", f"camera {video.camera!r} is used twice")


def _by_feature_key(error: SchemaError, data: Any) -> SchemaError:
    """``features[3].x`` -> ``features[<its key>].x`` (a feature is named by its key where it has one)."""
    match = re.match(r"features\[(\d+)\]", error.key)
    entries = data.get("features") if isinstance(data, dict) else None
    if not match or not isinstance(entries, list) or int(match[1]) >= len(entries):
        return error
    entry = entries[int(match[1])]
    name = entry.get("key") if isinstance(entry, dict) else None
    if not isinstance(name, str) or not name:
        return error
    return SchemaError(error.source, f"features[{name}]" + error.key[match.end() :], error.reason)


def parse_feature_spec(data: Any, source: str | Path) -> FeatureSpec:
    """Validate a parsed feature spec (the whole file, ``schema`` and ``version`` included).

    Raises:
        SchemaError: naming the file and the bad key.
    """
    try:
        spec = parse_contract(FeatureSpec, data, source)
    except SchemaError as exc:
        raise _by_feature_key(exc, data) from None
    _check_references(spec, str(source))
    spec._path = str(source)
    spec._content_hash = hashlib.sha256(
        json.dumps(data, sort_keys=True, separators=(",", ":"), default=str).encode()
    ).hexdigest()
    return spec


def load_feature_spec(path: str | Path | None = None) -> FeatureSpec:
    """Load and validate a feature spec (default: the packaged ``schemas/dataset/lerobot_g1.yaml``, cached)."""
    if path is None:
        return _default_spec()
    return parse_feature_spec(load_yaml(path), path)


@lru_cache(maxsize=1)
def _default_spec() -> FeatureSpec:
    path = schemas_root() / DEFAULT_SPEC
    return parse_feature_spec(load_yaml(path), path)
