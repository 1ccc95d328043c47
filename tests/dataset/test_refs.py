"""Version references NAME@X.Y.Z and the Hub tags of versions."""

from __future__ import annotations

import packaging.version
import pytest

from tests.dataset.helpers import episodes
from wbdata.dataset.errors import (
    RegistryError,
)
from wbdata.dataset.publishing import publish
from wbdata.dataset.refs import VersionRef, hub_tag


def test_references_and_hub_tags(tmp_path):
    assert VersionRef.parse("g1_walks@1.2.0") == VersionRef("g1_walks", "1.2.0")
    for bad in ("g1", "g1@v1.2.0", "g1@1.2", "@1.0.0", "g1/x@1.0.0", "g1@01.0.0"):
        with pytest.raises(RegistryError):
            VersionRef.parse(bad)
    tag = hub_tag("1.2.0")
    assert tag == "data-1.2.0"
    # LeRobot reads every ref that parses as a PEP 440 version as a codebase version (v3.0, v1.2, 1.2.0) ...
    assert packaging.version.parse("v1.2") == packaging.version.parse("1.2.0")
    # ... and a data tag never parses as one
    with pytest.raises(packaging.version.InvalidVersion):
        packaging.version.parse(tag)
    with pytest.raises(RegistryError, match="no 'v' prefix"):
        publish("g1", "v1.0.0", episodes(1), tmp_path / "reg")
