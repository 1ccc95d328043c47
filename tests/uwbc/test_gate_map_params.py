"""Gate parameters (wbdata/uwbc/gate_map/params.py): the packaged defaults; bad values and mappings name the key."""

from __future__ import annotations

import pytest

from wbdata.errors import SchemaError
from wbdata.uwbc.gate_map import (
    GateParams,
)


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
