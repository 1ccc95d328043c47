"""Fixtures of the robot-model tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.shared_data import official_g1
from wbdata.robot import g1

from .helpers import VARIANTS


@pytest.fixture(scope="session")
def official_dir() -> Path:
    """The official G1 description directory; skips the test when it is absent (fails with
    $WBDATA_REQUIRE_SHARED=1)."""
    for stem in VARIANTS.values():
        for ext in (".urdf", ".xml"):
            official_g1(f"{stem}{ext}", what="official Unitree G1 file")
    return official_g1()


@pytest.fixture(params=[None, "dex3"], ids=["29dof", "dex3"])
def hands(request):
    """The description variant: no hands, or the Dex3 hands."""
    return request.param


@pytest.fixture
def description(hands):
    return g1(hands)
