"""The gate map cache (wbdata/uwbc/gate_map/cache.py): key, hits, rebuilds, errors, location; the CLI on top."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wbdata.commands.gate import gate_map as gate_map_cli
from wbdata.robot import g1, model_hash
from wbdata.uwbc.arm_kinematics import ARMS
from wbdata.uwbc.gate_map import (
    ARRAY_FIELDS,
    GateMap,
    GateMapError,
    GateParams,
    cache_key,
    cache_path,
    default_cache_dir,
    default_gate_map,
    load_or_build_gate_map,
)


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


def test_default_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("WBDATA_CACHE", str(tmp_path))
    assert default_cache_dir() == tmp_path
    assert cache_path(GateParams.defaults()).parent == tmp_path / "gate_maps"
    monkeypatch.delenv("WBDATA_CACHE")
    assert default_cache_dir().name == "wbdata"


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


@pytest.mark.slow
def test_default_gate_map_is_the_cached_map_of_the_packaged_parameters(tmp_path):
    gate_map, params = default_gate_map(tmp_path)
    assert params == GateParams.defaults() and gate_map.params == params
    assert gate_map.key == cache_key(params) and cache_path(params, tmp_path).is_file()
    again, _ = default_gate_map(tmp_path)
    assert again.loaded_from == str(cache_path(params, tmp_path)) and again.key == gate_map.key
