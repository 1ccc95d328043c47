"""The manipulability map: parameters, direction sets, brute-force agreement, lookups, cache key and cache file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wbdata.commands.gate import gate_map as gate_map_cli
from wbdata.errors import SchemaError
from wbdata.robot import g1, model_hash
from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.uwbc.arm_kinematics import ARMS, arm_chain, arm_kinematics, arm_kinematics_components
from wbdata.uwbc.gate_map import (
    ARRAY_FIELDS,
    MAP_FORMAT_VERSION,
    GateMap,
    GateMapError,
    GateParams,
    build_gate_map,
    cache_key,
    cache_path,
    default_cache_dir,
    fibonacci_directions,
    hemisphere_directions,
    load_or_build_gate_map,
    orientation_directions,
    sample_arm_configurations,
    select_samples,
)

#: Small maps: these tests need correctness, not resolution. K = 16 so that some cells keep all their samples and
#: others must choose.
SMALL = {"num_samples": 30000, "voxel_size_m": 0.1, "samples_per_voxel": 16, "probe_directions": 16}
#: Relative tolerance of a c_ref from the float32 C^-1 against a float64 brute force.
RTOL = 2e-3
#: Pose-aware: the same positions, 6 bins of the hand (x) axis.
POSE = {**SMALL, "orientation_bins": 6}


@pytest.fixture(scope="module")
def small_params() -> GateParams:
    return GateParams.defaults().with_overrides(**SMALL)


@pytest.fixture(scope="module")
def small_map(small_params) -> GateMap:
    return build_gate_map(small_params)


@pytest.fixture(scope="module")
def pose_params() -> GateParams:
    return GateParams.defaults().with_overrides(**POSE)


@pytest.fixture(scope="module")
def pose_map(pose_params) -> GateMap:
    return build_gate_map(pose_params)


# ---------------------------------------------------------------------------------------------------- parameters


def test_defaults_load_from_the_schema():
    params = GateParams.defaults()
    assert params.source.endswith("uwbc/gate.yaml")
    assert set(params.as_dict()) == {"map", "gate", "build"}
    assert GateParams.from_mapping(params.as_dict()) == params
    assert not params.pose_aware and params.with_overrides(orientation_bins=8).pose_aware


@pytest.mark.parametrize(
    "override, key",
    [
        ({"voxel_size_m": -0.05}, "map.voxel_size_m"),
        ({"damping_lambda_m_s": 0.0}, "map.damping_lambda_m_s"),
        ({"num_samples": 2.5}, "map.num_samples"),
        ({"orientation_bins": 0}, "map.orientation_bins"),
        ({"orientation_axis": "w"}, "map.orientation_axis"),
        ({"samples_per_voxel": 0}, "map.samples_per_voxel"),
        ({"probe_directions": 2}, "map.probe_directions"),
        ({"epsilon_m_s": float("nan")}, "gate.epsilon_m_s"),
        ({"hold_frames": -1}, "gate.hold_frames"),
        ({"min_speed_m_s": True}, "gate.min_speed_m_s"),
    ],
)
def test_bad_parameters_name_the_key(override, key):
    with pytest.raises(SchemaError) as info:
        GateParams.defaults().with_overrides(**override)
    assert info.value.key == key


def test_bad_mappings_name_the_key():
    data = GateParams.defaults().as_dict()
    with pytest.raises(SchemaError, match="'map.voxel_size_m': missing"):
        GateParams.from_mapping(
            {**data, "map": {k: v for k, v in data["map"].items() if k != "voxel_size_m"}}, "user.yaml"
        )
    with pytest.raises(SchemaError, match="'gate.speed': unknown key"):
        GateParams.from_mapping({**data, "gate": {**data["gate"], "speed": 1.0}}, "user.yaml")
    with pytest.raises(SchemaError, match="user.yaml: key 'extra'"):
        GateParams.from_mapping({**data, "extra": {}}, "user.yaml")
    with pytest.raises(SchemaError, match="unknown parameter"):
        GateParams.defaults().with_overrides(voxel=0.1)
    old = {**data, "map": {**data["map"], "direction_set": "fibonacci"}}  # a version-1 key
    with pytest.raises(SchemaError, match="'map.direction_set': unknown key"):
        GateParams.from_mapping(old, "old.yaml")


# ------------------------------------------------------------------------------------------------ direction sets


def test_direction_sets_are_unit_and_spread():
    fib, hemi = fibonacci_directions(64), hemisphere_directions(64)
    for dirs in (fib, hemi):
        assert dirs.shape == (64, 3)
        np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(fib.mean(axis=0), 0.0, atol=1e-2)  # no preferred side
    assert np.all(hemi[:, 2] > 0)
    # Every point of a dense test set is within 20 degrees of the sphere set, and (up to sign) of the hemisphere set.
    probe = np.random.default_rng(0).normal(size=(5000, 3))
    probe /= np.linalg.norm(probe, axis=1, keepdims=True)
    assert np.degrees(np.arccos((probe @ fib.T).max(axis=1))).max() < 20.0
    assert np.degrees(np.arccos(np.abs(probe @ hemi.T).max(axis=1))).max() < 15.0
    assert orientation_directions(GateParams.defaults()).shape == (1, 3)
    assert orientation_directions(GateParams.defaults().with_overrides(orientation_bins=12)).shape == (12, 3)


# ------------------------------------------------------------------------------------------- brute-force check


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


# --------------------------------------------------------------------------------------------------- pose-aware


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


# --------------------------------------------------------------------------------------------------- lookups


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


def test_build_is_deterministic_and_seeded(small_params, small_map):
    again = build_gate_map(small_params.with_overrides(batch_samples=777))  # the batch size changes nothing
    for arm in ARMS:
        np.testing.assert_array_equal(again.arm(arm).kept_inverse, small_map.arm(arm).kept_inverse)
    other = build_gate_map(small_params.with_overrides(seed=1))
    assert not np.array_equal(other.arm("left").sample_count, small_map.arm("left").sample_count)
    left, right = (sample_arm_configurations(arm_chain(g1(), arm), small_params) for arm in ARMS)
    assert not np.allclose(np.abs(left[:, 3]), np.abs(right[:, 3]))  # the arms draw different samples


# ---------------------------------------------------------------------------------------------------- cache


def test_cache_key_changes_with_map_params_and_model():
    params = GateParams.defaults()
    key = cache_key(params)
    changed = {
        "voxel_size_m": 0.04,
        "num_samples": 1234,
        "samples_per_voxel": 32,
        "probe_directions": 32,
        "damping_lambda_m_s": 0.1,
        "seed": 3,
        "orientation_bins": 8,
    }
    keys = {name: cache_key(params.with_overrides(**{name: value})) for name, value in changed.items()}
    keys["orientation_axis"] = cache_key(params.with_overrides(orientation_bins=8, orientation_axis="z"))
    assert key not in keys.values() and len(set(keys.values())) == len(keys)
    assert model_hash(g1("dex3")) != model_hash(g1())
    assert cache_key(params, g1("dex3")) != key
    # The gate and build sections do not change the map, so they do not change its key.
    same = params.with_overrides(epsilon_m_s=1e-3, min_speed_m_s=0.2, hold_frames=0, batch_samples=1000)
    assert cache_key(same) == key


def test_cached_map_loads_identically(tmp_path, small_params):
    built = load_or_build_gate_map(small_params, tmp_path)
    path = cache_path(small_params, tmp_path)
    assert built.loaded_from is None and path.is_file()
    loaded = load_or_build_gate_map(small_params, tmp_path)
    assert loaded.loaded_from == str(path)
    assert loaded.key == built.key and loaded.model_hash == built.model_hash == model_hash(g1())
    np.testing.assert_array_equal(loaded.orientation_directions_torso, built.orientation_directions_torso)
    for arm in ARMS:
        a, b = loaded.arm(arm), built.arm(arm)
        for name in ARRAY_FIELDS:
            assert getattr(a, name).dtype == getattr(b, name).dtype
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert loaded.parameters_record() == built.parameters_record()
    json.dumps(loaded.parameters_record())
    # A hit with other gate parameters returns the cached map with the caller's parameters.
    other = load_or_build_gate_map(small_params.with_overrides(hold_frames=9), tmp_path)
    assert other.loaded_from == str(path) and other.params.hold_frames == 9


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


def test_unusable_cache_file_is_rebuilt(tmp_path, small_params):
    path = cache_path(small_params, tmp_path)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not an npz")
    with pytest.warns(UserWarning, match="rebuilding the gate map"):
        rebuilt = load_or_build_gate_map(small_params, tmp_path)
    assert rebuilt.loaded_from is None
    assert GateMap.load(path).key == rebuilt.key


def test_unwritable_cache_is_a_clear_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    tiny = GateParams.defaults().with_overrides(num_samples=100)
    with pytest.raises(GateMapError, match="cannot write the gate map cache"):
        load_or_build_gate_map(tiny, blocker / "cache")


def test_load_refuses_another_model(tmp_path, small_map):
    path = tmp_path / "map.npz"
    small_map.save(path)
    with pytest.raises(GateMapError, match="model_hash"):
        GateMap.load(path, g1("dex3"))


def test_default_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("WBDATA_CACHE", str(tmp_path))
    assert default_cache_dir() == tmp_path
    assert cache_path(GateParams.defaults()).parent == tmp_path / "gate_maps"
    monkeypatch.delenv("WBDATA_CACHE")
    assert default_cache_dir().name == "wbdata"


# ------------------------------------------------------------------------------------------------------ CLI


def test_cli_builds_then_hits_the_cache(tmp_path):
    args = ["build", "--samples", "5000", "--voxel-size", "0.12", "--cache-dir", str(tmp_path), "--json"]
    first = CliRunner().invoke(gate_map_cli, args)
    assert first.exit_code == 0, first.output
    record = json.loads(first.output)
    assert record["cache_hit"] is False and record["params"]["map"]["num_samples"] == 5000
    assert (tmp_path / "gate_maps" / f"{record['cache_key']}.npz").is_file()
    second = json.loads(CliRunner().invoke(gate_map_cli, args).output)
    assert second["cache_hit"] is True and second["cache_key"] == record["cache_key"]
    text = CliRunner().invoke(gate_map_cli, args[:-1])
    assert text.exit_code == 0 and "cache hit" in text.output and "occupied voxels" in text.output
    pose = json.loads(CliRunner().invoke(gate_map_cli, [*args, "--orientation-bins", "4"]).output)
    assert pose["cache_hit"] is False and pose["cache_key"] != record["cache_key"]
    assert pose["params"]["map"]["orientation_bins"] == 4 and pose["voxels"].startswith("pose")


def test_cli_bad_cache_dir_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = CliRunner().invoke(gate_map_cli, ["build", "--samples", "100", "--cache-dir", str(blocker / "x")])
    assert result.exit_code == 1 and result.output.startswith("error: ")
