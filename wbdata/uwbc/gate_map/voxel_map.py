"""The gate map itself: the voxel grid of each arm (:class:`ArmVoxelMap`), lookups of c_ref
(:meth:`GateMap.lookup`), its record in a dataset, and its pickle-free npz file (:meth:`GateMap.save` /
:meth:`GateMap.load`) with the key that identifies it (:func:`cache_key`)."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from wbdata.errors import SchemaError, WbdataError
from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.robot.description import RobotDescription, g1, model_hash
from wbdata.uwbc.arm_kinematics import ARMS, BLOCK_CONFIGURATIONS, ArmChain, arm_chains, quadratic_weights

from .directions import nearest_direction
from .params import ORIENTATION_AXES, GateParams

#: File format of a cached map.
MAP_FORMAT = "wbdata.uwbc_gate_map"
#: 2: per voxel the kept samples' C^-1 (exact c_ref along any direction) instead of maxima along 64 directions;
#: optional orientation bins.
MAP_FORMAT_VERSION = 2
#: Bump when the map computation changes (sampling, binning, c, sample selection): old cache entries then stop
#: matching.
MAP_ALGORITHM_VERSION = 2


class GateMapError(WbdataError):
    """A gate map file is unreadable or does not match what was asked for, or a map is used with other parameters."""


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
    def load(cls, path: str | Path, description: RobotDescription | None = None) -> GateMap:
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


def cache_key(params: GateParams, description: RobotDescription | None = None) -> str:
    """Hex sha256 of (map format, map algorithm version, the model hash, ``params.map_fields()``)."""
    record = {
        "format": f"{MAP_FORMAT}/{MAP_FORMAT_VERSION}",
        "algorithm_version": MAP_ALGORITHM_VERSION,
        "model_hash": model_hash(description or g1()),
        "map": params.map_fields(),
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
