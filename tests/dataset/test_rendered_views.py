"""Rendered camera views in a published version: observation.images.<camera> features of the rig's size at the
dataset's rate, one frame per motion frame, each camera recorded in the metadata as recorded or rendered; an
episode's recorded video is kept."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tests.dataset.helpers import FPS, colour_index, decode_video, episode, expected_source_frames, write_index_video
from wbdata import api
from wbdata.dataset import rendered as rendered_views
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.reader import LeRobotReader

CAMERAS = ("head", "left_wrist", "right_wrist")
WIDTH, HEIGHT = 32, 24
LENGTHS = (8, 6)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rendered")
    eps = [episode(i, n) for i, n in enumerate(LENGTHS)]
    render_dirs = []
    inner = rendered_views.render_files

    def recorded(motion, out_dir, *args, **kwargs):  # where each episode's views wait for the writer
        render_dirs.append(out_dir)
        return inner(motion, out_dir, *args, **kwargs)

    rendered_views.render_files = recorded
    try:
        version = api.publish(
            eps, name="rendered", version="1.0.0", root=tmp / "reg", render_cameras=CAMERAS, render_size=(WIDTH, HEIGHT)
        )
    finally:
        rendered_views.render_files = inner
    return version, eps, (render_dirs, tmp / "reg" / ".staging")


def test_rendered_cameras_are_video_features_of_the_right_shape_rate_and_length(rendered):
    version, eps, (render_dirs, staging) = rendered
    reader = LeRobotReader(version.path)
    total = sum(LENGTHS)
    bounds = np.concatenate([[0], np.cumsum(LENGTHS)]) / FPS
    for camera in CAMERAS:
        key = f"observation.images.{camera}"
        feat = reader.info["features"][key]
        assert feat["dtype"] == "video" and feat["shape"] == [HEIGHT, WIDTH, 3]
        assert feat["info"]["video.fps"] == FPS and feat["info"]["video.codec"] == "h264"
        assert feat["info"]["source"] == "rendered" and feat["info"]["rendered_episodes"] == len(eps)
        assert feat["info"]["render"]["rig_name"] == "g1_d435i" and len(feat["info"]["render"]["rig_sha256"]) == 64
        path, *_ = reader.video_file(0, key)
        times, frames = decode_video(path)
        assert len(frames) == total and frames[0].shape == (HEIGHT, WIDTH, 3)
        np.testing.assert_allclose(times, np.arange(total) / FPS, atol=1e-6)
        assert min(float(f.std()) for f in frames) > 5  # a scene, not a blank image
        for i, row in enumerate(reader.episodes):
            assert row[f"videos/{key}/from_timestamp"] == pytest.approx(bounds[i])
            assert row[f"videos/{key}/to_timestamp"] == pytest.approx(bounds[i + 1])
        assert np.asarray(reader.stats[key]["mean"]).shape == (3, 1, 1)
    # one directory per episode under the registry's staging dir (a crash leaves them to the next publish's clean-up),
    # each removed once the writer has encoded it
    assert len(render_dirs) == len(eps) and all(d.parent == staging for d in render_dirs)
    assert not any(d.exists() for d in render_dirs)


def test_the_version_says_each_camera_was_rendered_and_from_what(rendered):
    version, eps, _ = rendered
    lineage = LeRobotReader(version.path).meta_json("meta/lineage.json")
    cameras = lineage["dataset"]["cameras"]
    assert set(cameras) == {f"observation.images.{c}" for c in CAMERAS}
    assert {c["source"] for c in cameras.values()} == {"rendered"}
    for entry, ep in zip(lineage["episodes"], eps):
        for camera in CAMERAS:
            view = entry["videos"][f"observation.images.{camera}"]
            assert view["source"] == "rendered" and view["camera"] == camera
            assert (view["render"]["width"], view["render"]["height"]) == (WIDTH, HEIGHT)
    assert version.record["summary"]["lineage"]["cameras"] == cameras
    card = (version.path / "README.md").read_text()
    assert "rendered video (observation.images.head, observation.images.left_wrist" in card
    assert f"rig g1_d435i, scene default, {WIDTH}x{HEIGHT} px" in card and "recorded video" not in card
    views = [LeRobotReader(version.path).episode(i) for i in range(len(eps))]
    assert [len(v["frame_index"]) for v in views] == list(LENGTHS)


def test_the_wrist_and_head_views_differ(rendered):
    version, *_ = rendered
    reader = LeRobotReader(version.path)
    firsts = {c: decode_video(reader.video_file(0, f"observation.images.{c}")[0])[1][0] for c in CAMERAS}
    assert np.abs(firsts["head"].astype(int) - firsts["left_wrist"].astype(int)).mean() > 3
    assert np.abs(firsts["left_wrist"].astype(int) - firsts["right_wrist"].astype(int)).mean() > 3


def test_a_recorded_video_is_kept_and_the_rest_rendered(tmp_path):
    ref = write_index_video(tmp_path / "head.mp4", 30)  # 64x48, flat colours encoding the source frame index
    eps = [dataclasses.replace(episode(0, 8), videos={"head": ref}), episode(1, 6)]
    version = api.publish(
        eps,
        name="mixed",
        version="1.0.0",
        root=tmp_path / "reg",
        render_cameras=("head", "left_wrist"),
        render_size=(64, 48),
    )
    reader = LeRobotReader(version.path)
    head = reader.info["features"]["observation.images.head"]["info"]
    assert (head["source"], head["recorded_episodes"], head["rendered_episodes"]) == ("recorded+rendered", 1, 1)
    assert reader.info["features"]["observation.images.left_wrist"]["info"]["source"] == "rendered"
    assert "observation.images.right_wrist" not in reader.info["features"]
    _, frames = decode_video(reader.video_file(0, "observation.images.head")[0])
    want = expected_source_frames(8, FPS, 0.0)
    assert [colour_index(f) for f in frames[:8]] == want.tolist()  # episode 0: its recorded video, frame by frame
    lineage = reader.meta_json("meta/lineage.json")["episodes"]
    assert lineage[0]["videos"]["observation.images.head"]["source"] == "recorded"
    assert lineage[1]["videos"]["observation.images.head"]["source"] == "rendered"


def test_a_rendered_view_of_another_size_than_the_recorded_one_is_refused(tmp_path):
    ref = write_index_video(tmp_path / "head.mp4", 30)
    eps = [dataclasses.replace(episode(0, 8), videos={"head": ref}), episode(1, 6)]
    with pytest.raises(DatasetError, match=r"capture0001/0.*32x24 px, the dataset's observation.images.head 64x48"):
        api.publish(
            eps, name="bad", version="1.0.0", root=tmp_path / "reg", render_cameras=["head"], render_size=(32, 24)
        )
    assert not (tmp_path / "reg" / "bad").exists()


def test_a_camera_the_rig_lacks_is_refused(tmp_path):
    with pytest.raises(DatasetError, match="camera 'tail' is not in rig"):
        api.publish([episode(0, 4)], name="bad", version="1.0.0", root=tmp_path / "reg", render_cameras=["tail"])


def test_publish_command_renders_cameras_for_an_episodes_directory(tmp_path):
    from click.testing import CliRunner

    from wbdata.commands.dataset import publish

    episodes_dir = tmp_path / "episodes"
    episodes_dir.mkdir()
    ep = episode(0, 6)
    ep.motion.save(episodes_dir / "walk.npz")
    ep.labels.save(episodes_dir / "walk.labels.npz")
    args = ["--episodes", episodes_dir, "--name", "cli", "--root", tmp_path / "reg", "--json"]

    def run(*extra):
        return CliRunner().invoke(publish, [str(a) for a in (*args, *extra)])

    result = run("--version", "1.0.0", "--render-cameras", "left_wrist,right_wrist", "--render-size", "32x24")
    assert result.exit_code == 0, result.output
    reader = LeRobotReader(json.loads(result.output)["path"])
    for camera in ("left_wrist", "right_wrist"):
        feat = reader.info["features"][f"observation.images.{camera}"]
        assert feat["shape"] == [24, 32, 3] and feat["info"]["source"] == "rendered"
    odd = run("--version", "1.0.1", "--render-cameras", "head", "--render-size", "33x24")
    assert odd.exit_code == 2 and "even" in odd.stderr
    alone = run("--version", "1.0.1", "--render-size", "32x24")
    assert alone.exit_code == 2 and "--render-cameras" in alone.stderr


def test_a_render_failure_names_the_episode_and_publishes_nothing(tmp_path):
    from wbdata.render.rig import load_rig

    rig = tmp_path / "rig.yaml"
    rig.write_text(load_rig().path.read_text().replace("parent: d435_link", "parent: no_such_link"))
    with pytest.raises(DatasetError, match=r"episode 'capture0000/0': rendering head: .*no_such_link"):
        api.publish(
            [episode(0, 4)], name="bad", version="1.0.0", root=tmp_path / "reg", render_cameras=["head"], render_rig=rig
        )
    assert not (tmp_path / "reg" / "bad").exists() and not list((tmp_path / "reg" / ".staging").iterdir())
