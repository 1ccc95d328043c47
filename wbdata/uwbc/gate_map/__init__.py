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

from .build import build_gate_map, sample_arm_configurations, sample_kinematics, select_samples
from .cache import CACHE_ENV, CACHE_SUBDIR, cache_path, default_cache_dir, default_gate_map, load_or_build_gate_map
from .directions import fibonacci_directions, hemisphere_directions, nearest_direction, orientation_directions
from .params import (
    ORIENTATION_AXES,
    SCHEMA_FILE,
    SCHEMA_KIND,
    SCHEMA_VERSION,
    SECTIONS,
    GateParams,
    GateParamsFile,
)
from .voxel_map import (
    ARRAY_FIELDS,
    MAP_ALGORITHM_VERSION,
    MAP_FORMAT,
    MAP_FORMAT_VERSION,
    ArmVoxelMap,
    GateMap,
    GateMapError,
    cache_key,
    cell_capability,
)

__all__ = [
    "ARRAY_FIELDS",
    "CACHE_ENV",
    "CACHE_SUBDIR",
    "MAP_ALGORITHM_VERSION",
    "MAP_FORMAT",
    "MAP_FORMAT_VERSION",
    "ORIENTATION_AXES",
    "SCHEMA_FILE",
    "SCHEMA_KIND",
    "SCHEMA_VERSION",
    "SECTIONS",
    "ArmVoxelMap",
    "GateMap",
    "GateMapError",
    "GateParams",
    "GateParamsFile",
    "build_gate_map",
    "cache_key",
    "cache_path",
    "cell_capability",
    "default_cache_dir",
    "default_gate_map",
    "fibonacci_directions",
    "hemisphere_directions",
    "load_or_build_gate_map",
    "nearest_direction",
    "orientation_directions",
    "sample_arm_configurations",
    "sample_kinematics",
    "select_samples",
]
