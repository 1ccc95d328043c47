"""A training sample at conditioning frame t, per the batch contract (``schemas/model/batch.yaml``).

A sample holds the observation at t (``state``: the state features concatenated; ``instruction``: the frame's task
string), the future chunks of the manipulation and UWBC streams over the horizon of H = K * A steps, their masks,
``is_pad`` and the gate g_t. The horizon follows LeRobot's ``delta_timestamps`` semantics exactly: step j reads frame
``t + offset_j`` of the same episode, clamped into the episode, and ``is_pad[j]`` is True where it had to be
clamped (``lerobot.datasets.dataset_reader._get_query_indices``). :func:`delta_timestamps` gives the LeRobot
``delta_timestamps`` that select the same rows (tests/model/data/test_lerobot_samples.py holds the two equal).

Everything here is a pure function of numpy arrays of one episode (``EpisodeArrays``); the parquet reading lives
in model/data/loader.py and the statistics in model/data/normalize.py.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pydantic

from wbdata.schema import Contract, load_contract

BATCH_SPEC_PATH = "model/batch.yaml"
BATCH_SPEC_KIND = "wbdata.model.batch"
EPISODE_INDEX = "episode_index"
FRAME_INDEX = "frame_index"
TASK_INDEX = "task_index"


class StreamFeatures(Contract):
    """A published stream and its per-component validity feature."""

    feature: str
    valid: str


class NormalizationSettings(Contract):
    """How normalisable components are scaled (see schemas/model/batch.yaml)."""

    mode: Literal["mean_std", "min_max"]
    min_scale: pydantic.PositiveFloat


class BatchSpec(Contract):
    """``schemas/model/batch.yaml``: which published features make each batch entry."""

    state_features: list[str]
    manipulation: StreamFeatures
    uwbc: StreamFeatures
    gate: StreamFeatures
    normalization: NormalizationSettings
    action_start_offset: pydantic.NonNegativeInt

    def columns(self) -> list[str]:
        """The data columns a sample reads, besides the UWBC ones (which depend on the profile)."""
        return [
            *self.state_features,
            self.manipulation.feature,
            self.manipulation.valid,
            self.gate.feature,
            self.gate.valid,
            TASK_INDEX,
            FRAME_INDEX,
            EPISODE_INDEX,
        ]


@lru_cache(maxsize=4)
def _load_batch_spec(path: str) -> BatchSpec:
    return load_contract(BatchSpec, path, kind=BATCH_SPEC_KIND)


def load_batch_spec(path: str | Path = BATCH_SPEC_PATH) -> BatchSpec:
    """The batch contract (default: the packaged ``schemas/model/batch.yaml``); SchemaError names file and key."""
    return _load_batch_spec(str(path))


def horizon_offsets(horizon: int, start: int = 0) -> np.ndarray:
    """(H,) int64 frame offsets of the horizon steps: ``start, start + 1, ..., start + H - 1``."""
    if horizon < 1:
        raise ValueError(f"horizon must be >= 1, found {horizon}")
    return np.arange(start, start + horizon, dtype=np.int64)


def window(t: int, length: int, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LeRobot's window: rows ``clip(t + offsets, 0, length - 1)`` of an episode of ``length`` frames and
    ``is_pad = (t + offsets < 0) | (t + offsets >= length)``. Returns ((H,) int64 rows, (H,) bool is_pad)."""
    if not 0 <= t < length:
        raise IndexError(f"frame {t} outside an episode of {length} frames")
    wanted = t + np.asarray(offsets, dtype=np.int64)
    # np.minimum/np.maximum rather than np.clip: the same rows, ~4x less overhead on these small arrays
    return np.minimum(np.maximum(wanted, 0), length - 1), (wanted < 0) | (wanted >= length)


def delta_timestamps(spec: BatchSpec, offsets: np.ndarray, fps: int) -> dict[str, list[float]]:
    """The LeRobot ``delta_timestamps`` (seconds) whose windows equal our horizon rows for the streamed features
    (values and validity of manipulation, UWBC and the residual columns); LeRobot rounds ``d * fps`` back to the
    offsets."""
    deltas = [float(o) / fps for o in np.asarray(offsets)]
    keys = [spec.manipulation.feature, spec.manipulation.valid, spec.uwbc.feature, spec.uwbc.valid]
    return {key: list(deltas) for key in keys}


@dataclass(frozen=True)
class EpisodeArrays:
    """One episode's per-frame arrays that samples are cut from (physical units, or normalised).

    Attributes (T = frames of the episode):
        episode_index: the episode.
        state: (T, D_state) float32, the state features concatenated.
        manipulation: (T, D_m) float32; manipulation_valid: (T, D_m) bool.
        uwbc: (T, 56) float32 of the target profile; uwbc_valid: (T, 56) bool (per-frame validity).
        gate: (T,) float32 g in [0, 1], 0 where invalid.
        task_index, frame_index: (T,) int64.
        native, native_valid: only for the no-UWBC ablation (``ablation.wbc_interface: native``): (T, N) float32
            the target profile's native commands of the physical UWBC (:func:`native_commands`), exactly 0 where
            ``native_valid`` (T, N) bool is False; None otherwise.
    """

    episode_index: int
    state: np.ndarray
    manipulation: np.ndarray
    manipulation_valid: np.ndarray
    uwbc: np.ndarray
    uwbc_valid: np.ndarray
    gate: np.ndarray
    task_index: np.ndarray
    frame_index: np.ndarray
    native: np.ndarray | None = None
    native_valid: np.ndarray | None = None

    @property
    def length(self) -> int:
        return int(self.frame_index.shape[0])


def _as_2d(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x)
    return x[:, None] if x.ndim == 1 else x


def episode_arrays(
    columns: Mapping[str, np.ndarray],
    uwbc: tuple[np.ndarray, np.ndarray],
    spec: BatchSpec,
    episode_index: int,
    where: str,
) -> EpisodeArrays:
    """Assemble :class:`EpisodeArrays` from an episode's columns (``spec.columns()``) and the target profile's
    (T, 56) UWBC values and validity (``DatasetSource.uwbc_for_profile``).

    Raises:
        ValueError: a column is missing or its length differs (names ``where``, the episode and the column).
    """
    length = int(np.asarray(columns[FRAME_INDEX]).shape[0])
    for key in spec.columns():
        if key not in columns:
            raise ValueError(f"{where}: episode {episode_index}: column {key} is missing")
        if np.asarray(columns[key]).shape[0] != length:
            raise ValueError(
                f"{where}: episode {episode_index}: column {key} has {len(columns[key])} rows, not {length}"
            )
    state = np.concatenate([_as_2d(columns[k]).astype(np.float32) for k in spec.state_features], axis=1)
    gate = np.asarray(columns[spec.gate.feature], dtype=np.float32).reshape(length)
    gate_valid = np.asarray(columns[spec.gate.valid], dtype=bool).reshape(length) & np.isfinite(gate)
    values, valid = uwbc
    return EpisodeArrays(
        episode_index=episode_index,
        state=state,
        manipulation=_as_2d(columns[spec.manipulation.feature]).astype(np.float32),
        manipulation_valid=_as_2d(columns[spec.manipulation.valid]).astype(bool),
        uwbc=np.asarray(values, dtype=np.float32),
        uwbc_valid=np.asarray(valid, dtype=bool),
        gate=np.where(gate_valid, np.clip(np.nan_to_num(gate), 0.0, 1.0), 0.0).astype(np.float32),
        task_index=np.asarray(columns[TASK_INDEX], dtype=np.int64).reshape(length),
        frame_index=np.asarray(columns[FRAME_INDEX], dtype=np.int64).reshape(length),
    )


def native_commands(
    uwbc: np.ndarray, uwbc_valid: np.ndarray, profile_mask: np.ndarray, profile: Any
) -> tuple[np.ndarray, np.ndarray]:
    """The no-UWBC ablation's per-frame WBC target: (T, 56) physical UWBC values and validity -> ((T, N) float32
    native commands of ``profile`` (a wbdata.uwbc.profiles.Profile), exactly 0 where invalid; (T, N) bool valid).

    The mapping is ``wbdata export-native``'s (wbdata.uwbc.native.uwbc_to_native / native_valid) on the validity
    ``uwbc_valid AND profile_mask``; a component is also invalid where the mapping gives a non-finite value.
    Both are row-wise, so a horizon window of the result equals the mapping of that window of the UWBC.
    """
    from wbdata.uwbc.native import native_valid, uwbc_to_native

    valid = np.asarray(uwbc_valid, dtype=bool) & np.asarray(profile_mask, dtype=bool)[None, :]
    with np.errstate(invalid="ignore"):
        native = uwbc_to_native(np.asarray(uwbc, dtype=np.float64), profile, valid)
    nvalid = native_valid(valid, profile) & np.isfinite(native)
    return np.where(nvalid, native, 0.0).astype(np.float32), nvalid


def sample_at(
    arrays: EpisodeArrays, t: int, offsets: np.ndarray, profile_mask: np.ndarray, tasks: Sequence[str]
) -> dict[str, Any]:
    """The sample at frame ``t`` (0-based in the episode) of the batch contract, as numpy.

    Returns: ``state`` (D_state,), ``manipulation`` (H, D_m), ``manipulation_mask`` (H, D_m) = valid AND NOT
    is_pad, ``uwbc`` (H, 56) exactly 0 where masked, ``uwbc_mask`` (H, 56) = profile_mask AND valid AND NOT is_pad,
    ``is_pad`` (H,), ``gate`` () float32, ``instruction`` str, ``episode_index`` and ``frame_index`` int64; with
    native commands in ``arrays`` (the no-UWBC ablation) also ``native_command`` (H, N) float32, exactly 0 where
    masked, and ``native_command_mask`` (H, N) = native_valid AND NOT is_pad.
    """
    rows, is_pad = window(t, arrays.length, offsets)
    live = ~is_pad[:, None]
    manipulation_mask = arrays.manipulation_valid[rows] & live
    uwbc_mask = arrays.uwbc_valid[rows] & np.asarray(profile_mask, dtype=bool)[None, :] & live
    uwbc = np.where(uwbc_mask, arrays.uwbc[rows], np.float32(0.0)).astype(np.float32)
    out = {
        "state": arrays.state[t],
        "manipulation": arrays.manipulation[rows],
        "manipulation_mask": manipulation_mask,
        "uwbc": uwbc,
        "uwbc_mask": uwbc_mask,
        "is_pad": is_pad,
        "gate": np.float32(arrays.gate[t]),
        "instruction": str(tasks[int(arrays.task_index[t])]),
        "episode_index": np.int64(arrays.episode_index),
        "frame_index": np.int64(arrays.frame_index[t]),
    }
    if arrays.native is not None and arrays.native_valid is not None:
        native_mask = arrays.native_valid[rows] & live
        out["native_command"] = np.where(native_mask, arrays.native[rows], np.float32(0.0)).astype(np.float32)
        out["native_command_mask"] = native_mask
    return out


def video_frame_offsets(horizon: int, num_frames: int) -> np.ndarray:
    """(num_frames,) int64 frame offsets of the camera frames of a sample: the frame at t, then ``num_frames - 1``
    frames evenly over the horizon, ending at ``t + horizon`` (DreamZero: 33 frames over 96 actions, every 3rd).
    For a Wan-VAE model ``num_frames = 1 + 4 * K * latent_frames_per_block``.

    Raises:
        ValueError: fewer than one frame, or more future frames than horizon steps.
    """
    if num_frames < 1:
        raise ValueError(f"num_frames must be >= 1, found {num_frames}")
    if num_frames == 1:
        return np.zeros(1, dtype=np.int64)
    if num_frames - 1 > horizon:
        raise ValueError(f"{num_frames - 1} future camera frames over a horizon of {horizon} steps")
    return np.rint(np.linspace(0, horizon, num_frames)).astype(np.int64)
