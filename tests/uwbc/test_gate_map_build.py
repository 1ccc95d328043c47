"""Building the gate map (wbdata/uwbc/gate_map/build.py): sample selection, counts, determinism."""

from __future__ import annotations

import numpy as np

from wbdata.robot import g1
from wbdata.uwbc.arm_kinematics import ARMS, arm_chain
from wbdata.uwbc.gate_map import (
    build_gate_map,
    sample_arm_configurations,
    select_samples,
)


def test_selection_keeps_probe_winners_first():
    """A known answer: 3 samples in one cell, K = 2, probes x, y, z: the x-winner and y/z-winner are kept."""
    inverse = np.array(
        [
            [1.0, 4.0, 4.0, 0.0, 0.0, 0.0],  # reaches farthest along x (c = 1)
            [4.0, 1.0, 1.0, 0.0, 0.0, 0.0],  # along y and z
            [2.0, 2.0, 2.0, 0.0, 0.0, 0.0],
        ]
    ).T  # nowhere best: dropped
    order, rank = select_samples(np.zeros(3, np.int64), inverse, np.eye(3), keep=2, batch_samples=2)
    assert sorted(order.tolist()) == [0, 1] and sorted(rank.tolist()) == [0, 1]
    order, rank = select_samples(np.array([5, 2, 5]), inverse, np.eye(3), keep=2, batch_samples=1)
    assert order.tolist() == [1, 0, 2] and rank.tolist() == [0, 0, 1]  # cell 2 first; each cell keeps all


def test_every_sample_is_counted_and_kept_samples_bounded(small_map, small_params):
    for voxels in small_map.arms.values():
        assert voxels.sample_count.sum() == small_params.num_samples
        occupied = voxels.sample_count > 0
        assert np.array_equal(voxels.cell_row >= 0, occupied)
        kept = voxels.kept_count[voxels.cell_row[occupied]]
        np.testing.assert_array_equal(kept, np.minimum(voxels.sample_count[occupied], small_params.samples_per_voxel))
        assert voxels.kept_inverse.shape == (kept.sum(), 6)
        np.testing.assert_array_equal(voxels.kept_start, np.cumsum(voxels.kept_count) - voxels.kept_count)
        assert voxels.kept_inverse.dtype == np.float32 and np.all(voxels.kept_inverse[:, :3] > 0)


def test_build_is_deterministic_and_seeded(small_params, small_map):
    again = build_gate_map(small_params.with_overrides(batch_samples=777))  # the batch size changes nothing
    for arm in ARMS:
        np.testing.assert_array_equal(again.arm(arm).kept_inverse, small_map.arm(arm).kept_inverse)
    other = build_gate_map(small_params.with_overrides(seed=1))
    assert not np.array_equal(other.arm("left").sample_count, small_map.arm("left").sample_count)
    left, right = (sample_arm_configurations(arm_chain(g1(), arm), small_params) for arm in ARMS)
    assert not np.allclose(np.abs(left[:, 3]), np.abs(right[:, 3]))  # the arms draw different samples
