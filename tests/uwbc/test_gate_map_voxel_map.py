"""The gate map (wbdata/uwbc/gate_map/voxel_map.py): lookups agree with a brute force over the voxel samples;
no reference outside; the map file round-trips and refuses other versions and models."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.robot import g1
from wbdata.uwbc.arm_kinematics import ARMS, arm_chain, arm_kinematics, arm_kinematics_components
from wbdata.uwbc.gate_map import (
    MAP_FORMAT_VERSION,
    GateMap,
    GateMapError,
    GateParams,
    cache_key,
    hemisphere_directions,
    orientation_directions,
    sample_arm_configurations,
)

from .gate_maps import RTOL


def voxel_samples(params: GateParams, arm: str, cell: int, voxels) -> tuple[np.ndarray, np.ndarray]:
    """(sample indices, (n, 3, 3) C^-1) of the samples in flat cell ``cell``, by the textbook formulas."""
    chain = arm_chain(g1(), arm)
    q = sample_arm_configurations(chain, params)
    kin = arm_kinematics(chain, q)
    flat_voxel, orientation_bin = divmod(cell, params.orientation_bins)
    ijk = np.array(np.unravel_index(flat_voxel, tuple(voxels.grid_shape))) + voxels.grid_min_index
    inside = np.all(np.floor(kin.pos_torso_m / params.voxel_size_m) == ijk, axis=1)
    if params.pose_aware:
        hand_axis = np.stack(
            [arm_kinematics_components(chain, qi[None], with_axes=True)[2][0, :, 0] for qi in q[inside]]
        )
        bins = np.argmax(hand_axis @ orientation_directions(params).T, axis=1)
        index = np.flatnonzero(inside)[bins == orientation_bin]
    else:
        index = np.flatnonzero(inside)
    jac = kin.jacobian_torso[index]
    cap = (jac * chain.velocity_limit_rad_s**2) @ jac.transpose(0, 2, 1) + params.damping_lambda_m_s**2 * np.eye(3)
    return index, np.linalg.inv(cap)


def brute_c_max(inverse: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(D,) max over the samples (n, 3, 3) C^-1 of (d^T C^-1 d)^(-1/2) for each unit direction (D, 3)."""
    return np.einsum("di,nij,dj->nd", directions, inverse, directions).min(axis=0) ** -0.5


def cell_centre(voxels, cell: int) -> np.ndarray:
    flat_voxel = cell // voxels.orientation_bins
    ijk = np.array(np.unravel_index(flat_voxel, tuple(voxels.grid_shape))) + voxels.grid_min_index
    return (ijk + 0.5) * voxels.voxel_size_m


def random_units(count: int, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("arm", ARMS)
def test_lookup_is_the_exact_maximum_over_the_voxel_samples(small_map, small_params, arm):
    """Along random directions, c_ref is the brute-force maximum over all of a cell's samples when the cell keeps
    them all, and along the probe directions whenever the cell keeps every probe's winner. rtol 2e-3: C^-1 is stored
    as float32 and is ill-conditioned (eigenvalues up to 1/lambda^2); measured on 400k samples: relative error of c
    <= 1e-4 along random directions, <= 8.3e-4 along the major axis of each ellipsoid."""
    voxels = small_map.arm(arm)
    counts = voxels.sample_count
    k = small_params.samples_per_voxel
    not_full = np.flatnonzero((counts > 0) & (counts <= k))
    full = np.flatnonzero(counts > 4 * k)
    assert len(not_full) >= 3 and len(full) >= 3
    directions = random_units(200, seed=3)
    probes = hemisphere_directions(small_params.probe_directions)
    rng = np.random.default_rng(1)
    for cell in [*rng.choice(not_full, 3, replace=False), *rng.choice(full, 3, replace=False)]:
        index, inverse = voxel_samples(small_params, arm, int(cell), voxels)
        assert len(index) == counts[cell]
        centre = np.tile(cell_centre(voxels, cell), (len(directions), 1))
        got = small_map.lookup(arm, centre, directions)
        if counts[cell] <= k:
            np.testing.assert_allclose(got, brute_c_max(inverse, directions), rtol=RTOL)
        else:
            assert voxels.kept_count[voxels.cell_row[cell]] == k
            assert np.all(got <= brute_c_max(inverse, directions) * (1 + RTOL))
            winners = np.unique(np.argmin(np.einsum("di,nij,dj->dn", probes, inverse, probes), axis=1))
            if len(winners) <= k:
                at_probes = small_map.lookup(arm, centre[: len(probes)], probes)
                np.testing.assert_allclose(at_probes, brute_c_max(inverse, probes), rtol=RTOL)
        # The length of the direction and its sign do not matter.
        np.testing.assert_allclose(small_map.lookup(arm, centre, -3.0 * directions), got, rtol=1e-6)


def test_pose_aware_map_bins_the_hand_axis(pose_map, pose_params, small_map):
    voxels = pose_map.arm("left")
    assert voxels.num_cells == small_map.arm("left").num_cells * 6
    # The position voxels hold the same samples, now spread over orientation bins.
    per_voxel = voxels.sample_count.reshape(-1, 6).sum(axis=1)
    np.testing.assert_array_equal(per_voxel, small_map.arm("left").sample_count)
    assert pose_map.parameters_record()["voxels"].startswith("pose")
    cell = int(np.flatnonzero((voxels.sample_count > 0) & (voxels.sample_count <= pose_params.samples_per_voxel))[0])
    index, inverse = voxel_samples(pose_params, "left", cell, voxels)
    assert len(index) == voxels.sample_count[cell]
    directions = random_units(50, seed=4)
    centre = np.tile(cell_centre(voxels, cell), (50, 1))
    axis = np.tile(orientation_directions(pose_params)[cell % 6], (50, 1))
    np.testing.assert_allclose(
        pose_map.lookup("left", centre, directions, axis), brute_c_max(inverse, directions), rtol=RTOL
    )
    with pytest.raises(ValueError, match="axis_torso"):
        pose_map.lookup("left", centre, directions)


def test_no_reference_outside_the_map(small_map):
    voxels = small_map.arm("right")
    empty = np.flatnonzero(voxels.sample_count == 0)
    assert len(empty) > 0  # the bounding box of an arm's workspace has unreachable corners
    pos = np.array(
        [cell_centre(voxels, empty[0]), [5.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.1, -0.2, 0.0], [0.1, -0.2, 0.0]]
    )
    direction = np.array([[1.0, 0.0, 0.0]] * 3 + [[np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert np.all(np.isnan(small_map.lookup("right", pos, direction)))
    with pytest.raises(ValueError, match="pos_torso_m"):
        small_map.lookup("right", np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="arm"):
        small_map.lookup("both", np.zeros((1, 3)), np.ones((1, 3)))


def test_pose_aware_map_round_trips(tmp_path, pose_map, pose_params):
    pose_map.save(tmp_path / "pose.npz")
    loaded = GateMap.load(tmp_path / "pose.npz")
    assert loaded.params.orientation_bins == 6 and loaded.key == pose_map.key != cache_key(
        pose_params.with_overrides(orientation_bins=1)
    )
    pos, direction = np.array([[0.1, 0.2, -0.1]]), np.array([[0.0, 0.0, 1.0]])
    axis = np.array([[0.0, 0.0, -1.0]])
    np.testing.assert_array_equal(
        loaded.lookup("left", pos, direction, axis), pose_map.lookup("left", pos, direction, axis)
    )


def test_a_version_1_cache_file_is_refused(tmp_path, small_map):
    path = tmp_path / "map.npz"
    small_map.save(path)
    arrays, meta = load_npz_safe(path)
    save_npz_atomic(path, arrays, {**meta, "version": 1})
    with pytest.raises(GateMapError, match=f"field format: not a wbdata.uwbc_gate_map v{MAP_FORMAT_VERSION}"):
        GateMap.load(path)
    arrays["left_cell_row"] = np.full_like(arrays["left_cell_row"], -1)
    save_npz_atomic(path, arrays, meta)
    with pytest.raises(GateMapError, match="left_cell_row"):
        GateMap.load(path)


def test_load_refuses_another_model(tmp_path, small_map):
    path = tmp_path / "map.npz"
    small_map.save(path)
    with pytest.raises(GateMapError, match="model_hash"):
        GateMap.load(path, g1("dex3"))
