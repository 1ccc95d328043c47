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


def ingested(tmp):
    """A workspace holding one ingested robot capture of FRAMES frames at CSV_FPS."""
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig

    ws = Workspace.init(tmp / "ws")
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS, min_segment_s=0.2)
    reports = list(ingest_paths(ws, [robot_csv(tmp / "turn.csv")], config, jobs=1))
    assert [r.status for r in reports] == ["accepted"]
    return ws


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    return ingested(tmp_path_factory.mktemp("render_ws"))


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


def invoke(command, *args):
    from click.testing import CliRunner

    return CliRunner().invoke(command, [str(a) for a in args], catch_exceptions=False)


def test_workspace_publish_reuses_the_render_artifacts(tmp_path):
    from pipelines.label import label_workspace
    from wbdata.commands.dataset import publish
    from wbdata.commands.render import render
    from wbdata.dataset.reader import LeRobotReader

    ws = ingested(tmp_path)
    (labelled,) = label_workspace(ws, ["sonic"], jobs=1)  # 30 Hz -> 50 Hz: publish publishes the resampled motion
    frames = labelled.segments[0]["frames"]
    result = invoke(render, "--ws", ws.root, "--cameras", "head", "--size", "32x24", "--json", "--jobs", 1)
    assert result.exit_code == 0, result.output
    (line,) = [json.loads(x) for x in result.output.splitlines()]
    assert line["status"] == "done" and line["frames"] == frames and line["fps"] == 50.0
    again = invoke(render, "--ws", ws.root, "--cameras", "head", "--size", "32x24", "--json")
    assert json.loads(again.output)["status"] == "cached"

    def published(version, size):
        out = invoke(
            publish,
            "--ws",
            ws.root,
            "--name",
            "views",
            "--version",
            version,
            "--root",
            tmp_path / "reg",
            "--render-cameras",
            "head",
            "--render-size",
            size,
            "--json",
        )
        assert out.exit_code == 0, out.output
        reader = LeRobotReader(json.loads(out.output)["path"])
        view = reader.meta_json("meta/lineage.json")["episodes"][0]["videos"]["observation.images.head"]
        return reader, view

    reader, view = published("1.0.0", "32x24")
    key = line["artifact_dir"].rsplit("/", 1)[-1]
    assert view["source"] == "rendered" and view["render"]["render_artifact"] == key
    _, ours = decode_video(reader.video_file(0, "observation.images.head")[0])
    _, cached = decode_video(ws.root / line["files"]["head"])
    assert len(ours) == len(cached) == frames
    assert max(np.abs(a.astype(int) - b.astype(int)).mean() for a, b in zip(ours, cached)) < 6  # re-encoded once

    _, live = published("1.0.1", "48x32")  # no artifact of that size: rendered while publishing
    assert live["render"]["render_artifact"] is None and live["render"]["width"] == 48
