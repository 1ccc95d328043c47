"""The one validation mechanism of the YAML contracts (wbdata/schema.py): errors name the file and the dotted key."""

from __future__ import annotations

from typing import Literal

import pydantic
import pytest

from wbdata.errors import SchemaError
from wbdata.schema import Contract, dotted_key, load_contract, parse_contract


class _Task(Contract):
    name: str
    weight: pydantic.PositiveFloat


class _Solver(Contract):
    tasks: list[_Task]
    policy: Literal["split", "reject"]
    dt_s: float


GOOD = {"tasks": [{"name": "a", "weight": 1}], "policy": "split", "dt_s": 0.02}


def test_valid_contract_parses_ints_as_floats_and_is_frozen():
    solver = parse_contract(_Solver, GOOD, "x.yaml")
    assert solver.tasks[0].weight == 1.0 and isinstance(solver.tasks[0].weight, float)
    with pytest.raises(pydantic.ValidationError):
        solver.dt_s = 1.0


@pytest.mark.parametrize(
    ("patch", "key", "reason"),
    [
        ({"tasks": [{"name": "a", "weight": True}]}, "tasks[0].weight", "valid number"),
        ({"tasks": [{"name": "a", "weight": -1}]}, "tasks[0].weight", "greater than 0"),
        ({"tasks": [{"name": "a", "weight": 1, "wieght": 2}]}, "tasks[0].wieght", "unknown key"),
        ({"tasks": [{"name": "a"}]}, "tasks[0].weight", "missing"),
        ({"policy": "nope"}, "policy", "'split' or 'reject'"),
        ({"dt_s": "0.02"}, "dt_s", "valid number"),
        ({"dt_s": float("nan")}, "dt_s", "finite"),
    ],
)
def test_errors_name_file_and_dotted_key(patch, key, reason):
    with pytest.raises(SchemaError) as info:
        parse_contract(_Solver, {**GOOD, **patch}, "cfg.yaml")
    assert info.value.source == "cfg.yaml" and info.value.key == key
    assert reason in info.value.reason


def test_dotted_key():
    assert dotted_key(("solver", "tasks", 2, "weight")) == "solver.tasks[2].weight"
    assert dotted_key(()) == "<root>"


def test_load_contract_checks_the_envelope(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("schema: wbdata.test\nversion: 1\ntasks: []\npolicy: reject\ndt_s: 1\n")
    assert load_contract(_Solver, path, kind="wbdata.test").policy == "reject"
    with pytest.raises(SchemaError, match="key 'schema'"):
        load_contract(_Solver, path, kind="wbdata.other")
    path.write_text("schema: wbdata.test\nversion: 3\ntasks: []\npolicy: reject\ndt_s: 1\n")
    with pytest.raises(SchemaError, match="key 'version'"):
        load_contract(_Solver, path, kind="wbdata.test", max_version=2)
