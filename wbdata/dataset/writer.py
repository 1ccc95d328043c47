"""A streaming LeRobot v3.0 writer (pyarrow only): episodes in, a dataset directory out (the layout and metadata
files: :mod:`wbdata.dataset.metadata`).

Why our own writer rather than ``LeRobotDataset.create/add_frame/save_episode``: lerobot needs Python >= 3.12 and
torch < 2.12 (not this environment), builds a ``datasets.Dataset`` per episode (its slow save_episode), and writes
into the final directory, so a crash leaves a half dataset. This writer appends whole episodes as Arrow row groups
(vectorised, no per-frame Python), rolls data and episode files over by size like lerobot (before appending,
``size + size_per_row * rows >= limit`` starts the next file) and also after ``max_episodes_per_file`` episodes, and
keeps bounded state: statistics are folded as they come, episode rows are flushed in batches of
``EPISODE_ROWS_PER_FLUSH``, lineage is streamed to disk; only the set of episode ids (to refuse duplicates, ~100
bytes per episode) grows. It writes into
whatever directory it is given; :func:`wbdata.dataset.publishing.publish` gives it a staging directory and renames
the finished dataset into place.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from wbdata import __version__
from wbdata.dataset.arrow import RollingParquetWriter, arrow_column, arrow_schema
from wbdata.dataset.columns import DatasetSchema, resolve_schema
from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import DatasetError, EpisodeInputError
from wbdata.dataset.feature_spec import SPEC_KIND, SPEC_VERSION, FeatureSpec
from wbdata.dataset.metadata import (
    DATA_PATH,
    EPISODES_PATH,
    INFO_PATH,
    LABEL_META_CONSISTENT,
    LABEL_META_KEYS,
    LINEAGE_FORMAT,
    LINEAGE_PATH,
    MODALITY_PATH,
    STATS_PATH,
    UWBC_META_FORMAT,
    UWBC_PATH,
    FileCallback,
    episodes_schema,
    info_json,
    json_bytes,
    uwbc_spec_meta,
    write_file,
    write_tasks,
)
from wbdata.dataset.modality import modality_json
from wbdata.dataset.normalization import dataset_column_plans
from wbdata.dataset.rendered import CameraSources, content_of, rendered_view
from wbdata.dataset.stats import DatasetStats, stats_to_json
from wbdata.dataset.summary import DatasetSummary, add_quality
from wbdata.dataset.uwbc_view import RESIDUALS_FEATURE
from wbdata.dataset.video import RollingVideoWriter
from wbdata.dataset.video_stats import image_stats_shape
from wbdata.errors import LabelValidationError, WbdataError
from wbdata.io import sha256_file
from wbdata.robot.description import g1, model_hash
from wbdata.uwbc.spec import default_spec

#: Episode rows buffered before they are written as one row group of the episodes parquet. lerobot buffers 10; the
#: footer pyarrow keeps in memory grows by ~30 KB (serialised; several times that in memory) per row group of these
#: 289 columns, so 100 rows per group keep it ~10x smaller (with the footer statistics below and the card's streamed
#: gate quantiles, publish's peak RSS growth at 100 / 1,000 / 3,000 episodes went 45 / 122 / 204 -> 48 / 55 / 60 MB).
EPISODE_ROWS_PER_FLUSH = 100


class LeRobotWriter:
    """Streams episodes into a LeRobot v3.0 dataset at ``root`` (an empty or missing directory).

    Usage::

        with LeRobotWriter(root, spec, profiles=["sonic"]) as writer:
            for episode in episodes:        # one episode in memory at a time
                writer.add(episode)
        summary = writer.summary            # after the with-block finalised the metadata

    ``close()`` (the with-block's normal exit) writes the metadata files; an exception inside the block closes the
    open files without finalising (the directory is then incomplete: discard it).

    Args:
        root: output directory.
        spec: the feature spec (:func:`wbdata.dataset.feature_spec.load_feature_spec`).
        profiles: controller profiles whose masks go into meta/uwbc.json (None = those of the first episode), in
            name order whatever order they are given in; every episode must carry a mask for each.
        target_profile: the profile whose residual derivation fills ``action.uwbc``'s residual slots (None = the
            first of ``profiles`` by name); recorded in meta/uwbc.json. Every profile's own residuals are published
            in ``label.uwbc_residuals`` (:func:`wbdata.dataset.uwbc_view.uwbc_for_profile` reads them back).
        dataset_lineage: JSON-able dataset-level provenance merged into meta/lineage.json ``dataset``.
        on_file: called with each file's path when it is complete (crash tests, progress).
        action_profile: LeRobot's ``action`` carries only the UWBC slots this controller consumes (its profile's
            ``consumed``; None = every slot), after the manipulation stream. It is the target profile too (its own
            residual derivation): given both, they must agree.
    """

    def __init__(
        self,
        root: str | Path,
        spec: FeatureSpec,
        *,
        profiles: Sequence[str] | None = None,
        target_profile: str | None = None,
        dataset_lineage: Mapping[str, Any] | None = None,
        on_file: FileCallback | None = None,
        action_profile: str | None = None,
    ):
        self.root = Path(root)
        if self.root.exists() and any(self.root.iterdir()):
            raise DatasetError(f"{self.root}: the output directory is not empty")
        self.root.mkdir(parents=True, exist_ok=True)
        self.spec = spec
        self.requested_profiles = None if profiles is None else tuple(sorted(set(profiles)))
        if target_profile is not None and profiles is not None and target_profile not in profiles:
            raise DatasetError(
                f"target profile '{target_profile}' is not one of the profiles ({', '.join(self.requested_profiles)})"
            )
        if action_profile is not None and target_profile not in (None, action_profile):
            raise DatasetError(
                f"action profile '{action_profile}' and target profile '{target_profile}' differ: action carries "
                "the action profile's own residual derivation (leave --target-profile out or give the same)"
            )
        if action_profile is not None and profiles is not None and action_profile not in profiles:
            raise DatasetError(
                f"action profile '{action_profile}' is not one of the profiles ({', '.join(self.requested_profiles)})"
            )
        self.action_profile = action_profile
        self._action_slots: tuple[int, ...] | None = None
        self._action_profile_hash = ""
        self.target_profile = target_profile if action_profile is None else action_profile
        self.dataset_lineage = dict(dataset_lineage or {})
        self.on_file = on_file
        self.schema: DatasetSchema | None = None
        self.summary = DatasetSummary()
        self._arrow: pa.Schema | None = None
        self._data: RollingParquetWriter | None = None
        self._episodes: RollingParquetWriter | None = None
        self._videos: dict[str, RollingVideoWriter] = {}
        self._episode_rows: list[dict[str, Any]] = []
        self._episode_schema: pa.Schema | None = None
        self._stats: DatasetStats | None = None
        self._task_index: dict[str, int] = {}
        self._lineage_fh: Any = None
        self._label_facts: dict[str, Any] = {}
        self._mask_and: dict[str, np.ndarray] = {}
        self._mask_count: dict[str, np.ndarray] = {}
        self._episode_ids: set[str] = set()
        self._camera_sources = CameraSources()
        self._closed = False

    # ---- context manager ----------------------------------------------------------------------------------------
    def __enter__(self) -> LeRobotWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # ---- per episode --------------------------------------------------------------------------------------------
    def add(self, episode: EpisodeInput) -> dict[str, Any]:
        """Append one episode; returns its episodes-parquet row without the stats (index ranges, file indices).

        Raises:
            DatasetError: the episode does not fit the dataset fixed by the first episode (names it).
        """
        if self._closed:
            raise DatasetError("the writer is closed")
        if episode.episode_id in self._episode_ids:
            raise DatasetError(f"episode '{episode.episode_id}' is given twice (episode ids are unique in a dataset)")
        episode = self._as_published(episode)
        if self.schema is None:
            self._start(episode)
        schema = self.schema
        columns = schema.columns(episode)
        profiles = self._check_labels(episode)
        num_frames = episode.num_frames
        episode_index = self.summary.episodes
        start = self.summary.frames
        task = episode.task or self.spec.default_task
        if task not in self._task_index:
            self._task_index[task] = len(self._task_index)
        frame_index = np.arange(num_frames, dtype=np.int64)
        columns["timestamp"] = (frame_index / schema.fps).astype(np.float32)
        columns["frame_index"] = frame_index
        columns["episode_index"] = np.full(num_frames, episode_index, dtype=np.int64)
        columns["index"] = np.arange(start, start + num_frames, dtype=np.int64)
        columns["task_index"] = np.full(num_frames, self._task_index[task], dtype=np.int64)

        video_rows: dict[str, Any] = {}
        video_stats: dict[str, Any] = {}
        digest = hashlib.sha256()
        for video in schema.videos:
            ref = episode.videos[video.camera]
            rendered = rendered_view(episode, video.camera)
            self._camera_sources.add(video.key, rendered)
            if Path(ref.path).is_file() and sha256_file(ref.path) != ref.sha256:
                raise DatasetError(
                    f"episode '{episode.episode_id}': video {ref.path} has changed since ingest (its "
                    f"sha256 is not the recorded {ref.sha256[:12]}...): re-ingest the capture"
                )
            placed = self._videos[video.key].append(
                ref.path, ref.offset_s, num_frames, f"episode '{episode.episode_id}'"
            )
            prefix = f"videos/{video.key}"
            video_rows.update(
                {
                    f"{prefix}/chunk_index": placed.chunk_index,
                    f"{prefix}/file_index": placed.file_index,
                    f"{prefix}/from_timestamp": placed.from_timestamp,
                    f"{prefix}/to_timestamp": placed.to_timestamp,
                }
            )
            self._stats.add_external(video.key, placed.stats)
            for stat, value in image_stats_shape(placed.stats).items():
                video_stats[f"stats/{video.key}/{stat}"] = value.tolist()
            # a rendered view is identified by what made it (motion, rig, scene, size), not by its encoder's bytes
            made_of = ref.sha256 if rendered is None else json.dumps(content_of(rendered), sort_keys=True)
            digest.update(f"{video.key}:{made_of}:{float(ref.offset_s)!r}".encode())

        arrays = [arrow_column(columns[f.name], f.type) for f in self._arrow]
        table = pa.Table.from_arrays(arrays, schema=self._arrow)
        chunk_index, file_index = self._data.append(table)

        placement: dict[str, Any] = {
            "episode_index": episode_index,
            "tasks": [task],
            "length": num_frames,
            "data/chunk_index": chunk_index,
            "data/file_index": file_index,
            "dataset_from_index": start,
            "dataset_to_index": start + num_frames,
            **video_rows,
        }
        row = {**placement, **video_stats}
        # Statistics of every column (over valid frames where a feature names its validity; dataset/stats.py).
        for key, ep_stats in self._stats.add_episode(columns, num_frames).items():
            for stat, value in ep_stats.items():
                row[f"stats/{key}/{stat}"] = value
            if key not in ("episode_index", "index", "task_index"):  # position in the dataset, not content
                digest.update(key.encode())
                digest.update(np.ascontiguousarray(columns[key]))  # its bytes, without a copy
        self._episode_rows.append(row)
        if len(self._episode_rows) >= EPISODE_ROWS_PER_FLUSH:
            self._flush_episode_rows()

        self._write_lineage(episode, episode_index, task, digest.hexdigest(), profiles)
        self._update_summary(episode, task, num_frames)
        self._episode_ids.add(episode.episode_id)
        return placement

    def _as_published(self, episode: EpisodeInput) -> EpisodeInput:
        """``episode`` with its labels as the dataset publishes them (the dataset's profiles; the target profile's
        residuals in ``action.uwbc``), fixing the profiles and target from the first episode when not given."""
        labels = episode.labels
        if self.requested_profiles is None:
            self.requested_profiles = tuple(sorted(labels.masks))
        if self.target_profile is None and self.requested_profiles:
            self.target_profile = self.requested_profiles[0]
        if self.action_profile is not None:
            episode = dataclasses.replace(episode, action_slots=self._action_profile_slots(episode))
        if not labels.residuals:  # a label file without per-profile residuals: published as it is
            return episode
        try:
            published = labels.for_dataset(self.requested_profiles, self.target_profile)
        except (EpisodeInputError, LabelValidationError) as exc:
            raise DatasetError(f"episode '{episode.episode_id}': {exc}") from None
        return dataclasses.replace(episode, labels=published)

    def _action_profile_slots(self, episode: EpisodeInput) -> tuple[int, ...]:
        """The UWBC slots the action profile consumes (its packaged profile, checked against the one the episode
        was labelled with)."""
        if self._action_slots is None:
            from wbdata.uwbc.profiles import load_profile

            try:
                profile = load_profile(self.action_profile)
            except WbdataError as exc:
                raise DatasetError(f"action profile: {exc}") from None
            self._action_profile_hash = profile.content_hash
            self._action_slots = tuple(int(i) for i in np.flatnonzero(profile.consumed))
        labelled = (episode.labels.meta.get("profiles") or {}).get(self.action_profile)
        if labelled is None and self.action_profile not in episode.labels.masks:
            raise DatasetError(
                f"episode '{episode.episode_id}': not labelled with the action profile '{self.action_profile}' "
                f"(it has: {', '.join(sorted(episode.labels.masks)) or 'none'}); label it with that profile"
            )
        if isinstance(labelled, dict) and labelled.get("content_hash") not in (None, self._action_profile_hash):
            raise DatasetError(
                f"episode '{episode.episode_id}': labelled with another version of profile '{self.action_profile}' "
                f"(content hash {str(labelled.get('content_hash'))[:12]}, packaged {self._action_profile_hash[:12]}):"
                " label it again"
            )
        return self._action_slots

    def _start(self, first: EpisodeInput) -> None:
        self.schema = resolve_schema(self.spec, first)
        self._arrow = arrow_schema(self.schema)
        spec = self.spec
        self._data = RollingParquetWriter(
            self.root,
            DATA_PATH,
            self._arrow,
            max_mb=spec.data_files_size_in_mb,
            chunks_size=spec.chunks_size,
            max_appends=spec.max_episodes_per_file,
            on_file=self.on_file,
            # footer min/max for the integer (index) columns only: readers filter on them (lerobot on episode_index)
            # to skip row groups; those of the float / bool vectors cost ~6% of the write and serve no reader
            statistics=[f.name for f in self._arrow if pa.types.is_integer(f.type)],
        )
        self._stats = DatasetStats(
            self._arrow.names, dataset_column_plans(self.schema), spec.quantiles, spec.quantile_keys
        )
        for video in self.schema.videos:
            self._videos[video.key] = RollingVideoWriter(
                self.root,
                video,
                self.schema.fps,
                max_mb=spec.video_files_size_in_mb,
                chunks_size=spec.chunks_size,
                quantiles=spec.quantiles,
                quantile_keys=spec.quantile_keys,
                on_file=self.on_file,
            )
        self._episode_schema = episodes_schema(
            self._arrow.names, spec.quantile_keys, [v.key for v in self.schema.videos]
        )
        self._episodes = RollingParquetWriter(
            self.root,
            EPISODES_PATH,
            self._episode_schema,
            max_mb=spec.data_files_size_in_mb,
            chunks_size=spec.chunks_size,
            max_appends=max(1, spec.max_episodes_per_file // EPISODE_ROWS_PER_FLUSH),
            on_file=self.on_file,
            # min/max in the footer for the index columns only (readers filter on them), not for the stats columns
            statistics=[n for n in self._episode_schema.names if not n.startswith("stats/")],
        )
        path = self.root / LINEAGE_PATH
        path.parent.mkdir(parents=True, exist_ok=True)
        self._lineage_fh = open(path, "w", encoding="utf-8")
        self._lineage_fh.write("{\n" + f'"format": "{LINEAGE_FORMAT}",\n"episodes": [\n')
        self.summary.fps = self.schema.fps
        self.summary.robot_type = self.schema.robot_type
        self.summary.hand_model = self.schema.hand_model

    def _flush_episode_rows(self) -> None:
        if not self._episode_rows:
            return
        rows = self._episode_rows
        # Each row names the episodes file it is in: known once the batch's file is (after a possible rollover).
        chunk, file = self._episodes.location_for(len(rows))
        columns = {name: [r.get(name) for r in rows] for name in self._episode_schema.names}
        columns["meta/episodes/chunk_index"] = [chunk] * len(rows)
        columns["meta/episodes/file_index"] = [file] * len(rows)
        self._episodes.append(pa.Table.from_pydict(columns, schema=self._episode_schema))
        self._episode_rows = []

    def _check_labels(self, episode: EpisodeInput) -> tuple[str, ...]:
        """Check the label metadata agrees across episodes; fold the profile masks. Returns the profiles."""
        where = f"episode '{episode.episode_id}'"
        meta = episode.labels.meta
        _check_spec(where, meta)
        for key in LABEL_META_CONSISTENT:
            if key not in meta:
                continue
            if key not in self._label_facts:
                self._label_facts[key] = meta[key]
            elif self._label_facts[key] != meta[key]:
                raise DatasetError(
                    f"{where}: label metadata '{key}' is {meta[key]!r}, the dataset's "
                    f"{self._label_facts[key]!r}: label every episode with the same spec and profiles"
                )
        for key in ("profiles", "gate"):
            if key in meta and meta[key] is not None:
                first = self._label_facts.setdefault(f"{key}_by_name", {})
                entries = meta[key] if key == "profiles" else {"gate": meta[key]}
                for name, value in entries.items():
                    if name in first and first[name] != value:
                        raise DatasetError(
                            f"{where}: label metadata '{key}.{name}' differs from the first episode's "
                            "(labelled with another profile or gate version)"
                        )
                    first.setdefault(name, value)
        profiles = self.requested_profiles
        if profiles is None:
            profiles = tuple(self._mask_and) if self._mask_and else tuple(sorted(episode.labels.masks))
            self.requested_profiles = profiles
        for name in profiles:
            if name not in episode.labels.masks:
                raise DatasetError(
                    f"{where}: its label file has no mask for profile '{name}' (it has: "
                    f"{', '.join(sorted(episode.labels.masks)) or 'none'}); label it with that profile"
                )
            mask = episode.labels.masks[name]
            if name not in self._mask_and:
                self._mask_and[name] = mask.copy()
                self._mask_count[name] = mask.astype(np.int64)
            else:
                self._mask_and[name] &= mask
                self._mask_count[name] += mask
        return profiles

    def _write_lineage(
        self, episode: EpisodeInput, index: int, task: str, content_sha256: str, profiles: Sequence[str]
    ) -> None:
        entry = {
            "episode_index": index,
            "episode_id": episode.episode_id,
            "task": task,
            "length": episode.num_frames,
            "source_format": episode.source_format,
            "content_sha256": content_sha256,
            "quality": episode.quality,
            "lineage": dict(episode.lineage),
            "labels": {k: episode.labels.meta[k] for k in LABEL_META_KEYS if k in episode.labels.meta},
            "masks": {p: [int(i) for i in np.flatnonzero(episode.labels.masks[p])] for p in profiles},
        }
        if self.schema.videos:
            entry["videos"] = {}
            for v in self.schema.videos:
                rendered = rendered_view(episode, v.camera)
                if rendered is not None:
                    entry["videos"][v.key] = {"camera": v.camera, "source": "rendered", "render": rendered}
                    continue
                entry["videos"][v.key] = {
                    "camera": v.camera,
                    "source": "recorded",
                    "source_path": episode.videos[v.camera].path,
                    "source_sha256": episode.videos[v.camera].sha256,
                    "offset_s": float(episode.videos[v.camera].offset_s),
                }
        sep = ",\n" if index else ""
        self._lineage_fh.write(sep + json.dumps(entry, sort_keys=True, allow_nan=False))

    def _update_summary(self, episode: EpisodeInput, task: str, num_frames: int) -> None:
        s = self.summary
        s.episodes += 1
        s.frames += num_frames
        s.tasks[task] = s.tasks.get(task, 0) + 1
        tags = s.task_tags.setdefault(task, {})
        for tag in episode.lineage.get("task_tags") or ():
            tags[str(tag)] = tags.get(str(tag), 0) + 1
        s.episodes_without_task += not episode.task
        src = s.sources.setdefault(episode.source_format, {"episodes": 0, "frames": 0, "licences": {}})
        src["episodes"] += 1
        src["frames"] += num_frames
        licence = str(episode.lineage.get("licence", ""))
        src["licences"][licence] = src["licences"].get(licence, 0) + 1
        add_quality(s.quality, episode)

    # ---- finalisation -------------------------------------------------------------------------------------------
    def close(self) -> DatasetSummary:
        """Write the metadata files (info, stats, tasks, episodes, uwbc, lineage, modality). Idempotent."""
        if self._closed:
            return self.summary
        if self.schema is None:
            raise DatasetError("no episode was written: a dataset needs at least one episode")
        self._flush_episode_rows()
        self._data.close()
        self._episodes.close()
        for writer in self._videos.values():
            writer.close()
        schema, spec, s = self.schema, self.spec, self.summary

        stats = self._stats.result()
        for key in self._videos:
            stats[key] = image_stats_shape(stats[key])
        s.stats = stats_to_json(stats)
        write_file(self.root / STATS_PATH, json_bytes(s.stats), self.on_file)

        write_tasks(self.root, self._task_index, self.on_file)
        info = info_json(schema, spec, episodes=s.episodes, frames=s.frames, tasks=len(self._task_index))
        features = info["features"]
        for key, source in self._camera_sources.by_key().items():  # recorded or rendered, per camera
            features[key]["info"].update(source)
        write_file(self.root / INFO_PATH, json_bytes(info), self.on_file)
        write_file(self.root / UWBC_PATH, json_bytes(self._uwbc_meta()), self.on_file)
        write_file(self.root / MODALITY_PATH, json_bytes(modality_json(schema)), self.on_file)
        self._close_lineage()

        s.data_files = list(self._data.files_written)
        s.video_files = [f for w in self._videos.values() for f in w.files_written]
        s.features = {k: {"dtype": v["dtype"], "shape": v["shape"]} for k, v in features.items()}
        for m in s.quality["metrics"].values():
            m["mean"] = m.pop("sum") / m["episodes"]
        self._closed = True
        return s

    def _uwbc_meta(self) -> dict[str, Any]:
        schema = self.schema
        names = schema.uwbc_slot_names

        out: dict[str, Any] = {
            "format": UWBC_META_FORMAT,
            "dataset_schema": f"{SPEC_KIND}/{SPEC_VERSION}",
            "feature_spec": self.spec.name,
            "feature": "action.uwbc",
            "valid_feature": "label.uwbc_valid",
            "dim": schema.uwbc_dim,
            "slot_names": list(names),
            **uwbc_spec_meta(default_spec()),
        }
        out["labels"] = {k: v for k, v in self._label_facts.items() if k in LABEL_META_CONSISTENT}
        out["profile_versions"] = self._label_facts.get("profiles_by_name", {})
        out["gate"] = self._label_facts.get("gate_by_name", {}).get("gate")
        out["target_profile"] = self.target_profile
        out["action"] = {
            "feature": "action",
            "valid_feature": "label.action_valid",
            "profile": self.action_profile,
            "manipulation_columns": len(schema.manipulation_names),
            "uwbc_slots": list(schema.action_uwbc_slots),
            "rule": (
                "action = action.manipulation's columns, then the UWBC slots uwbc_slots (every slot, or those the "
                "action profile consumes) with target_profile's residuals; 0 where label.action_valid is False "
                "(masked or underivable)"
            ),
        }
        out["residual_source"] = self._residual_source()
        out["residuals_feature"] = RESIDUALS_FEATURE if self._publishes_residuals() else None
        out["residuals_rule"] = (
            "action.uwbc slots [residual start, dim) hold target_profile's residual derivation; every profile's own "
            "derivation of those slots is label.uwbc_residuals[<profile>.<slot name>] (its validity "
            "label.uwbc_residuals_valid); wbdata.dataset.uwbc_view.uwbc_for_profile assembles a profile's vector"
        )
        profiles = {}
        for name in self.requested_profiles or ():
            mask = self._mask_and[name]
            profiles[name] = {
                "mask": mask.tolist(),
                "active_slots": [names[i] for i in np.flatnonzero(mask)],
                "episodes_providing": {names[i]: int(c) for i, c in enumerate(self._mask_count[name]) if c},
            }
        out["profiles"] = profiles
        # per slot: normalise or not (and why), valid frames, frames per code (dataset/normalization.py, dataset/stats.py)
        out["normalization"] = self._stats.normalization({f.key: list(f.names) for f in schema.features})
        out["mask_rule"] = (
            "a slot is active for a profile when the profile consumes it AND every episode provides it "
            "(episodes_providing counts the episodes whose own mask has it)"
        )
        self.summary.profiles = {
            k: {"active_slots": v["active_slots"], "episodes_providing": v["episodes_providing"]}
            for k, v in profiles.items()
        }
        self.summary.uwbc_spec = {"spec": out.get("spec"), "spec_hash": out.get("spec_hash")}
        return out

    def _publishes_residuals(self) -> bool:
        """The dataset has every profile's residuals (the first episode's labels carried them; the rest must too)."""
        return any(f.key == RESIDUALS_FEATURE for f in self.schema.features)

    def _residual_source(self) -> dict[str, str] | None:
        """Residual field -> the profile whose derivation ``action.uwbc`` holds (the target profile for every
        residual it consumes); the label files' record when they carried no per-profile residuals."""
        labelled = self._label_facts.get("residual_source")
        if self.target_profile is None or not self._publishes_residuals():
            return labelled
        return {name: self.target_profile for name in (labelled or {})}

    def _close_lineage(self) -> None:
        dataset = {
            "wbdata_version": __version__,
            "feature_spec": {"name": self.spec.name, "content_hash": self.spec.content_hash},
            "robot_model_hash": model_hash(g1()),
            "episodes": self.summary.episodes,
            "frames": self.summary.frames,
            **self.dataset_lineage,
        }
        if self.schema.videos:
            dataset["cameras"] = self._camera_sources.by_key()
        self.summary.lineage = dataset
        self._lineage_fh.write('\n],\n"dataset": ' + json.dumps(dataset, sort_keys=True, allow_nan=False) + "\n}\n")
        self._lineage_fh.close()
        self._lineage_fh = None
        if self.on_file is not None:
            self.on_file(self.root / LINEAGE_PATH)

    def abort(self) -> None:
        """Close open files after an error (the directory is incomplete)."""
        for w in (self._data, self._episodes, *self._videos.values()):
            if w is not None:
                w.abort()
        if self._lineage_fh is not None:
            self._lineage_fh.close()
            self._lineage_fh = None
        self._closed = True


def _check_spec(where: str, label_meta: Mapping[str, Any]) -> None:
    """Labels made under another revision of the UWBC spec than the packaged one cannot be published by this code:
    meta/uwbc.json describes the packaged spec, so a slot would carry one meaning and claim another."""
    if "spec_hash" not in label_meta:
        return
    spec = default_spec()
    if label_meta["spec_hash"] != spec.content_hash:
        raise DatasetError(
            f"{where}: labelled under {label_meta.get('spec', '?')} revision "
            f"{label_meta.get('spec_revision', 1)} (spec hash {str(label_meta['spec_hash'])[:12]}), "
            f"this wbdata writes {spec.name} revision {spec.revision} "
            f"({spec.content_hash[:12]}): label it again (`wbdata label-uwbc`)"
        )


def write_dataset(
    root: str | Path, episodes: Iterable[EpisodeInput], spec: FeatureSpec, **kwargs: Any
) -> DatasetSummary:
    """Write ``episodes`` (consumed lazily) as a LeRobot dataset at ``root``; see :class:`LeRobotWriter`."""
    with LeRobotWriter(root, spec, **kwargs) as writer:
        for episode in episodes:
            writer.add(episode)
    return writer.summary
