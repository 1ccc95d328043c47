"""File mode and workspace mode are one implementation: on the bundled sample, ``wbdata retarget FILE``,
``wbdata label-uwbc FILE`` (retarget + label) and ``wbdata qa FILE`` give exactly what ``pipelines/`` records for
the same capture (ingest, retarget, label and QA stages), array for array."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from pipelines.ingest import ingest_paths
from pipelines.label import label_workspace
from pipelines.qa import qa_for_segment
from pipelines.retarget import retarget_workspace
from wbdata import api
from wbdata.capture.config import IngestConfig
from wbdata.cli import cli
from wbdata.io import load_npz_safe
from wbdata.motion import RobotMotion
from wbdata.qa.readback import entity_rows, read_recording_index
from wbdata.sample_data import sample_capture_path
from wbdata.uwbc.profiles import DEFAULT_PROFILES
from wbdata.workspace import Workspace


def run(*args):
    result = CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module")
def modes(tmp_path_factory):
    """Both modes on the sample (no gate: it is the same map either way, and building it is slow)."""
    root = tmp_path_factory.mktemp("modes")
    sample = sample_capture_path()
    ws = Workspace.init(root / "ws")
    (ingested,) = ingest_paths(ws, [sample], IngestConfig.defaults(), jobs=1)
    (retargeted,) = retarget_workspace(ws, jobs=1)
    (labelled,) = label_workspace(ws, DEFAULT_PROFILES, jobs=1, gate=False)
    assert retargeted.status == "done" and labelled.status != "failed", (retargeted, labelled)
    with ws.catalog() as catalog:
        ws_labels = ws.resolve(catalog.segment_artifact(ingested.capture_id, 0, "label").relpath)
    ws_rrd = qa_for_segment(ws, ingested.capture_id, 0, root / "ws.rrd")

    files = root / "files"
    run("retarget", sample, "-o", files / "robot.npz")
    run("label-uwbc", sample, "-o", files / "robot.labels.npz", "--no-gate")  # retargets, then labels
    (qa_summary,) = [
        json.loads(line)
        for line in run("qa", sample, "-o", files / "qa.rrd", "--no-gate", "--json").output.splitlines()
    ]
    return {
        "ws": ws,
        "capture_id": ingested.capture_id,
        "ws_robot": ws.root / retargeted.robot_file,
        "ws_labels": ws_labels,
        "ws_rrd": ws_rrd,
        "file_robot": files / "robot.npz",
        "file_labels": files / "robot.labels.npz",
        "file_rrd": qa_summary["output"],
    }


def assert_same_arrays(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_ingest_file_and_workspace_give_the_same_segment(modes):
    read = api.read_capture(sample_capture_path()).segments[0]
    stored = modes["ws"].load_segment(modes["capture_id"], 0)
    (read_arrays, read_meta), (stored_arrays, stored_meta) = read.to_arrays(), stored.to_arrays()
    assert_same_arrays(read_arrays, stored_arrays)
    assert read_meta == stored_meta


def test_retarget_file_and_workspace_give_the_same_motion(modes):
    file_robot, ws_robot = RobotMotion.load(modes["file_robot"]), RobotMotion.load(modes["ws_robot"])
    assert_same_arrays(load_npz_safe(modes["file_robot"])[0], load_npz_safe(modes["ws_robot"])[0])
    assert file_robot.source == ws_robot.source


def test_label_file_and_workspace_give_the_same_labels(modes):
    file_arrays, file_meta = load_npz_safe(modes["file_labels"])
    ws_arrays, ws_meta = load_npz_safe(modes["ws_labels"])
    assert_same_arrays(file_arrays, ws_arrays)
    assert file_meta.get("ranges") == ws_meta.get("ranges")


def test_qa_file_and_workspace_give_the_same_recording(modes):
    """Every time series of the two recordings is the same (the static quality panel differs only in the
    solve timings)."""
    file_index, ws_index = read_recording_index(modes["file_rrd"]), read_recording_index(modes["ws_rrd"])
    assert file_index.entity_paths == ws_index.entity_paths
    assert file_index.time_range_ns == ws_index.time_range_ns
    compared = 0
    for path in sorted(file_index.entity_paths):
        file_rows = entity_rows(modes["file_rrd"], path)
        assert file_rows == entity_rows(modes["ws_rrd"], path), path
        compared += bool(file_rows)
    assert compared > 10
