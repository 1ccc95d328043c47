"""Workspace QA (pipelines/qa.py) of a capture retarget with a custom config file: the per-keypoint errors are
those of the config the retarget used (regression: they were recomputed from the config *name*, so a custom file
named like a packaged config showed the packaged config's targets, and any other name failed)."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.ingest import ingest_paths
from pipelines.qa import qa_for_segment
from pipelines.retarget import TARGETS_FILE, load_targets, retarget_workspace
from wbdata.capture.config import IngestConfig
from wbdata.qa import entities
from wbdata.qa.for_file import qa_for_file
from wbdata.qa.readback import entity_rows
from wbdata.retarget.config import config_dir
from wbdata.retarget.retarget import retarget_targets
from wbdata.sample_data import sample_capture_path
from wbdata.workspace import Workspace


def custom_config(tmp_path, name="smpl24_pico"):
    """The packaged PICO config with a 2 Hz target filter (8 Hz packaged) under ``name``, as a user file."""
    text = (config_dir() / "smpl24_pico.yaml").read_text()
    assert "cutoff_hz: 8.0" in text and "name: smpl24_pico" in text
    path = tmp_path / "my_pico.yaml"
    path.write_text(text.replace("cutoff_hz: 8.0", "cutoff_hz: 2.0").replace("name: smpl24_pico", f"name: {name}"))
    return path


def keypoint_errors_m(rrd):
    """(T, K) per-keypoint position errors (m) of a QA recording."""
    rows = entity_rows(rrd, entities.KEYPOINT_POS_ERR)
    assert rows, f"{rrd}: no keypoint errors"
    return np.array([row["Scalars:scalars"] for row in rows], dtype=np.float64)


@pytest.mark.parametrize("name", ["smpl24_pico", "my_pico"])  # named like a packaged config (wrong errors), or not
def test_workspace_qa_uses_the_config_the_retarget_used(tmp_path, name):
    config = custom_config(tmp_path, name)
    ws = Workspace.init(tmp_path / "ws")
    (ingested,) = ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), jobs=1)
    (retargeted,) = retarget_workspace(ws, str(config), jobs=1)
    assert retargeted.status == "done" and retargeted.config == name, retargeted

    workspace_rrd = qa_for_segment(ws, ingested.capture_id, 0, tmp_path / "ws.rrd")
    (summary,) = qa_for_file(
        sample_capture_path(), tmp_path / "file.rrd", retarget_config=str(config), gate=False, profiles="sonic"
    )
    np.testing.assert_array_equal(keypoint_errors_m(workspace_rrd), keypoint_errors_m(summary["output"]))

    # The stored targets are the custom config's, not those of the packaged config of that name.
    stored = load_targets(ws.root / retargeted.artifact_dir / TARGETS_FILE)
    packaged = retarget_targets(ws.load_segment(ingested.capture_id, 0), "smpl24_pico")[0]
    assert np.abs(stored.pos_world_m - packaged.pos_world_m).max() > 1e-3


def test_an_artifact_without_targets_recomputes_them_from_the_recorded_config(tmp_path):
    """Artifacts written before targets.npz existed: the targets come from the config file the artifact records,
    and a config changed since is refused (the errors would be of other targets)."""
    from wbdata.errors import WorkspaceError

    config = custom_config(tmp_path, "my_pico")
    ws = Workspace.init(tmp_path / "ws")
    (ingested,) = ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), jobs=1)
    (retargeted,) = retarget_workspace(ws, str(config), jobs=1)
    targets_path = ws.root / retargeted.artifact_dir / TARGETS_FILE
    stored = keypoint_errors_m(qa_for_segment(ws, ingested.capture_id, 0, tmp_path / "a.rrd"))
    targets_path.chmod(0o644)
    targets_path.unlink()
    again = keypoint_errors_m(qa_for_segment(ws, ingested.capture_id, 0, tmp_path / "b.rrd"))
    np.testing.assert_array_equal(stored, again)
    config.write_text(config.read_text().replace("cutoff_hz: 2.0", "cutoff_hz: 3.0"))
    with pytest.raises(WorkspaceError, match="changed since it was retargeted"):
        qa_for_segment(ws, ingested.capture_id, 0, tmp_path / "c.rrd")
