"""The robot-file bounds contract (schemas/capture/robot_files.yaml, wbdata/capture/robot_files/bounds.py)."""

from __future__ import annotations

import pytest

from wbdata.capture.robot_files.bounds import BOUNDS_SCHEMA, RobotFileBounds, robot_file_bounds
from wbdata.errors import SchemaError
from wbdata.schema import load_yaml, parse_contract, schemas_root


def test_the_packaged_bounds_load():
    bounds = robot_file_bounds()
    assert bounds.root_body.name == "pelvis"
    assert bounds.root_quaternion.report_above < bounds.root_quaternion.renormalise_within


@pytest.mark.parametrize(
    "section, key, value, dotted",
    [
        ("joint_positions", "max_abs_rad", "2pi", "joint_positions.max_abs_rad"),
        ("root_body", "agreement_m", -1.0, "root_body.agreement_m"),
        ("root_body", "name", "", "root_body.name"),
        ("root_quaternion", "report_above", 0.1, "root_quaternion"),
    ],
)
def test_bounds_schema_errors_name_the_key(section, key, value, dotted):
    path = schemas_root() / BOUNDS_SCHEMA
    data = {k: v for k, v in load_yaml(path).items() if k not in ("schema", "version")}
    data[section] = {**data[section], key: value}
    with pytest.raises(SchemaError) as info:
        parse_contract(RobotFileBounds, data, path)
    assert info.value.key == dotted and "robot_files.yaml" in str(info.value)
