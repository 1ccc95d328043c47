"""The columns a feature spec makes of an episode.

:func:`resolve_schema` fixes the concrete dataset schema from the first episode (widths, names, which optional
parts exist, fps, robot type): a :class:`DatasetSchema`. :meth:`DatasetSchema.columns` turns every episode into its
per-frame columns and refuses an episode that does not fit the schema (naming the episode and feature).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import FeatureDef, FeatureSpec, PartDef
from wbdata.dataset.metadata import DEFAULT_FEATURES
from wbdata.dataset.sources import (
    NAME_RULES,
    SOURCE_NAMES,
    SOURCES,
    action_slots,
    column,
    hand_model_of,
    uwbc_slot_names,
)
from wbdata.dataset.video import ResolvedVideo, probe_video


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
        action_uwbc_slots: the UWBC slots (ascending) that ``action`` carries after the manipulation stream.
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
    action_uwbc_slots: tuple[int, ...] = ()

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
                arr = column(SOURCES[part.source](episode))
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
                if all(column(SOURCES[p.source](episode)) is not None for p in feat.parts if not p.optional):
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
    if action_slots(episode) != schema.action_uwbc_slots:
        raise DatasetError(
            f"{where}: action carries UWBC slots {list(action_slots(episode))}, the dataset "
            f"{list(schema.action_uwbc_slots)}; one dataset has one action layout"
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
    model = hand_model_of(first.motion.hand_model)
    robot_type = model.lerobot_robot_type if model is not None else spec.robot_type_default
    features = []
    for feat in spec.features:
        arrays = [column(SOURCES[p.source](first)) for p in feat.parts]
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
        action_uwbc_slots=action_slots(first),
    )
    return schema
