"""Normalisation of the batch streams from a published version's statistics, and its inverse for predictions.

Per feature, each component is either normalised, ``y = (x - offset) / scale``, or passed through unchanged:
only the components the version's statistics mark normalisable are scaled (meta/uwbc.json
``normalization.features[key].components[i].normalize``: binary, categorical and unassigned UWBC slots and
components without a valid frame are not; features not listed there are continuous). ``mean_std`` takes offset =
mean, scale = std; ``min_max`` maps [min, max] to [-1, 1] (offset = (min + max) / 2, scale = (max - min) / 2), both
from meta/stats.json (statistics over valid frames only). A scale below ``min_scale`` (a constant component) is
replaced by 1: the component is only shifted, never blown up.

:meth:`Normalizer.state_dict` is a flat dict of tensors (``<feature>/offset``, ``/scale``, ``/normalize``) that a
checkpoint stores beside the weights; :meth:`Normalizer.from_state_dict` rebuilds it at inference, and
:meth:`Normalizer.denormalize` turns predictions back into physical units.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from model.data.samples import BatchSpec, EpisodeArrays
from model.data.source import DatasetSource

KEY_SEPARATOR = "/"
#: The normaliser's key of the no-UWBC ablation's native commands (statistics computed from the training frames,
#: :func:`native_scale`, not read from meta/stats.json).
NATIVE_KEY = "native_command"


@dataclass(frozen=True)
class FeatureScale:
    """One feature's per-component normalisation: (k,) float32 offset and scale, (k,) bool normalize."""

    offset: np.ndarray
    scale: np.ndarray
    normalize: np.ndarray

    @property
    def width(self) -> int:
        return int(self.offset.shape[0])


def feature_scale(
    stats: Mapping[str, Any], flags: np.ndarray, mode: str, min_scale: float, key: str = "<feature>"
) -> FeatureScale:
    """A :class:`FeatureScale` from one feature's stats.json entry and its (k,) normalisable flags.

    Raises:
        ValueError: a statistic is missing, of the wrong width or not finite where it is used (names ``key``).
    """
    width = int(np.asarray(flags).shape[0])

    def stat(name: str) -> np.ndarray:
        if name not in stats:
            raise ValueError(f"meta/stats.json: {key}: no '{name}' statistic")
        value = np.asarray(stats[name], dtype=np.float64).reshape(-1)
        if value.shape[0] != width:
            raise ValueError(f"meta/stats.json: {key}.{name} has {value.shape[0]} components, expected {width}")
        return value

    flags = np.asarray(flags, dtype=bool)
    if mode == "mean_std":
        offset, scale = stat("mean"), stat("std")
    elif mode == "min_max":
        lo, hi = stat("min"), stat("max")
        offset, scale = (lo + hi) / 2, (hi - lo) / 2
    else:
        raise ValueError(f"normalisation mode '{mode}': expected mean_std or min_max")
    bad = flags & ~(np.isfinite(offset) & np.isfinite(scale))
    if bad.any():
        raise ValueError(f"meta/stats.json: {key}: non-finite statistics at component {int(np.argmax(bad))}")
    scale = np.where(np.abs(scale) < min_scale, 1.0, scale)
    offset = np.where(flags, offset, 0.0)
    scale = np.where(flags, scale, 1.0)
    return FeatureScale(offset.astype(np.float32), scale.astype(np.float32), flags)


def native_scale(chunks: list[tuple[np.ndarray, np.ndarray]], flags: np.ndarray, min_scale: float) -> FeatureScale:
    """The native commands' :class:`FeatureScale` (mean_std) over the training frames.

    Args:
        chunks: per episode ((T, N) native values, (T, N) bool valid), from model.data.samples.native_commands.
        flags: (N,) bool components to normalise (False: categorical ``code_map`` components, passed through).
        min_scale: a std below it (a constant component) is replaced by 1: the component is only shifted.

    Mean and std are over the valid values of each component (float64); a component without a valid frame is not
    normalised.
    """
    flags = np.asarray(flags, dtype=bool)
    width = int(flags.shape[0])
    total, sq, count = np.zeros(width), np.zeros(width), np.zeros(width)
    for values, valid in chunks:
        x = np.where(valid, np.asarray(values, dtype=np.float64), 0.0)
        total += x.sum(axis=0)
        sq += (x * x).sum(axis=0)
        count += np.asarray(valid, dtype=bool).sum(axis=0)
    seen = count > 0
    mean = np.where(seen, total / np.maximum(count, 1), 0.0)
    std = np.sqrt(np.maximum(np.where(seen, sq / np.maximum(count, 1) - mean * mean, 0.0), 0.0))
    normalize = flags & seen
    scale = np.where(std < min_scale, 1.0, std)
    offset = np.where(normalize, mean, 0.0)
    scale = np.where(normalize, scale, 1.0)
    return FeatureScale(offset.astype(np.float32), scale.astype(np.float32), normalize)


def _apply(x: Any, offset: np.ndarray, scale: np.ndarray, flags: np.ndarray, inverse: bool) -> Any:
    if isinstance(x, torch.Tensor):
        o = torch.as_tensor(offset, dtype=x.dtype, device=x.device)
        s = torch.as_tensor(scale, dtype=x.dtype, device=x.device)
        f = torch.as_tensor(flags, device=x.device)
        y = x * s + o if inverse else (x - o) / s
        return torch.where(f, y, x)
    x = np.asarray(x)
    y = x * scale + offset if inverse else (x - offset) / scale
    return np.where(flags, y, x).astype(x.dtype, copy=False)


class Normalizer:
    """Normalisation of the state features, the manipulation stream and the UWBC stream of one dataset version.

    Attributes:
        scales: feature key -> :class:`FeatureScale`.
        state_features: the state features in ``state`` order (their widths give the state's slices).
    """

    def __init__(self, scales: Mapping[str, FeatureScale], state_features: tuple[str, ...]):
        missing = [k for k in state_features if k not in scales]
        if missing:
            raise ValueError(f"normaliser: no scale for state feature {missing[0]}")
        self.scales = dict(scales)
        self.state_features = tuple(state_features)

    @classmethod
    def from_source(cls, source: DatasetSource, spec: BatchSpec) -> Normalizer:
        """From the version's meta/stats.json and meta/uwbc.json normalisation table."""
        keys = [*spec.state_features, spec.manipulation.feature, spec.uwbc.feature]
        scales = {}
        for key in keys:
            if key not in source.stats:
                raise ValueError(f"{source.ref}: meta/stats.json has no statistics of {key}")
            width = int(source.features[key]["shape"][0])
            flags = source.normalization_flags(key, width)
            scales[key] = feature_scale(
                source.stats[key], flags, spec.normalization.mode, spec.normalization.min_scale, f"{source.ref}: {key}"
            )
        return cls(scales, tuple(spec.state_features))

    def normalize(self, key: str, x: Any) -> Any:
        """(..., k) physical values of feature ``key`` -> normalised (numpy or torch, same type and dtype)."""
        s = self.scales[key]
        return _apply(x, s.offset, s.scale, s.normalize, inverse=False)

    def denormalize(self, key: str, y: Any) -> Any:
        """(..., k) normalised values of ``key`` -> physical units (the exact inverse of :meth:`normalize`)."""
        s = self.scales[key]
        return _apply(y, s.offset, s.scale, s.normalize, inverse=True)

    def to_physical(self, key: str, y: Any, mask: Any = None) -> Any:
        """A prediction of ``key`` in physical units: :meth:`denormalize`, then exactly 0 where ``mask`` (same
        shape, bool) is False (a UWBC prediction then carries only the target controller's active fields)."""
        x = self.denormalize(key, y)
        if mask is None:
            return x
        if isinstance(x, torch.Tensor):
            return torch.where(torch.as_tensor(mask, device=x.device), x, torch.zeros((), dtype=x.dtype))
        return np.where(np.asarray(mask, dtype=bool), x, np.zeros((), dtype=x.dtype))

    def _state_scale(self) -> FeatureScale:
        parts = [self.scales[k] for k in self.state_features]
        return FeatureScale(
            np.concatenate([p.offset for p in parts]),
            np.concatenate([p.scale for p in parts]),
            np.concatenate([p.normalize for p in parts]),
        )

    @property
    def state_dim(self) -> int:
        return sum(self.scales[k].width for k in self.state_features)

    def normalize_state(self, x: Any) -> Any:
        s = self._state_scale()
        return _apply(x, s.offset, s.scale, s.normalize, inverse=False)

    def denormalize_state(self, y: Any) -> Any:
        s = self._state_scale()
        return _apply(y, s.offset, s.scale, s.normalize, inverse=True)

    def normalize_episode(self, arrays: EpisodeArrays, spec: BatchSpec) -> EpisodeArrays:
        """An episode's arrays with state, manipulation and UWBC normalised (validity, gate, indices unchanged);
        native commands too when the episode has them (exactly 0 kept where invalid).

        Raises:
            ValueError: the episode has native commands but the normaliser no ``native_command`` statistics.
        """
        native = arrays.native
        if native is not None:
            if NATIVE_KEY not in self.scales:
                raise ValueError("normaliser: no native_command statistics (the no-UWBC ablation computes them)")
            native = np.where(arrays.native_valid, self.normalize(NATIVE_KEY, native), np.float32(0.0))
            native = native.astype(np.float32)
        return dataclasses.replace(
            arrays,
            state=self.normalize_state(arrays.state),
            manipulation=self.normalize(spec.manipulation.feature, arrays.manipulation),
            uwbc=self.normalize(spec.uwbc.feature, arrays.uwbc),
            native=native,
        )

    def state_dict(self) -> dict[str, torch.Tensor]:
        """Flat ``{"<feature>/offset" | "/scale" | "/normalize": tensor}`` plus ``state_features/<i>/<feature>``
        order markers (empty tensors); safetensors-compatible."""
        out: dict[str, torch.Tensor] = {}
        for key, s in self.scales.items():
            out[f"{key}{KEY_SEPARATOR}offset"] = torch.from_numpy(s.offset.copy())
            out[f"{key}{KEY_SEPARATOR}scale"] = torch.from_numpy(s.scale.copy())
            out[f"{key}{KEY_SEPARATOR}normalize"] = torch.from_numpy(s.normalize.copy())
        for i, key in enumerate(self.state_features):
            out[f"state_features{KEY_SEPARATOR}{i:03d}{KEY_SEPARATOR}{key}"] = torch.zeros(0)
        return out

    @classmethod
    def from_state_dict(cls, state: Mapping[str, torch.Tensor]) -> Normalizer:
        """The inverse of :meth:`state_dict`."""
        order = sorted(k for k in state if k.startswith(f"state_features{KEY_SEPARATOR}"))
        state_features = tuple(k.split(KEY_SEPARATOR, 2)[2] for k in order)
        keys = sorted({k.rsplit(KEY_SEPARATOR, 1)[0] for k in state if k not in order})
        scales = {}
        for key in keys:
            scales[key] = FeatureScale(
                state[f"{key}{KEY_SEPARATOR}offset"].numpy().astype(np.float32),
                state[f"{key}{KEY_SEPARATOR}scale"].numpy().astype(np.float32),
                state[f"{key}{KEY_SEPARATOR}normalize"].numpy().astype(bool),
            )
        return cls(scales, state_features)
