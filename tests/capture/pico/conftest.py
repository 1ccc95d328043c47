"""Fixtures of the PICO tests: the bundled sample (lines, read) and its first 3.6 s."""

from __future__ import annotations

import pytest

from tests.capture.pico.helpers import CONFIG, READER, write
from wbdata.motion import HumanMotion
from wbdata.sample_data import sample_capture_path


@pytest.fixture(scope="module")
def sample_lines() -> list[str]:
    return sample_capture_path().read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def short_lines(sample_lines) -> list[str]:
    """The header and the first 259 frames (~3.6 s: standing, walking, the inactive left hand, the dropout)."""
    return sample_lines[:260]


@pytest.fixture(scope="module")
def short_motion(tmp_path_factory, short_lines) -> HumanMotion:
    return READER.read(write(tmp_path_factory.mktemp("short") / "short.txt", short_lines), CONFIG).segments[0]


@pytest.fixture(scope="module")
def sample():
    return READER.read(sample_capture_path(), CONFIG)


@pytest.fixture(scope="module")
def motion(sample) -> HumanMotion:
    return sample.segments[0]
