"""The render stage: content-addressed robot-view videos of a workspace's robot motions (a rerun is a no-op, another
size is another artifact beside the first), recorded in the catalog, and reused by a workspace publish."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipelines.render import RENDER_STAGE, render_config, render_workspace
from tests.dataset.helpers import decode_video
from wbdata.dataset.rendered import RenderRequest
from wbdata.workspace import Workspace

CSV_FPS = 30.0
FRAMES = 12


def robot_csv(path, num_frames=FRAMES):
    """A robot CSV (x y z qx qy qz qw + 29 joints) turning in place: the head view changes from frame to frame."""
    t = np.arange(num_frames) / CSV_FPS
    yaw = 2.0 * t
    rows = np.zeros((num_frames, 36))
    rows[:, 2] = 0.78
    rows[:, 5], rows[:, 6] = np.sin(yaw / 2), np.cos(yaw / 2)  # qz, qw
    rows[:, 7:] = 0.1 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig

    tmp = tmp_path_factory.mktemp("render_ws")
    ws = Workspace.init(tmp / "ws")
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS, min_segment_s=0.2)
    reports = list(ingest_paths(ws, [robot_csv(tmp / "turn.csv")], config, jobs=1))
    assert [r.status for r in reports] == ["accepted"]
    return ws


def artifact_dirs(ws):
    return sorted(p.parent for p in (ws.root / "artifacts" / RENDER_STAGE.name).rglob("summary.json"))


def test_render_rerun_is_a_noop_and_another_size_is_a_new_artifact(workspace):
    ws = workspace
    request = RenderRequest(("head", "left_wrist"), 32, 24)
    (first,) = render_workspace(ws, request, jobs=1)
    assert first.status == "done", first.reason
    assert first.frames == FRAMES and first.fps == CSV_FPS and (first.width, first.height) == (32, 24)
    assert sorted(first.files) == ["head", "left_wrist"]
    head = ws.root / first.files["head"]
    times, frames = decode_video(head)
    assert len(frames) == FRAMES and frames[0].shape == (24, 32, 3)
    np.testing.assert_allclose(times, np.arange(FRAMES) / CSV_FPS, atol=1e-6)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1  # the robot turned: the view changed
    mtime = head.stat().st_mtime_ns

    (again,) = render_workspace(ws, request, jobs=1)
    assert again.status == "cached" and again.artifact_dir == first.artifact_dir and again.files == first.files
    assert head.stat().st_mtime_ns == mtime and len(artifact_dirs(ws)) == 1

    (bigger,) = render_workspace(ws, RenderRequest(("head", "left_wrist"), 48, 32), jobs=1)
    assert bigger.status == "done" and bigger.artifact_dir != first.artifact_dir
    assert decode_video(ws.root / bigger.files["head"])[1][0].shape == (32, 48, 3)
    assert len(artifact_dirs(ws)) == 2 and head.is_file()  # the first artifact stays

    with ws.catalog() as catalog:
        (capture,) = catalog.captures()
        current = catalog.segment_artifact(capture.capture_id, 0, RENDER_STAGE.name)
        art = catalog.artifact(current.artifact_key)
    assert current.relpath == bigger.artifact_dir and art.stage == RENDER_STAGE.name
    summary = json.loads((ws.root / bigger.artifact_dir / "summary.json").read_text())
    assert list(art.inputs) == [summary["input_sha256"]["motion"]] and art.config["width"] == 48


def test_key_follows_size_fps_cameras_and_rig_content(tmp_path):
    base = render_config(RenderRequest(("head",), 32, 24))
    assert base == render_config(RenderRequest(("head",), 32, 24))
    assert base["rig_sha256"] and base["scene_sha256"] and base["robot_model_hash"]
    for other in (
        render_config(RenderRequest(("head",), 48, 24)),
        render_config(RenderRequest(("head",), 32, 24), fps=15.0),
        render_config(RenderRequest(("head", "right_wrist"), 32, 24)),
    ):
        assert RENDER_STAGE.artifact_key(["m"], other) != RENDER_STAGE.artifact_key(["m"], base)
    from wbdata.render.rig import load_rig

    rig = tmp_path / "rig.yaml"
    rig.write_text(load_rig().path.read_text() + "\n# a copy\n")
    copy = render_config(RenderRequest(("head",), 32, 24, rig=str(rig)))
    assert copy["rig_sha256"] != base["rig_sha256"]


def test_unknown_camera_is_refused_before_anything_runs(workspace):
    from wbdata.errors import WbdataError

    with pytest.raises(WbdataError, match="camera 'tail' is not in rig 'g1_d435i'"):
        list(render_workspace(workspace, RenderRequest(("tail",), 32, 24), jobs=1))
