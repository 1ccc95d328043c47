"""The voxelised manipulability map of the coordination gate (UWBC spec "Coordination gate g(t)", step 3).

For each arm, configurations are sampled uniformly within the joint limits; each sample's wrist position (torso
frame) is binned into a cubic voxel (Vahrenkamp et al. 2012) and, for pose-aware maps (``orientation_bins > 1``, the
paper's "end-effector pose voxel"), into one of ``orientation_bins`` bins of an end-effector axis. Per cell the map
keeps the matrices C^-1 (6 float32 each, ``C = J Qdot^2 J^T + lambda^2 I``) of up to ``samples_per_voxel`` of the
cell's samples (stored compactly, grouped by cell). At runtime c_ref along the actual task direction d is exact over those samples:
``c_ref(d) = max_k (d^T C_k^-1 d)^(-1/2)`` (m/s), one (K x 6) product per frame, vectorised over frames.

Which samples a full cell keeps (:func:`select_samples`): first those that are the cell's maximum along at least
one of ``probe_directions`` directions, then the longest-reaching others. A cell with at most ``samples_per_voxel``
samples keeps them all, so its c_ref is the maximum over all of its samples along any direction.

Positions outside the map: a wrist position in a voxel that no sample reached (outside the grid, or an empty voxel
inside it) has no reference; :meth:`GateMap.lookup` returns NaN there, and the gate (``gate.py``) sets that arm's
gate to 0 and reports ``reference_valid = False``.

The map is built once per robot model and parameter set and cached on disk (pickle-free npz, atomic write) under a
key = sha256 of (map format, map algorithm version, ``model_hash`` of the robot description, the ``map`` section of
the parameters). Parameters come from ``schemas/uwbc/gate.yaml``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from wbdata.errors import SchemaError, WbdataError
from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.robot.description import RobotDescription, g1, model_hash
from wbdata.schema import load_schema, schemas_root
from wbdata.uwbc.arm_kinematics import (
    ARMS,
    BLOCK_CONFIGURATIONS,
    ArmChain,
    arm_chains,
    arm_kinematics_components,
    inverse_entries,
    quadratic_weights,
    velocity_capability,
)

SCHEMA_FILE = "uwbc/gate.yaml"
SCHEMA_KIND = "wbdata.uwbc_gate"
#: 2: map keys orientation_bins, orientation_axis, samples_per_voxel, probe_directions replace direction_set and
#: num_directions.
SCHEMA_VERSION = 2
#: File format of a cached map.
MAP_FORMAT = "wbdata.uwbc_gate_map"
#: 2: per voxel the kept samples' C^-1 (exact c_ref along any direction) instead of maxima along 64 directions;
#: optional orientation bins.
MAP_FORMAT_VERSION = 2
#: Bump when the map computation changes (sampling, binning, c, sample selection): old cache entries then stop
#: matching.
MAP_ALGORITHM_VERSION = 2
#: Axes of the end-effector frame that pose-aware voxels may bin (x of <arm>_wrist_yaw_link points along the hand).
ORIENTATION_AXES = ("x", "y", "z")
CACHE_ENV = "WBDATA_CACHE"
CACHE_SUBDIR = "gate_maps"


class GateMapError(WbdataError):
    """A gate map file is unreadable or does not match what was asked for, or a map is used with other parameters."""


# ----------------------------------------------------------------------------------------------------- parameters

#: Section of schemas/uwbc/gate.yaml -> its keys (= GateParams fields). The "map" section forms the cache key.
SECTIONS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "map": (
            "voxel_size_m",
            "orientation_bins",
            "orientation_axis",
            "num_samples",
            "samples_per_voxel",
            "probe_directions",
            "damping_lambda_m_s",
            "seed",
        ),
        "gate": ("epsilon_m_s", "min_speed_m_s", "hold_frames"),
        "build": ("batch_samples",),
    }
)


@dataclass(frozen=True)
class GateParams:
    """Parameters of the gate and its map; meaning and units of each field in ``schemas/uwbc/gate.yaml``.

    Construct with :meth:`defaults` (the packaged file), :meth:`from_mapping` (a file's mapping) or
    :meth:`with_overrides`; every construction is validated (:class:`~wbdata.errors.SchemaError` naming
    ``section.key``).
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
        def fail(name: str, reason: str) -> SchemaError:
            return SchemaError(self.source, f"{_section_of(name)}.{name}", reason)

        for name in ("voxel_size_m", "damping_lambda_m_s", "epsilon_m_s", "min_speed_m_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise fail(name, f"expected a finite number, found {value!r}")
            if value < 0 or (value == 0 and name != "min_speed_m_s"):
                raise fail(name, f"expected {'>= 0' if name == 'min_speed_m_s' else '> 0'}, found {value!r}")
            object.__setattr__(self, name, float(value))
        for name, minimum in (
            ("orientation_bins", 1),
            ("num_samples", 1),
            ("samples_per_voxel", 1),
            ("probe_directions", 3),
            ("seed", 0),
            ("hold_frames", 0),
            ("batch_samples", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
                raise fail(name, f"expected an integer >= {minimum}, found {value!r}")
            object.__setattr__(self, name, int(value))
        if self.orientation_axis not in ORIENTATION_AXES:
            raise fail(
                "orientation_axis", f"expected one of {', '.join(ORIENTATION_AXES)}, found {self.orientation_axis!r}"
            )

    @property
    def pose_aware(self) -> bool:
        """True when voxels bin the end-effector orientation too (``orientation_bins > 1``)."""
        return self.orientation_bins > 1

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "gate params") -> "GateParams":
        """From a mapping laid out like ``schemas/uwbc/gate.yaml`` (sections map / gate / build; ``schema`` and
        ``version`` keys are ignored here). Missing or unknown keys raise SchemaError naming them."""
        source = str(source)
        if not isinstance(data, Mapping):
            raise SchemaError(source, "<root>", f"expected a mapping, found {type(data).__name__}")
        values: dict[str, Any] = {}
        unknown = sorted(set(data) - set(SECTIONS) - {"schema", "version"}, key=str)
        if unknown:
            raise SchemaError(source, str(unknown[0]), f"unknown key (sections: {', '.join(SECTIONS)})")
        for section, keys in SECTIONS.items():
            if section not in data:
                raise SchemaError(source, section, "missing")
            block = data[section]
            if not isinstance(block, Mapping):
                raise SchemaError(source, section, f"expected a mapping, found {type(block).__name__}")
            for key in keys:
                if key not in block:
                    raise SchemaError(source, f"{section}.{key}", "missing")
                values[key] = block[key]
            extra = sorted(set(block) - set(keys), key=str)
            if extra:
                raise SchemaError(source, f"{section}.{extra[0]}", f"unknown key (known: {', '.join(keys)})")
        return cls(**values, source=source)

    @classmethod
    def defaults(cls) -> "GateParams":
        """The packaged defaults, ``schemas/uwbc/gate.yaml``."""
        return cls.from_mapping(
            load_schema(SCHEMA_FILE, SCHEMA_KIND, max_version=SCHEMA_VERSION), schemas_root() / SCHEMA_FILE
        )

    def with_overrides(self, **overrides: Any) -> "GateParams":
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


def _section_of(name: str) -> str:
    return next(section for section, keys in SECTIONS.items() if name in keys)


# ----------------------------------------------------------------------------------------------- direction sets


def fibonacci_directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors of a Fibonacci sphere (near-uniform; z from 1 - 1/count down to -1 + 1/count)."""
    i = np.arange(count, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / count
    radius = np.sqrt(1.0 - z * z)
    azimuth = i * np.pi * (3.0 - np.sqrt(5.0))  # the golden angle
    return np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z], axis=1)


def hemisphere_directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors of a Fibonacci hemisphere (z > 0): near-uniform over directions up to sign, which is
    all a quadratic form d^T A d can tell apart."""
    i = np.arange(count, dtype=np.float64)
    z = 1.0 - (i + 0.5) / count
    radius = np.sqrt(1.0 - z * z)
    azimuth = i * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z], axis=1)


def orientation_directions(params: GateParams) -> np.ndarray:
    """(orientation_bins, 3) the bin centres of the end-effector axis, torso frame (a Fibonacci sphere; [[0, 0, 1]]
    for position-only voxels, where every axis falls in bin 0)."""
    if not params.pose_aware:
        return np.array([[0.0, 0.0, 1.0]])
    return fibonacci_directions(params.orientation_bins)


def nearest_direction(directions: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(N,) index into ``directions`` (D, 3) of the set member nearest (largest cosine) to each row of ``direction``
    (N, 3; need not be unit length). Computed in blocks, so memory stays bounded for long inputs."""
    direction = np.asarray(direction, dtype=np.float64)
    out = np.empty(len(direction), dtype=np.int64)
    for start in range(0, len(direction), BLOCK_CONFIGURATIONS):
        block = slice(start, start + BLOCK_CONFIGURATIONS)
        out[block] = np.argmax(direction[block] @ directions.T, axis=1)
    return out


# ---------------------------------------------------------------------------------------------------- the map


@dataclass(frozen=True, eq=False)
class ArmVoxelMap:
    """The voxel grid of one arm, in the torso frame.

    A cell is a position voxel, or (pose-aware maps) a position voxel and an orientation bin. Position voxel
    (i, j, k) holds the wrist positions p with ``floor(p / voxel_size_m) = (i, j, k)``; the grid spans voxels
    ``grid_min_index .. grid_min_index + grid_shape - 1`` (the bounding box of the samples). Orientation bin b holds
    the end-effector axis directions nearest to ``GateMap.orientation_directions_torso[b]``. The flat cell index is
    ``ravel_multi_index(ijk - grid_min_index, grid_shape) * orientation_bins + b``.

    Attributes:
        arm: 'left' or 'right'.
        voxel_size_m: voxel edge, m.
        orientation_bins: B, orientation bins per position voxel (1: position-only).
        grid_min_index: (3,) int64, the integer voxel coordinates of the grid's first voxel.
        grid_shape: (3,) int64, voxels along x, y, z.
        sample_count: (num_cells,) int32, samples that fell in each cell.
        cell_row: (num_cells,) int32, the row of each cell in ``kept_start`` / ``kept_count``; -1 for a cell
            without samples (rows are the occupied cells in increasing cell order).
        kept_inverse: (M, 6) float32, the entries (``SYMMETRIC_ENTRIES``) of C^-1 (s^2/m^2) of the samples kept, up
            to K = ``samples_per_voxel`` per cell, grouped by cell (M = ``kept_count.sum()``; no padding).
        kept_start: (occupied cells,) int64, each cell's first row in ``kept_inverse``.
        kept_count: (occupied cells,) int32, samples kept per cell (1 .. min(K, its sample count)).
    """

    arm: str
    voxel_size_m: float
    orientation_bins: int
    grid_min_index: np.ndarray
    grid_shape: np.ndarray
    sample_count: np.ndarray
    cell_row: np.ndarray
    kept_inverse: np.ndarray
    kept_start: np.ndarray
    kept_count: np.ndarray

    @property
    def num_cells(self) -> int:
        return int(np.prod(self.grid_shape)) * self.orientation_bins

    @property
    def origin_torso_m(self) -> np.ndarray:
        """(3,) the corner of the grid (minimum x, y, z of its first voxel) in the torso frame, m."""
        return self.grid_min_index * self.voxel_size_m

    @property
    def occupied_voxels(self) -> int:
        """Cells with at least one sample."""
        return int(len(self.kept_count))

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays (what the map costs in memory and, uncompressed, on disk)."""
        return int(
            self.sample_count.nbytes
            + self.cell_row.nbytes
            + self.kept_inverse.nbytes
            + self.kept_start.nbytes
            + self.kept_count.nbytes
        )

    def position_voxel_index(self, pos_torso_m: np.ndarray) -> np.ndarray:
        """(N,) flat position-voxel index of each position (N, 3) m, torso frame; -1 outside the grid or not
        finite."""
        pos = np.asarray(pos_torso_m, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            cell = np.floor(pos / self.voxel_size_m) - self.grid_min_index
            inside = np.all((cell >= 0) & (cell < self.grid_shape), axis=1)
        cell = np.where(inside[:, None], cell, 0).astype(np.int64)
        flat = np.ravel_multi_index(cell.T, tuple(self.grid_shape))
        return np.where(inside, flat, -1)

    def kept_rows(self, row: np.ndarray, width: int) -> np.ndarray:
        """(N, width) rows of ``kept_inverse`` for cell rows ``row`` (N,): each cell's kept samples, its last one
        repeated to fill ``width`` (a repeat changes no maximum)."""
        count = self.kept_count[row][:, None]
        return self.kept_start[row][:, None] + np.minimum(np.arange(width), count - 1)

    def cell_index(self, pos_torso_m: np.ndarray, orientation_bin: np.ndarray | None = None) -> np.ndarray:
        """(N,) flat cell index of each position (N, 3) m and orientation bin (N,) int (None: bin 0); -1 outside
        the grid or not finite."""
        voxel = self.position_voxel_index(pos_torso_m)
        b = 0 if orientation_bin is None else np.asarray(orientation_bin, dtype=np.int64)
        return np.where(voxel >= 0, voxel * self.orientation_bins + b, -1)


def cell_capability(inverse_entries: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(N,) c_ref = max over the K samples of a cell of ``c = (d^T C^-1 d)^(-1/2)``, m/s.

    Args:
        inverse_entries: (N, K, 6) float32 C^-1 entries (``SYMMETRIC_ENTRIES``) of each row's cell, s^2/m^2.
        direction: (N, 3) unit directions.
    """
    weights = quadratic_weights(np.asarray(direction, dtype=np.float64).T).T.astype(np.float32)  # (N, 6)
    # A batched (K, 6) @ (6, 1) product per row (measured ~3x faster than the equivalent einsum).
    quadratic = np.matmul(inverse_entries, weights[:, :, None])[:, :, 0].min(axis=1)
    return 1.0 / np.sqrt(quadratic.astype(np.float64))


@dataclass(frozen=True, eq=False)
class GateMap:
    """The manipulability map of both arms plus what it was built from.

    Attributes:
        params: the parameters it was built with (its ``map`` section is what the map depends on).
        model_hash: :func:`wbdata.robot.description.model_hash` of the robot description.
        key: the cache key (hex sha256).
        orientation_directions_torso: (B, 3) the orientation bin centres of the end-effector axis, torso frame.
        arms: 'left' / 'right' -> :class:`ArmVoxelMap`.
        chains: 'left' / 'right' -> the :class:`~wbdata.uwbc.arm_kinematics.ArmChain` of the same description
            (what the gate computes c with).
        build_seconds: wall time of the build that made this map, s (informational).
        loaded_from: the cache file it was read from, or None if built in this process.
    """

    params: GateParams
    model_hash: str
    key: str
    orientation_directions_torso: np.ndarray
    arms: Mapping[str, ArmVoxelMap]
    chains: Mapping[str, ArmChain]
    build_seconds: float = float("nan")
    loaded_from: str | None = None

    def arm(self, arm: str) -> ArmVoxelMap:
        if arm not in self.arms:
            raise ValueError(f"arm: expected one of {ARMS}, got {arm!r}")
        return self.arms[arm]

    @property
    def orientation_axis_index(self) -> int:
        """Which column (0 = x, 1 = y, 2 = z) of the end-effector rotation the orientation bins classify."""
        return ORIENTATION_AXES.index(self.params.orientation_axis)

    def orientation_bin(self, axis_torso: np.ndarray | None) -> np.ndarray | None:
        """(N,) the orientation bin of each end-effector axis (N, 3) (nearest bin centre); None for position-only
        maps. Rows that are not finite get bin 0 (their position decides whether there is a reference)."""
        if not self.params.pose_aware:
            return None
        if axis_torso is None:
            raise ValueError("axis_torso: this map is pose-aware (orientation_bins > 1); pass the end-effector axis")
        axis = _rows("axis_torso", axis_torso)
        finite = np.all(np.isfinite(axis), axis=1)
        return nearest_direction(self.orientation_directions_torso, np.where(finite[:, None], axis, 0.0))

    def lookup(
        self, arm: str, pos_torso_m: np.ndarray, direction_torso: np.ndarray, axis_torso: np.ndarray | None = None
    ) -> np.ndarray:
        """(N,) c_ref, m/s: the maximum over the samples kept in each frame's cell of c along its task direction.

        Args:
            arm: 'left' or 'right'.
            pos_torso_m: (N, 3) wrist positions, torso frame, m.
            direction_torso: (N, 3) task directions, torso frame (unit, or any non-zero length).
            axis_torso: (N, 3) the end-effector axis ``params.orientation_axis`` in the torso frame; needed (only)
                by pose-aware maps.

        Returns:
            NaN where there is no reference: the position is outside the grid or in a cell no sample reached, or an
            input row is not finite.
        """
        voxels = self.arm(arm)
        pos = _rows("pos_torso_m", pos_torso_m)
        direction = _rows("direction_torso", direction_torso)
        if len(pos) != len(direction):
            raise ValueError(f"pos_torso_m has {len(pos)} rows, direction_torso {len(direction)}")
        cell = voxels.cell_index(pos, self.orientation_bin(axis_torso))
        norm = np.linalg.norm(direction, axis=1)
        finite = np.isfinite(norm) & (norm > 0)
        row = np.where(cell >= 0, voxels.cell_row[np.maximum(cell, 0)], -1)
        found = np.flatnonzero((row >= 0) & finite)
        out = np.full(len(pos), np.nan)
        unit = direction[found] / norm[found, None]
        for start in range(0, len(found), BLOCK_CONFIGURATIONS):
            block = slice(start, start + BLOCK_CONFIGURATIONS)
            rows = row[found[block]]
            width = int(voxels.kept_count[rows].max()) if len(rows) else 1
            out[found[block]] = cell_capability(
                _take_rows(voxels.kept_inverse, voxels.kept_rows(rows, width)), unit[block]
            )
        return out

    def nbytes(self) -> int:
        """Bytes of the map's arrays, both arms."""
        return sum(m.nbytes for m in self.arms.values())

    def parameters_record(self) -> dict[str, Any]:
        """What a dataset records about the map and the gate (JSON-able, deterministic: no timings, paths, or the
        ``build`` section, which does not change the map)."""
        p = self.params
        voxels = (
            f"pose: position voxels x {p.orientation_bins} bins of the end-effector {p.orientation_axis} axis"
            if p.pose_aware
            else "position"
        )
        return {
            "format": f"{MAP_FORMAT}/{MAP_FORMAT_VERSION}",
            "algorithm_version": MAP_ALGORITHM_VERSION,
            "cache_key": self.key,
            "model_hash": self.model_hash,
            "params": {section: values for section, values in p.as_dict().items() if section != "build"},
            "voxels": voxels,
            "reference": (
                f"exact: c_ref = max over the cell's kept samples (up to {p.samples_per_voxel}) of "
                "(d^T C^-1 d)^(-1/2) along the task direction d"
            ),
            "base_frame": self.chains[ARMS[0]].base_frame,
            "end_effector_frames": {arm: self.chains[arm].end_frame for arm in ARMS},
            "arms": {
                arm: {
                    "grid_min_index": [int(v) for v in m.grid_min_index],
                    "grid_shape": [int(v) for v in m.grid_shape],
                    "origin_torso_m": [float(v) for v in m.origin_torso_m],
                    "occupied_voxels": m.occupied_voxels,
                    "kept_samples": int(m.kept_count.sum()),
                }
                for arm, m in self.arms.items()
            },
        }

    def save(self, path: str | Path) -> None:
        """Write as a pickle-free npz, atomically."""
        arrays: dict[str, np.ndarray] = {"orientation_directions_torso": self.orientation_directions_torso}
        for arm, voxels in self.arms.items():
            for name in ARRAY_FIELDS:
                arrays[f"{arm}_{name}"] = getattr(voxels, name)
        meta = {
            "format": MAP_FORMAT,
            "version": MAP_FORMAT_VERSION,
            "algorithm_version": MAP_ALGORITHM_VERSION,
            "key": self.key,
            "model_hash": self.model_hash,
            "params": self.params.as_dict(),
            "build_seconds": self.build_seconds,
        }
        save_npz_atomic(path, arrays, meta)

    @classmethod
    def load(cls, path: str | Path, description: RobotDescription | None = None) -> "GateMap":
        """Read a map written by :meth:`save`, for ``description`` (default: the packaged G1).

        Raises:
            GateMapError: unreadable file, wrong format/version, a model hash other than ``description``'s, or
                arrays of the wrong shape/dtype/range (the message names the file and the field).
        """
        description = description or g1()
        try:
            arrays, meta = load_npz_safe(path)
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
            raise GateMapError(f"{path}: cannot read gate map: {exc}") from None
        if meta.get("format") != MAP_FORMAT or meta.get("version") != MAP_FORMAT_VERSION:
            raise GateMapError(
                f"{path}: field format: not a {MAP_FORMAT} v{MAP_FORMAT_VERSION} file "
                f"({meta.get('format')!r} v{meta.get('version')!r})"
            )
        if meta.get("algorithm_version") != MAP_ALGORITHM_VERSION:
            raise GateMapError(
                f"{path}: field algorithm_version: {meta.get('algorithm_version')!r}, this code "
                f"builds version {MAP_ALGORITHM_VERSION}"
            )
        expected_hash = model_hash(description)
        if meta.get("model_hash") != expected_hash:
            raise GateMapError(
                f"{path}: field model_hash: built for robot model {meta.get('model_hash')!r}, "
                f"not {expected_hash!r} ({description.robot})"
            )
        try:
            params = GateParams.from_mapping(meta.get("params", {}), f"{path} (params)")
        except SchemaError as exc:
            raise GateMapError(f"{path}: field params: {exc.key}: {exc.reason}") from None
        key = cache_key(params, description)
        if meta.get("key") != key:
            raise GateMapError(f"{path}: field key: {meta.get('key')!r} does not match its parameters ({key})")
        bins = params.orientation_bins
        orientation = _array(path, arrays, "orientation_directions_torso", (1 if bins == 1 else bins, 3), np.float64)
        arms = {}
        for arm in ARMS:
            grid_min = _array(path, arrays, f"{arm}_grid_min_index", (3,), np.int64)
            shape = _array(path, arrays, f"{arm}_grid_shape", (3,), np.int64)
            if np.any(shape < 1):
                raise GateMapError(f"{path}: field {arm}_grid_shape: expected positive sizes, found {shape}")
            num_cells = int(np.prod(shape)) * bins
            count = _array(path, arrays, f"{arm}_sample_count", (num_cells,), np.int32)
            row = _array(path, arrays, f"{arm}_cell_row", (num_cells,), np.int32)
            occupied = int(np.count_nonzero(count))
            if not np.array_equal(row >= 0, count > 0) or (
                occupied and not np.array_equal(np.sort(row[row >= 0]), np.arange(occupied))
            ):
                raise GateMapError(f"{path}: field {arm}_cell_row: does not index the occupied cells 0..{occupied - 1}")
            kept = _array(path, arrays, f"{arm}_kept_count", (occupied,), np.int32)
            if np.any(kept < 1) or np.any(kept > np.minimum(count[count > 0], params.samples_per_voxel)):
                raise GateMapError(f"{path}: field {arm}_kept_count: expected 1..min(samples_per_voxel, sample_count)")
            start = _array(path, arrays, f"{arm}_kept_start", (occupied,), np.int64)
            if not np.array_equal(start, np.cumsum(kept) - kept):
                raise GateMapError(f"{path}: field {arm}_kept_start: not the running sum of {arm}_kept_count")
            inverse = _array(path, arrays, f"{arm}_kept_inverse", (int(kept.sum()), 6), np.float32)
            arms[arm] = ArmVoxelMap(
                arm=arm,
                voxel_size_m=params.voxel_size_m,
                orientation_bins=bins,
                grid_min_index=grid_min,
                grid_shape=shape,
                sample_count=count,
                cell_row=row,
                kept_inverse=inverse,
                kept_start=start,
                kept_count=kept,
            )
        return cls(
            params=params,
            model_hash=expected_hash,
            key=key,
            orientation_directions_torso=orientation,
            arms=MappingProxyType(arms),
            chains=MappingProxyType(arm_chains(description)),
            build_seconds=float(meta.get("build_seconds", float("nan"))),
            loaded_from=str(path),
        )


#: The per-arm arrays of a cached map file (``<arm>_<name>``).
ARRAY_FIELDS = ("grid_min_index", "grid_shape", "sample_count", "cell_row", "kept_inverse", "kept_start", "kept_count")


def _take_rows(table: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``table[index]`` for a C-contiguous (M, k) table and an integer index array: each row taken as one opaque
    element (measured ~5x faster than numpy's 2-D fancy indexing for 24-byte rows)."""
    rows = np.ascontiguousarray(table).view(np.dtype((np.void, table.shape[1] * table.itemsize))).ravel()
    return np.take(rows, index).view(table.dtype).reshape(*index.shape, table.shape[1])


def _rows(name: str, value: np.ndarray) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {np.shape(value)}")
    return array


def _array(
    path: str | Path, arrays: dict[str, np.ndarray], name: str, shape: tuple[int, ...], dtype: type
) -> np.ndarray:
    if name not in arrays:
        raise GateMapError(f"{path}: field {name}: missing")
    array = arrays[name]
    if array.shape != shape or array.dtype != dtype:
        raise GateMapError(
            f"{path}: field {name}: expected {np.dtype(dtype).name} {shape}, found {array.dtype.name} {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise GateMapError(f"{path}: field {name}: not finite")
    array.setflags(write=False)
    return array


# -------------------------------------------------------------------------------------------------- the build


def sample_arm_configurations(chain: ArmChain, params: GateParams) -> np.ndarray:
    """(num_samples, 7) arm configurations, uniform within the chain's position limits, rad.

    Drawn from ``numpy.random.default_rng([params.seed, ARMS.index(chain.arm)])``: the same for every build with the
    same seed, and different for the two arms.
    """
    rng = np.random.default_rng([params.seed, ARMS.index(chain.arm)])
    return rng.uniform(chain.lower_rad, chain.upper_rad, size=(params.num_samples, len(chain.lower_rad)))


def sample_kinematics(
    chain: ArmChain, joint_pos_rad: np.ndarray, damping_lambda_m_s: float, axis_index: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Wrist positions (N, 3) m, the entries (6, N) of C (m^2/s^2) and (``axis_index`` given) the end-effector
    axis ``axis_index`` (N, 3) (else None), torso frame, of N arm configurations."""
    n = len(joint_pos_rad)
    pos = np.empty((n, 3))
    entries = np.empty((6, n))
    axis = np.empty((n, 3)) if axis_index is not None else None
    for start in range(0, n, BLOCK_CONFIGURATIONS):
        block = slice(start, start + BLOCK_CONFIGURATIONS)
        p, jac, axes = arm_kinematics_components(chain, joint_pos_rad[block], with_axes=True)
        pos[block] = p.T
        entries[:, block] = velocity_capability(jac, chain.velocity_limit_rad_s, damping_lambda_m_s)
        if axis is not None:
            axis[block] = axes[axis_index].T
    return pos, entries, axis


def select_samples(
    cell: np.ndarray, inverse: np.ndarray, probes: np.ndarray, keep: int, batch_samples: int
) -> tuple[np.ndarray, np.ndarray]:
    """Which samples each cell keeps (at most ``keep``), and in which order.

    A cell keeps all of its samples when it has at most ``keep``. Otherwise it keeps first the samples that have
    the cell's maximum c along at least one probe direction (the envelope's broad regions), then the others by
    their largest c over the probes; ties by sample index. Deterministic.

    Args:
        cell: (N,) flat cell index of each sample.
        inverse: (6, N) entries of each sample's C^-1.
        probes: (P, 3) unit probe directions.
        keep: K, samples kept per cell at most.
        batch_samples: samples per vectorised block (bounds memory: batch_samples x P x 8 bytes); results do not
            depend on it.

    Returns:
        ``order`` (M,) sample indices, grouped by cell in increasing cell order and within a cell in the order
        above; ``rank`` (M,) each one's place within its cell (0 .. kept - 1).
    """
    weights = quadratic_weights(probes.T)  # (6, P)
    by_cell = np.argsort(cell, kind="stable")
    sorted_cell = cell[by_cell]
    cells, first = np.unique(sorted_cell, return_index=True)
    segment = np.repeat(np.arange(len(cells)), np.diff(np.append(first, len(sorted_cell))))
    cell_min = np.full((len(cells), len(probes)), np.inf)
    for start in range(0, len(by_cell), batch_samples):
        block = slice(start, start + batch_samples)
        quadratic = inverse[:, by_cell[block]].T @ weights  # (n, P): d^T C^-1 d = c^-2
        runs, run_first = np.unique(segment[block], return_index=True)
        cell_min[runs] = np.minimum(cell_min[runs], np.minimum.reduceat(quadratic, run_first, axis=0))
    winner = np.empty(len(by_cell), bool)
    best = np.empty(len(by_cell))
    for start in range(0, len(by_cell), batch_samples):  # the same products again (memory stays per batch)
        block = slice(start, start + batch_samples)
        quadratic = inverse[:, by_cell[block]].T @ weights
        winner[block] = np.any(quadratic <= cell_min[segment[block]] * (1.0 + 1e-12), axis=1)
        best[block] = quadratic.min(axis=1)
    order = np.lexsort((by_cell, best, ~winner, sorted_cell))  # positions in by_cell order
    rank = np.arange(len(order)) - first[segment[order]]
    kept = rank < keep
    return by_cell[order[kept]], rank[kept]


def _build_arm(chain: ArmChain, params: GateParams, orientation: np.ndarray) -> ArmVoxelMap:
    axis_index = ORIENTATION_AXES.index(params.orientation_axis) if params.pose_aware else None
    pos, entries, axis = sample_kinematics(
        chain, sample_arm_configurations(chain, params), params.damping_lambda_m_s, axis_index
    )
    voxel = np.floor(pos / params.voxel_size_m).astype(np.int64)
    grid_min = voxel.min(axis=0)
    shape = voxel.max(axis=0) - grid_min + 1
    bins = params.orientation_bins
    cell = np.ravel_multi_index((voxel - grid_min).T, tuple(shape)) * bins
    if axis is not None:
        cell += nearest_direction(orientation, axis)
    num_cells = int(np.prod(shape)) * bins
    count = np.bincount(cell, minlength=num_cells).astype(np.int32)
    occupied = np.flatnonzero(count)
    cell_row = np.full(num_cells, -1, np.int32)
    cell_row[occupied] = np.arange(len(occupied), dtype=np.int32)
    inverse = inverse_entries(entries)
    order, rank = select_samples(
        cell, inverse, hemisphere_directions(params.probe_directions), params.samples_per_voxel, params.batch_samples
    )
    kept_count = np.bincount(cell_row[cell[order]], minlength=len(occupied)).astype(np.int32)
    kept_start = (np.cumsum(kept_count) - kept_count).astype(np.int64)
    return ArmVoxelMap(
        arm=chain.arm,
        voxel_size_m=params.voxel_size_m,
        orientation_bins=bins,
        grid_min_index=grid_min,
        grid_shape=shape.astype(np.int64),
        sample_count=count,
        cell_row=cell_row,
        kept_inverse=np.ascontiguousarray(inverse[:, order].T, np.float32),
        kept_start=kept_start,
        kept_count=kept_count,
    )


def cache_key(params: GateParams, description: RobotDescription | None = None) -> str:
    """Hex sha256 of (map format, map algorithm version, the model hash, ``params.map_fields()``)."""
    record = {
        "format": f"{MAP_FORMAT}/{MAP_FORMAT_VERSION}",
        "algorithm_version": MAP_ALGORITHM_VERSION,
        "model_hash": model_hash(description or g1()),
        "map": params.map_fields(),
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def build_gate_map(params: GateParams, description: RobotDescription | None = None) -> GateMap:
    """Build the map of both arms of ``description`` (default: the packaged G1). Deterministic given the inputs."""
    description = description or g1()
    started = time.perf_counter()
    chains = arm_chains(description)
    orientation = orientation_directions(params)
    arms = {arm: _build_arm(chains[arm], params, orientation) for arm in ARMS}
    for voxels in arms.values():
        for name in ARRAY_FIELDS:
            getattr(voxels, name).setflags(write=False)
    orientation.setflags(write=False)
    return GateMap(
        params=params,
        model_hash=model_hash(description),
        key=cache_key(params, description),
        orientation_directions_torso=orientation,
        arms=MappingProxyType(arms),
        chains=MappingProxyType(chains),
        build_seconds=time.perf_counter() - started,
    )


def default_cache_dir() -> Path:
    """``$WBDATA_CACHE``, else ``~/.cache/wbdata``."""
    return Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "wbdata")


def cache_path(
    params: GateParams, cache_dir: str | Path | None = None, description: RobotDescription | None = None
) -> Path:
    """Where the map of ``params`` and ``description`` is cached: ``<cache_dir>/gate_maps/<key>.npz``."""
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return root / CACHE_SUBDIR / f"{cache_key(params, description)}.npz"


def load_or_build_gate_map(
    params: GateParams, cache_dir: str | Path | None = None, description: RobotDescription | None = None
) -> GateMap:
    """The cached map of ``params`` and ``description`` (default: the packaged G1); built and cached on a miss.

    A cache file that exists but cannot be used (corrupt, other format) is replaced by a fresh build, with a
    warning naming the file and the reason.

    Args:
        cache_dir: cache root (default :func:`default_cache_dir`); maps go to ``<cache_dir>/gate_maps/``.

    Raises:
        GateMapError: the cache file cannot be written (the message names it).
    """
    description = description or g1()
    path = cache_path(params, cache_dir, description)
    if path.is_file():
        try:
            cached = GateMap.load(path, description)
        except GateMapError as exc:
            warnings.warn(f"rebuilding the gate map: {exc}", stacklevel=2)
        else:
            # The file's params may differ from ``params`` only outside the map section (not part of the key).
            return dataclasses.replace(cached, params=params)
    built = build_gate_map(params, description)
    try:
        built.save(path)
    except OSError as exc:
        raise GateMapError(
            f"{path}: cannot write the gate map cache ({exc}); set ${CACHE_ENV} or pass cache_dir"
        ) from None
    return built


def default_gate_map(cache_dir: str | Path | None = None) -> tuple[GateMap, GateParams]:
    """The gate map of the packaged parameters (``schemas/uwbc/gate.yaml``) and the packaged G1, loaded from the
    cache under ``cache_dir`` (default :func:`default_cache_dir`) or built and cached; with the parameters. The one
    way commands and pipelines load the map."""
    params = GateParams.defaults()
    return load_or_build_gate_map(params, cache_dir), params
