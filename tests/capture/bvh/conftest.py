"""Fixtures of the BVH tests: the CMU clip's text and its motion."""

from __future__ import annotations

import pytest

from tests.capture.bvh.helpers import CMU_PATH
from tests.shared_data import cmu_bvh
from wbdata.capture.bvh.reader import BvhReader
from wbdata.capture.config import IngestConfig


@pytest.fixture(scope="module")
def cmu_text() -> str:
    return cmu_bvh().read_text()


@pytest.fixture(scope="module")
def cmu_motion(cmu_text):
    result = BvhReader().read(CMU_PATH, IngestConfig.defaults())
    assert len(result.segments) == 1
    return result.segments[0]
