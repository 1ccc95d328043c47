"""A publish killed (SIGKILL) at several points leaves the registry and the older versions intact and loadable, and
no half version visible; killed after the rename, the new version is complete."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from tests.dataset.helpers import episodes
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.publishing import KILL_AFTER_ENV, publish
from wbdata.dataset.registry import STAGING_DIR, list_versions, open_version

REPO = Path(__file__).resolve().parents[2]
PUBLISH_SCRIPT = """
import sys
from tests.dataset.helpers import episodes
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.publishing import publish
spec = load_feature_spec().with_layout(data_files_size_in_mb=1)
publish("g1", sys.argv[2], episodes(6, 700), sys.argv[1], spec=spec)
"""


def _publish_killed_after(root: Path, count: int | None, version: str = "1.1.0") -> int:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop(KILL_AFTER_ENV, None)
    if count is not None:
        env[KILL_AFTER_ENV] = str(count)
    proc = subprocess.run(
        [sys.executable, "-c", PUBLISH_SCRIPT, str(root), version],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    return proc.returncode


def test_killed_publish_leaves_older_versions_intact(tmp_path):
    # the same publish, uninterrupted (in this process, another registry): its files are the kill points (each
    # completed data, episodes and metadata file), then the card, the record and the rename
    spec = load_feature_spec().with_layout(data_files_size_in_mb=1)
    recorded = publish("g1", "1.1.0", episodes(6, 700), tmp_path / "scratch", spec=spec).record["files"]
    dataset_files = [f for f in recorded if f != "README.md"]  # the record lists the card too (format 2)
    num_data_files = sum(f.startswith("data/") for f in dataset_files)
    assert num_data_files >= 3  # the 1 MB rollover spreads the ~0.4 MB episodes over several data files
    files_before_card = len(dataset_files)

    root = tmp_path / "reg"
    old = publish("g1", "1.0.0", episodes(2), root)
    # killed after the 1st data file, before the last metadata file, after the card+record (before the rename)
    for count in (1, files_before_card - 1, files_before_card + 2):
        rc = _publish_killed_after(root, count)
        assert rc == -signal.SIGKILL, f"kill point {count}: exit {rc}"
        assert any((root / STAGING_DIR).iterdir())  # the half-written version is there, invisible
        assert [str(v.ref) for v in list_versions(root)] == ["g1@1.0.0"], f"kill point {count}"
        assert not (root / "g1" / "1.1.0").exists()
        again = open_version("g1@1.0.0", root, verify=True)
        assert again.content_hash == old.content_hash
        np.testing.assert_array_equal(again.reader().episode(1)["action.uwbc"], episodes(2)[1].labels.uwbc)
    # killed right after the rename: the version is complete
    assert _publish_killed_after(root, files_before_card + 3) == -signal.SIGKILL
    new = open_version("g1@1.1.0", root, verify=True)
    assert new.parent == "g1@1.0.0" and new.reader().num_episodes == 6
    assert len(new.reader().data_files()) == num_data_files
    # the next publish cleans the leftovers and works
    publish("g1", "1.2.0", episodes(1), root)
    assert not any((root / STAGING_DIR).iterdir())
    assert [v.version for v in list_versions(root)] == ["1.0.0", "1.1.0", "1.2.0"]
