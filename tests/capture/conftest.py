"""Fixtures shared by the capture tests: synthetic SMPL-family model files (tests/synthetic_smpl.py), written once
per session (read-only for the tests, as when they shared one module)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.capture.amass_helpers import FAMILIES
from tests.synthetic_smpl import SyntheticModel, write_model


@pytest.fixture(scope="session")
def models(tmp_path_factory) -> tuple[Path, dict[tuple[str, str], SyntheticModel]]:
    root = tmp_path_factory.mktemp("smpl_models")
    written = {(fam, "neutral"): write_model(root, fam, "neutral") for fam in FAMILIES}
    written[("smplh", "male")] = write_model(root, "smplh", "male")
    written[("smplh", "female")] = write_model(root, "smplh", "female", subdir=False)  # files directly in <dir>
    return root, written
