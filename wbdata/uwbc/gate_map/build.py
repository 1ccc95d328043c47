"""Building the gate map: arm configurations sampled within the joint limits, their wrist positions and velocity
capability, binned into cells, each full cell keeping its most informative samples (:func:`select_samples`)."""

from __future__ import annotations

import time
from types import MappingProxyType

import numpy as np

from wbdata.robot.description import RobotDescription, g1, model_hash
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

from .directions import hemisphere_directions, nearest_direction, orientation_directions
from .params import ORIENTATION_AXES, GateParams
from .voxel_map import ARRAY_FIELDS, ArmVoxelMap, GateMap, cache_key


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
