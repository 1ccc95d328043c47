"""The registry: what is and is not a registry, the publisher lock, opening unknown versions."""

from __future__ import annotations

import pytest

from tests.dataset.helpers import episodes
from wbdata.dataset.errors import (
    RegistryError,
    VersionNotFoundError,
)
from wbdata.dataset.publishing import publish
from wbdata.dataset.registry import list_versions, open_version


def test_registry_guards(tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(RegistryError, match="not a dataset registry"):
        publish("g1", "1.0.0", episodes(1), tmp_path / "notes")
    with pytest.raises(RegistryError, match="not a dataset registry"):
        list_versions(tmp_path / "notes")
    assert list_versions(tmp_path / "missing") == []
    import fcntl

    root = tmp_path / "reg"
    publish("g1", "1.0.0", episodes(1), root)
    with open(root / ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        with pytest.raises(RegistryError, match="in use by another publisher"):
            publish("g1", "1.1.0", episodes(1), root)
    with pytest.raises(VersionNotFoundError, match="no version g1@2.0.0"):
        open_version("g1@2.0.0", root)
