"""Fixtures shared by every test package.

``shared_dir``: the shared reference directory (``$WBDATA_SHARED`` or ``../shared``); a test that takes it is
skipped with a one-line reason when the directory is absent, and fails instead when ``$WBDATA_REQUIRE_SHARED=1``.
``@pytest.mark.needs_shared("robots/unitree_g1/meshes", what="official G1 meshes")``: the same for one path inside
it (see tests/shared_data.py for the helpers that non-fixture code calls).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.shared_data import require_shared


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "needs_shared(relpath, what=...): the test reads this path of the shared "
        "directory: skipped when absent, failed when $WBDATA_REQUIRE_SHARED=1",
    )


def pytest_runtest_setup(item: pytest.Item) -> None:
    for mark in item.iter_markers("needs_shared"):
        require_shared(*Path(mark.args[0]).parts, what=mark.kwargs.get("what", "shared reference file"))


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The shared reference directory; skips (or fails, with $WBDATA_REQUIRE_SHARED=1) when it is absent."""
    return require_shared(what="shared reference directory")
