"""The training data loader: a torch ``Dataset`` over every (episode, frame) of a published version, a seeded
resumable order, a collate into the batch contract and a ``DataLoader`` with workers.

Memory: the dataset never holds the data. Each data parquet is opened memory-mapped (``pq.ParquetFile(...,
memory_map=True)``); a sample reads only its episode's row groups and only the columns the batch needs (column
projection); a small LRU cache keeps the last few episodes' arrays (normalised once per episode), per worker. The
index of samples is the cumulative episode lengths (O(episodes)), not a list of frames.

Order: :class:`ResumableSampler` is an endless stream of epochs, each a permutation drawn from
``numpy.random.default_rng([seed, epoch])``; the stream position is global (all ranks), rank r of w taking
positions r, r + w, ... (DDP). By default (:class:`BatchStream`) the permutation is grouped: episodes are permuted
and their frames shuffled within groups of 16 episodes, so each episode is read once per group rather than once
per sample (a uniform permutation of 100K frames over 200 episodes read a row group per sample: ~40 samples/s). :class:`BatchStream` counts the samples its consumer has actually taken (a
``DataLoader``'s sampler runs ahead of it by the prefetched batches), so ``BatchStream.state_dict()`` saved in a
checkpoint resumes with exactly the next batch.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from model.data.normalize import NATIVE_KEY, Normalizer, native_scale
from model.data.samples import (
    BatchSpec,
    EpisodeArrays,
    episode_arrays,
    horizon_offsets,
    load_batch_spec,
    native_commands,
    sample_at,
    window,
)
from model.data.source import DatasetError, DatasetSource, column_to_numpy

#: Episodes whose arrays a dataset (one per worker) keeps in memory.
DEFAULT_CACHE_EPISODES = 8
#: BatchStream's default shuffle group (episodes whose frames are shuffled together, see epoch_order).
DEFAULT_EPISODES_PER_GROUP = 16
IMAGES_KEY = "images"
TENSOR_KEYS = (
    "state",
    "manipulation",
    "manipulation_mask",
    "uwbc",
    "uwbc_mask",
    "is_pad",
    "gate",
    "episode_index",
    "frame_index",
)
#: The no-UWBC ablation's batch keys (only when the dataset has ``native=True``).
NATIVE_TENSOR_KEYS = ("native_command", "native_command_mask")


# --------------------------------------------------------------------------------------------- parquet access
class ParquetRows:
    """Rows of a version's data files by global index, read per row group with column projection.

    Rows of a LeRobot v3.0 data file are in ``index`` order and episodes are contiguous, so a file's first row is
    the smallest ``dataset_from_index`` of its episodes and the row groups' cumulative sizes locate any row.
    """

    def __init__(self, episodes: Sequence[Mapping[str, Any]]):
        self._first: dict[str, int] = {}
        for ep in episodes:
            path = str(ep["data_file"])
            self._first[path] = min(self._first.get(path, ep["dataset_from_index"]), ep["dataset_from_index"])
        self._files: dict[str, tuple[pq.ParquetFile, np.ndarray]] = {}

    def _file(self, path: str) -> tuple[pq.ParquetFile, np.ndarray]:
        if path not in self._files:
            try:
                pf = pq.ParquetFile(path, memory_map=True)
            except (OSError, pa.ArrowException) as exc:
                raise DatasetError(f"{path}: unreadable data file: {exc}") from None
            sizes = [pf.metadata.row_group(i).num_rows for i in range(pf.metadata.num_row_groups)]
            self._files[path] = (pf, np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64))
        return self._files[path]

    def read(self, path: str, start: int, stop: int, columns: Sequence[str]) -> dict[str, np.ndarray]:
        """Global rows [start, stop) of data file ``path``: the ``columns`` as numpy ((n, k) vectors, (n,))."""
        pf, bounds = self._file(path)
        lo, hi = start - self._first[path], stop - self._first[path]
        if lo < 0 or hi > bounds[-1]:
            raise DatasetError(f"{path}: rows [{start}, {stop}) are not in this file ({bounds[-1]} rows)")
        first = int(np.searchsorted(bounds, lo, side="right") - 1)
        last = int(np.searchsorted(bounds, hi, side="left"))
        try:
            table = pf.read_row_groups(list(range(first, last)), columns=list(columns))
        except (OSError, pa.ArrowException) as exc:
            raise DatasetError(f"{path}: row groups {first}..{last - 1}: {exc}") from None
        table = table.slice(lo - int(bounds[first]), hi - lo)
        return {name: column_to_numpy(table.column(name)) for name in table.column_names}

    def close(self) -> None:
        self._files.clear()


# --------------------------------------------------------------------------------------------- camera frames
def decode_frames(path: Path, times_s: np.ndarray, where: str) -> np.ndarray:
    """(n, 3, H, W) uint8 frames of ``path`` nearest to each time (s, in the file's time line; any order).

    Seeks to the keyframe before the earliest time and decodes forward to the latest (as LeRobot's pyav decoder
    does), so the cost depends on the window and the keyframe interval, not on the file's length.

    Raises:
        DatasetError: unreadable video, or a time more than one frame period away from every decoded frame.
    """
    import av

    times_s = np.asarray(times_s, dtype=np.float64)
    lo, hi = float(times_s.min()), float(times_s.max())
    try:
        with av.open(str(path)) as container:
            stream = container.streams.video[0]
            period = 1.0 / float(stream.average_rate or stream.base_rate or 30)
            if stream.time_base is None:
                raise DatasetError(f"{where}: video {path}: its stream has no time base")
            time_base = float(stream.time_base)
            container.seek(max(0, int(lo / time_base)), stream=stream, backward=True)
            stamps, frames = [], []
            for frame in container.decode(stream):
                if frame.pts is None:
                    continue
                ts = frame.pts * time_base
                if ts >= lo - period:
                    stamps.append(ts)
                    frames.append(frame.to_ndarray(format="rgb24"))
                if ts >= hi:
                    break
    except av.FFmpegError as exc:
        raise DatasetError(f"{where}: video {path}: {exc}") from None
    if not frames:
        raise DatasetError(f"{where}: video {path}: no frame near {lo:.4f} s")
    stamps_arr = np.asarray(stamps)
    nearest = np.abs(stamps_arr[None, :] - times_s[:, None]).argmin(axis=1)
    gap = np.abs(stamps_arr[nearest] - times_s)
    if (gap > period).any():
        raise DatasetError(f"{where}: video {path}: no frame within one period of {times_s[gap.argmax()]:.4f} s")
    return np.stack([frames[k] for k in nearest]).transpose(0, 3, 1, 2).copy()


# --------------------------------------------------------------------------------------------- the dataset
class WamDataset(Dataset):
    """Samples of the batch contract at every frame of a published version (or of some of its episodes).

    Args:
        source: the opened version (:func:`model.data.source.open_pinned`).
        profile: the target controller profile (its capability mask AND per-frame validity make ``uwbc_mask``).
        horizon: H = K * A steps of the manipulation and UWBC chunks.
        normalize: True: state, manipulation and UWBC normalised from the version's statistics (``normalizer``);
            False: physical units (what LeRobot returns; the conformance test).
        episodes: the episode indices to sample (default all; e.g. a held-out split).
        spec: the batch contract (default ``schemas/model/batch.yaml``).
        image_offsets: frame offsets (relative to t, LeRobot clamping) of the camera frames of ``images``.
        cache_episodes: episodes kept in memory per worker.
        native: the no-UWBC ablation (``ablation.wbc_interface: native``): samples also hold ``native_command`` /
            ``native_command_mask``, ``profile``'s native commands of the physical UWBC chunk (export-native's
            mapping), normalised with mean/std over the valid values of these episodes' frames, which are then
            kept in the normaliser (key ``native_command``; a given normaliser that has them is used as is).

    Attributes:
        state_names: names of the ``state`` components (feature names in order).
        manipulation_names: names of the manipulation components.
        profile_mask: (56,) bool capability mask of ``profile`` in this version.
        native_names: the native components' names (``native``), else None.
        normalizer: the :class:`Normalizer` (also when ``normalize`` is False: predictions are denormalised by it).
    """

    def __init__(
        self,
        source: DatasetSource,
        profile: str,
        horizon: int,
        *,
        normalize: bool = True,
        episodes: Sequence[int] | None = None,
        spec: BatchSpec | None = None,
        normalizer: Normalizer | None = None,
        image_offsets: Sequence[int] = (0,),
        cache_episodes: int = DEFAULT_CACHE_EPISODES,
        native: bool = False,
    ):
        self.source = source
        self.profile = profile
        self.spec = spec or load_batch_spec()
        self.offsets = horizon_offsets(horizon, self.spec.action_start_offset)
        self.profile_mask = source.profile_mask(profile)
        self.normalizer = normalizer or Normalizer.from_source(source, self.spec)
        self.normalize = normalize
        self.image_offsets = np.asarray(image_offsets, dtype=np.int64)
        self.cache_episodes = max(1, int(cache_episodes))
        known = {int(e["episode_index"]): e for e in source.episodes}
        chosen = sorted(known) if episodes is None else [int(e) for e in episodes]
        for e in chosen:
            if e not in known:
                raise DatasetError(f"{source.ref}: no episode {e} ({len(known)} episodes)")
        self.episodes = [known[e] for e in chosen]
        self._starts = np.concatenate([[0], np.cumsum([e["length"] for e in self.episodes])]).astype(np.int64)
        self.columns = list(dict.fromkeys(self.spec.columns() + source.uwbc_columns(profile)))
        for key in self.columns:
            if key not in source.features:
                raise DatasetError(f"{source.ref}: the batch contract needs feature {key}, which this version lacks")
        feats = source.features
        self.state_names = [n for k in self.spec.state_features for n in (feats[k].get("names") or [k])]
        self.manipulation_names = list(feats[self.spec.manipulation.feature].get("names") or [])
        self._rows: ParquetRows | None = None
        self._cache: OrderedDict[int, EpisodeArrays] = OrderedDict()
        self.native = bool(native)
        self.native_profile = None
        self.native_names: list[str] | None = None
        if self.native:
            from wbdata.uwbc.profiles import load_profile

            self.native_profile = load_profile(profile)
            self.native_names = [c.name for c in self.native_profile.native]
            if NATIVE_KEY not in self.normalizer.scales:
                self.normalizer = Normalizer(
                    {**self.normalizer.scales, NATIVE_KEY: self._native_scale()}, self.normalizer.state_features
                )
            elif self.normalizer.scales[NATIVE_KEY].width != len(self.native_names):
                raise DatasetError(
                    f"{source.ref}: the normaliser's native_command statistics have "
                    f"{self.normalizer.scales[NATIVE_KEY].width} components, profile '{profile}' "
                    f"{len(self.native_names)}"
                )

    def __getstate__(self) -> dict[str, Any]:  # workers open their own files and cache
        state = dict(self.__dict__)
        state["_rows"], state["_cache"] = None, OrderedDict()
        return state

    def __len__(self) -> int:
        return int(self._starts[-1])

    @property
    def episode_starts(self) -> np.ndarray:
        """(E + 1,) int64: the first sample of each episode, then len(self)."""
        return self._starts

    @property
    def has_images(self) -> bool:
        return bool(self.source.video_keys)

    def locate(self, i: int) -> tuple[int, int]:
        """Sample ``i`` -> (position in ``self.episodes``, frame t in the episode)."""
        if not 0 <= i < len(self):
            raise IndexError(f"sample {i} outside [0, {len(self)})")
        k = int(np.searchsorted(self._starts, i, side="right") - 1)
        return k, int(i - self._starts[k])

    def _physical_arrays(self, k: int) -> EpisodeArrays:
        """Episode ``self.episodes[k]``'s arrays in physical units, read from the files (native commands too when
        ``native``)."""
        ep = self.episodes[k]
        e = int(ep["episode_index"])
        if self._rows is None:
            self._rows = ParquetRows(self.source.episodes)
        cols = self._rows.read(ep["data_file"], ep["dataset_from_index"], ep["dataset_to_index"], self.columns)
        if not (cols["episode_index"] == e).all():
            raise DatasetError(f"{ep['data_file']}: rows of episode {e} hold another episode's frames")
        values, valid, _ = self.source.uwbc_for_profile(cols, self.profile)
        arrays = episode_arrays(cols, (values, valid), self.spec, e, ep["data_file"])
        if self.native:
            native, nvalid = native_commands(arrays.uwbc, arrays.uwbc_valid, self.profile_mask, self.native_profile)
            arrays = dataclasses.replace(arrays, native=native, native_valid=nvalid)
        return arrays

    def _native_scale(self):
        """The native commands' statistics over every frame of ``self.episodes`` (one pass over the files)."""
        chunks = []
        for k in range(len(self.episodes)):
            arrays = self._physical_arrays(k)
            chunks.append((arrays.native, arrays.native_valid))
        flags = np.array([c.from_uwbc.op != "code_map" for c in self.native_profile.native], dtype=bool)
        return native_scale(chunks, flags, self.spec.normalization.min_scale)

    def episode_arrays(self, k: int) -> EpisodeArrays:
        """Episode ``self.episodes[k]``'s arrays (normalised when ``normalize``), from the cache or the files."""
        e = int(self.episodes[k]["episode_index"])
        if e in self._cache:
            self._cache.move_to_end(e)
            return self._cache[e]
        arrays = self._physical_arrays(k)
        if self.normalize:
            arrays = self.normalizer.normalize_episode(arrays, self.spec)
        self._cache[e] = arrays
        while len(self._cache) > self.cache_episodes:
            self._cache.popitem(last=False)
        return arrays

    def __getitem__(self, i: int) -> dict[str, Any]:
        k, t = self.locate(int(i))
        arrays = self.episode_arrays(k)
        sample = sample_at(arrays, t, self.offsets, self.profile_mask, self.source.tasks)
        if self.has_images:
            sample[IMAGES_KEY] = self._images(k, t, arrays.length)
        return sample

    def _images(self, k: int, t: int, length: int) -> np.ndarray:
        """(V, T_img, 3, H, W) uint8 camera frames at ``t + image_offsets`` (clamped into the episode)."""
        e = int(self.episodes[k]["episode_index"])
        rows, _ = window(t, length, self.image_offsets)
        views = []
        for key in self.source.video_keys:
            path, from_s, _ = self.source.video_file(e, key)
            views.append(decode_frames(path, from_s + rows / self.source.fps, f"{self.source.ref} episode {e} {key}"))
        return np.stack(views)


def data_record(dataset: WamDataset) -> dict[str, Any]:
    """JSON-able description of the data a run trains on, for every checkpoint: the pinned version and its content
    hash, the target profile and its mask, the horizon, the episodes, the camera offsets, the state and
    manipulation component names and the normalisation mode (the normaliser's tensors go beside it:
    ``dataset.normalizer.state_dict()``)."""
    chosen = [int(e["episode_index"]) for e in dataset.episodes]
    every = [int(e["episode_index"]) for e in dataset.source.episodes]
    return {
        "dataset": dataset.source.ref,
        "dataset_content_hash": dataset.source.content_hash,
        "dataset_verified": dataset.source.verified,
        "profile": dataset.profile,
        "uwbc_mask": [bool(x) for x in dataset.profile_mask],
        "horizon": int(dataset.offsets.shape[0]),
        "action_start_offset": int(dataset.offsets[0]),
        "episodes": "all" if chosen == every else chosen,
        "normalize": dataset.normalize,
        "normalization_mode": dataset.spec.normalization.mode,
        "image_offsets": [int(o) for o in dataset.image_offsets] if dataset.has_images else [],
        "state_names": list(dataset.state_names),
        "manipulation_names": list(dataset.manipulation_names),
        **({"native_names": list(dataset.native_names or [])} if dataset.native else {}),
    }


def check_data_record(record: Mapping[str, Any], dataset: WamDataset) -> None:
    """Refuse to resume a run on other data than its checkpoint's.

    Raises:
        DatasetError: naming the first entry of :func:`data_record` that differs (a changed version shows as
            ``dataset_content_hash``).
    """
    current = data_record(dataset)
    for key in (
        "dataset",
        "dataset_content_hash",
        *[k for k in current if k not in ("dataset", "dataset_content_hash")],
    ):
        if key == "dataset_verified":
            continue
        if record.get(key) != current[key]:
            raise DatasetError(
                f"the checkpoint was trained on other data: {key} is {_short(record.get(key))} in the checkpoint, "
                f"{_short(current[key])} now ({dataset.source.ref})"
            )


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def collate(samples: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Stack samples into the batch contract: tensors for the arrays (B leading), ``instruction`` a list."""
    keys = TENSOR_KEYS + tuple(k for k in NATIVE_TENSOR_KEYS if k in samples[0])
    batch: dict[str, Any] = {key: torch.from_numpy(np.stack([s[key] for s in samples])) for key in keys}
    batch["instruction"] = [s["instruction"] for s in samples]
    if IMAGES_KEY in samples[0]:
        batch[IMAGES_KEY] = torch.from_numpy(np.stack([s[IMAGES_KEY] for s in samples]))
    return batch


# --------------------------------------------------------------------------------------------- the order
def epoch_order(
    num_items: int,
    seed: int,
    epoch: int,
    shuffle: bool = True,
    group_starts: np.ndarray | None = None,
    episodes_per_group: int | None = None,
) -> np.ndarray:
    """(num_items,) int64: the sample order of ``epoch``, drawn from ``default_rng([seed, epoch])``.

    Without groups: a uniform permutation. With ``group_starts`` ((E + 1,) first sample of each episode, then
    num_items) and ``episodes_per_group`` G: the episodes are permuted and taken G at a time; the frames of each
    group of G episodes are permuted among themselves. Every frame still comes once per epoch, but the loader reads
    each episode once per group instead of once per sample (a cache of G episodes suffices).
    """
    if not shuffle:
        return np.arange(num_items, dtype=np.int64)
    rng = np.random.default_rng([int(seed), int(epoch)])
    if group_starts is None or episodes_per_group is None:
        return rng.permutation(num_items).astype(np.int64)
    starts = np.asarray(group_starts, dtype=np.int64)
    if starts[0] != 0 or starts[-1] != num_items or (np.diff(starts) < 0).any():
        raise ValueError(f"group_starts must rise from 0 to num_items ({num_items})")
    episodes = rng.permutation(len(starts) - 1)
    parts = []
    for g in range(0, len(episodes), int(episodes_per_group)):
        frames = np.concatenate([np.arange(starts[e], starts[e + 1]) for e in episodes[g : g + episodes_per_group]])
        parts.append(rng.permutation(frames))
    return np.concatenate(parts).astype(np.int64)


class ResumableSampler(Sampler[int]):
    """An endless, seeded stream of epochs (:func:`epoch_order`); rank ``rank`` of ``world_size`` takes every
    ``world_size``-th position of the global stream (DDP).

    State: ``epoch`` and ``position`` (global, in [0, num_items)) of the next sample the stream yields.
    """

    def __init__(
        self,
        num_items: int,
        seed: int,
        *,
        shuffle: bool = True,
        rank: int = 0,
        world_size: int = 1,
        epoch: int = 0,
        position: int = 0,
        group_starts: np.ndarray | None = None,
        episodes_per_group: int | None = None,
    ):
        if num_items < 1:
            raise ValueError("a sampler needs at least one item")
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} outside world size {world_size}")
        if episodes_per_group is not None and episodes_per_group < 1:
            raise ValueError(f"episodes_per_group must be >= 1, found {episodes_per_group}")
        self.num_items, self.seed, self.shuffle = int(num_items), int(seed), bool(shuffle)
        self.rank, self.world_size = int(rank), int(world_size)
        self.epoch, self.position = int(epoch), int(position)
        self.group_starts, self.episodes_per_group = group_starts, episodes_per_group

    def state_dict(self) -> dict[str, int]:
        return {"seed": self.seed, "epoch": self.epoch, "position": self.position, "num_items": self.num_items}

    def load_state_dict(self, state: Mapping[str, int]) -> None:
        if int(state["num_items"]) != self.num_items or int(state["seed"]) != self.seed:
            raise ValueError(
                f"sampler state of {state['num_items']} items, seed {state['seed']}: this sampler has "
                f"{self.num_items} items, seed {self.seed} (another dataset or seed)"
            )
        self.epoch, self.position = int(state["epoch"]), int(state["position"])

    def order(self, epoch: int) -> np.ndarray:
        return epoch_order(self.num_items, self.seed, epoch, self.shuffle, self.group_starts, self.episodes_per_group)

    def __iter__(self) -> Iterator[int]:
        while True:
            order = self.order(self.epoch)
            while self.position < self.num_items:
                global_pos = self.epoch * self.num_items + self.position
                self.position += 1
                if global_pos % self.world_size == self.rank:
                    yield int(order[self.position - 1])
            self.epoch, self.position = self.epoch + 1, 0


class BatchStream:
    """Endless batches of a :class:`WamDataset` through a torch ``DataLoader``, resumable at the batch.

    Args:
        dataset: the samples.
        batch_size: samples per batch per rank (the global batch is ``batch_size * world_size``).
        seed: the order's seed.
        num_workers: DataLoader worker processes (0: in this process). Samples are deterministic, so the batches do
            not depend on it.
        state: a :meth:`state_dict` to resume from (``epoch``, ``position``: the next global sample to consume).
        episodes_per_group: shuffle within groups of this many episodes (:func:`epoch_order`; the dataset's
            episode cache is raised to twice that, per worker); None: a uniform permutation of all frames (each
            sample then reads its episode's row group unless cached: slow on large versions).
    """

    def __init__(
        self,
        dataset: WamDataset,
        batch_size: int,
        seed: int,
        *,
        num_workers: int = 0,
        shuffle: bool = True,
        rank: int = 0,
        world_size: int = 1,
        state: Mapping[str, int] | None = None,
        prefetch_factor: int = 2,
        episodes_per_group: int | None = DEFAULT_EPISODES_PER_GROUP,
    ):
        self.dataset, self.batch_size, self.seed = dataset, int(batch_size), int(seed)
        self.num_workers, self.shuffle, self.prefetch_factor = int(num_workers), bool(shuffle), int(prefetch_factor)
        self.rank, self.world_size = int(rank), int(world_size)
        self.episodes_per_group = episodes_per_group
        if episodes_per_group is not None:
            dataset.cache_episodes = max(dataset.cache_episodes, 2 * int(episodes_per_group))
        self._consumed = self._sampler().state_dict()
        if state is not None:
            sampler = self._sampler()
            sampler.load_state_dict(state)
            self._consumed = sampler.state_dict()

    def _sampler(self) -> ResumableSampler:
        return ResumableSampler(
            len(self.dataset),
            self.seed,
            shuffle=self.shuffle,
            rank=self.rank,
            world_size=self.world_size,
            group_starts=self.dataset.episode_starts,
            episodes_per_group=self.episodes_per_group,
        )

    def state_dict(self) -> dict[str, int]:
        """Where the next batch starts (only batches already handed out count)."""
        return dict(self._consumed)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        sampler = self._sampler()
        sampler.load_state_dict(self._consumed)
        loader = DataLoader(
            self.dataset,
            batch_size=self.batch_size,
            sampler=sampler,
            num_workers=self.num_workers,
            collate_fn=collate,
            prefetch_factor=self.prefetch_factor if self.num_workers else None,
            persistent_workers=False,
        )
        step = self.batch_size * self.world_size
        n = len(self.dataset)
        for batch in loader:
            total = self._consumed["epoch"] * n + self._consumed["position"] + step
            self._consumed = {**self._consumed, "epoch": total // n, "position": total % n}
            yield batch
