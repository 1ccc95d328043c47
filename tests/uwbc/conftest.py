"""Shared fixtures of the uwbc tests: small gate maps (position-only and pose-aware), built once per session."""

from __future__ import annotations

import pytest

from wbdata.uwbc.gate_map import (
    GateMap,
    GateParams,
    build_gate_map,
)

from .gate_maps import POSE, SMALL


@pytest.fixture(scope="session")
def small_params() -> GateParams:
    return GateParams.defaults().with_overrides(**SMALL)


@pytest.fixture(scope="session")
def small_map(small_params) -> GateMap:
    return build_gate_map(small_params)


@pytest.fixture(scope="session")
def pose_params() -> GateParams:
    return GateParams.defaults().with_overrides(**POSE)


@pytest.fixture(scope="session")
def pose_map(pose_params) -> GateMap:
    return build_gate_map(pose_params)
