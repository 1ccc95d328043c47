"""Video features: a capture's camera video resampled to the episode's frames (nearest source frame to
t / fps + offset_s), re-encoded h264 into videos/<key>/chunk-000/file-000.mp4 with several episodes per file."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.dataset.helpers import (
    FPS,
    VIDEO_SIZE,
    colour_index,
    decode_video,
    episode,
    expected_source_frames,
    write_index_video,
)
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.video_stats import sample_indices
from wbdata.dataset.writer import write_dataset

KEY = "observation.images.head"


def with_video(ep, ref, offset_s):
    return dataclasses.replace(ep, videos={"head": dataclasses.replace(ref, offset_s=offset_s)})


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("video")
    ref_a = write_index_video(tmp / "a.mp4", 60, blue=64)
    ref_b = write_index_video(tmp / "b.mp4", 90, blue=192)
    # 50 fps episodes over 30 fps videos: episode 0 from 0.2 s of a.mp4, episode 1 from 0 s of b.mp4,
    # episode 2 again a.mp4 (from 0.5 s)
    eps = [
        with_video(episode(0, 60), ref_a, 0.2),
        with_video(episode(1, 67), ref_b, 0.0),
        with_video(episode(2, 40), ref_a, 0.5),
    ]
    root = tmp / "ds"
    summary = write_dataset(root, eps, load_feature_spec())
    return root, eps, summary


def test_video_file_holds_every_episode_frame_nearest_source_frame(written):
    root, eps, summary = written
    assert summary.video_files == [f"videos/{KEY}/chunk-000/file-000.mp4"]
    times, frames = decode_video(root / summary.video_files[0])
    total = sum(e.num_frames for e in eps)
    assert len(frames) == total and frames[0].shape == (*VIDEO_SIZE, 3)
    np.testing.assert_allclose(times, np.arange(total) / FPS, atol=1e-6)  # pts = frames before / fps
    blues = {0: 64, 1: 192, 2: 64}
    start = 0
    for i, ep in enumerate(eps):
        offset = ep.videos["head"].offset_s
        want = expected_source_frames(ep.num_frames, FPS, offset)
        got = [colour_index(f) for f in frames[start : start + ep.num_frames]]
        assert got == want.tolist(), f"episode {i}"
        assert abs(frames[start][..., 2].mean() - blues[i]) < 6
        start += ep.num_frames


def test_episodes_parquet_video_columns_and_info(written):
    root, eps, _ = written
    reader = LeRobotReader(root)
    lengths = np.array([e.num_frames for e in eps])
    bounds = np.concatenate([[0], np.cumsum(lengths)]) / FPS
    for i, row in enumerate(reader.episodes):
        assert row[f"videos/{KEY}/chunk_index"] == 0 and row[f"videos/{KEY}/file_index"] == 0
        assert row[f"videos/{KEY}/from_timestamp"] == pytest.approx(bounds[i], abs=1e-12)
        assert row[f"videos/{KEY}/to_timestamp"] == pytest.approx(bounds[i + 1], abs=1e-12)
        path, lo, hi = reader.video_file(i, KEY)
        assert path.is_file() and (lo, hi) == (row[f"videos/{KEY}/from_timestamp"], row[f"videos/{KEY}/to_timestamp"])
    info = reader.info
    assert info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    feat = info["features"][KEY]
    assert feat["dtype"] == "video" and feat["shape"] == [*VIDEO_SIZE, 3]
    assert feat["names"] == ["height", "width", "channels"]
    assert {
        k: feat["info"][k]
        for k in (
            "video.codec",
            "video.pix_fmt",
            "video.fps",
            "video.height",
            "video.width",
            "video.channels",
            "has_audio",
            "is_depth_map",
        )
    } == {
        "video.codec": "h264",
        "video.pix_fmt": "yuv420p",
        "video.fps": 50,
        "video.height": 48,
        "video.width": 64,
        "video.channels": 3,
        "has_audio": False,
        "is_depth_map": False,
    }
    assert KEY not in reader.read_all()  # frames are in the mp4, not the data files
    assert reader.meta_json("meta/modality.json")["video"] == {"head": {"original_key": KEY}}
    lineage = reader.meta_json("meta/lineage.json")["episodes"][2]["videos"][KEY]
    assert lineage["camera"] == "head" and lineage["offset_s"] == 0.5 and lineage["source_path"].endswith("a.mp4")


def test_video_stats_are_lerobots_per_channel_image_stats(written):
    root, eps, _ = written
    from tests.dataset.helpers import index_colour

    reader = LeRobotReader(root)
    stats = reader.stats[KEY]
    assert np.asarray(stats["mean"]).shape == (3, 1, 1) and stats["count"] == [
        sum(len(sample_indices(e.num_frames)) for e in eps)
    ]
    # expected from the source colours of the sampled frames (flat frames: every pixel has the frame's colour)
    colours = []
    for e in eps:
        k = expected_source_frames(e.num_frames, FPS, e.videos["head"].offset_s)[sample_indices(e.num_frames)]
        blue = 64 if e.videos["head"].path.endswith("a.mp4") else 192
        colours += [index_colour(int(i), blue) for i in k]
    colours = np.asarray(colours, np.float64) / 255  # source frames decoded: allow the source encoding's loss
    np.testing.assert_allclose(np.asarray(stats["mean"]).ravel(), colours.mean(axis=0), atol=3 / 255)
    np.testing.assert_allclose(np.asarray(stats["max"]).ravel(), colours.max(axis=0), atol=4 / 255)
    np.testing.assert_allclose(np.asarray(stats["min"]).ravel(), colours.min(axis=0), atol=4 / 255)
    ep_stats = reader.episode_stats(1)[KEY]
    assert np.asarray(ep_stats["q50"]).shape == (3, 1, 1) and ep_stats["count"] == [len(sample_indices(67))]


def test_bad_videos_are_clear_errors(tmp_path):
    ref = write_index_video(tmp_path / "short.mp4", 20)
    spec = load_feature_spec()
    with pytest.raises(DatasetError, match=r"capture0000/0.*frame 3[0-9].*after the last frame.*shorter"):
        write_dataset(tmp_path / "a", [with_video(episode(0, 60), ref, 0.0)], spec)
    with pytest.raises(DatasetError, match=r"frame 0: video time -0.5000 s is before"):
        write_dataset(tmp_path / "b", [with_video(episode(0, 10), ref, -0.5)], spec)
    with pytest.raises(DatasetError, match="capture0001/0.*cameras none, the dataset \\['head'\\]"):
        write_dataset(tmp_path / "c", [with_video(episode(0, 10), ref, 0.0), episode(1, 10)], spec)
    unknown = dataclasses.replace(episode(0, 10), videos={"wrist": ref})
    with pytest.raises(DatasetError, match="camera 'wrist' has no video feature"):
        write_dataset(tmp_path / "d", [unknown], spec)
    changed = dataclasses.replace(ref, sha256="0" * 64)
    with pytest.raises(DatasetError, match="has changed since ingest"):
        write_dataset(tmp_path / "f", [with_video(episode(0, 10), changed, 0.0)], spec)
    missing = dataclasses.replace(ref, path=str(tmp_path / "nope.mp4"))
    with pytest.raises(DatasetError, match="nope.mp4: no such file"):
        write_dataset(tmp_path / "e", [with_video(episode(0, 10), missing, 0.0)], spec)


def test_publish_a_pico_capture_with_its_headset_video(tmp_path):
    """ingest (the PICO sample with an mp4 beside it) -> retarget -> label -> publish: the workspace planner gives the
    episode the capture's video as camera 'head' and each published frame is the source frame at t / fps + offset_s."""
    import shutil

    from click.testing import CliRunner

    from pipelines.ingest import ingest_paths
    from pipelines.label import label_workspace
    from pipelines.retarget import retarget_workspace
    from wbdata.capture.config import IngestConfig
    from wbdata.capture.registry import read_capture
    from wbdata.commands.dataset import publish
    from wbdata.dataset.registry import open_version
    from wbdata.dataset.workspace import plan_workspace_episodes
    from wbdata.sample_data import sample_capture_path
    from wbdata.workspace import Workspace

    capture = tmp_path / "cap" / sample_capture_path().name
    capture.parent.mkdir()
    shutil.copy(sample_capture_path(), capture)
    ws = Workspace.init(tmp_path / "ws")
    config = IngestConfig.defaults()
    write_index_video(capture.with_suffix(".mp4"), 2)  # a placeholder: learn the segment's length and offset
    (human,) = read_capture(capture, config).segments
    needed = int(np.ceil((human.num_frames / human.fps + human.video.offset_s) * 30)) + 2
    write_index_video(capture.with_suffix(".mp4"), needed, blue=32)
    (report,) = ingest_paths(ws, [capture], config, jobs=1)
    assert report.status == "accepted"
    assert all(r.status == "done" for r in retarget_workspace(ws, jobs=1))
    assert all(r.status == "labelled" for r in label_workspace(ws, ["sonic"], jobs=1))
    (src,), _ = plan_workspace_episodes(ws)
    ref = src.videos["head"]
    motion = src.load().motion
    assert ref.offset_s == human.video.offset_s
    assert ref.path == str(capture.with_suffix(".mp4").resolve())
    out = CliRunner().invoke(
        publish,
        ["--ws", str(ws.root), "--name", "pico", "--version", "1.0.0", "--root", str(tmp_path / "reg")],
        catch_exceptions=False,
    )
    assert out.exit_code == 0, out.output
    reader = open_version("pico@1.0.0", tmp_path / "reg", verify=True).reader()
    path, lo, hi = reader.video_file(0, KEY)
    _, frames = decode_video(path)
    assert len(frames) == reader.num_frames == motion.num_frames and hi == pytest.approx(motion.num_frames / reader.fps)
    want = expected_source_frames(motion.num_frames, reader.fps, ref.offset_s) % 256
    assert [colour_index(f) for f in frames] == want.tolist()


def test_video_files_roll_over_by_size(tmp_path):
    """With a 1 MB limit, noisy frames (about 0.9 KB per output frame) fill a file in about 10 episodes: the next episode
    starts file-001 at from_timestamp 0, and every file holds exactly its episodes' frames."""
    from fractions import Fraction

    import av

    from wbdata.io import sha256_file
    from wbdata.motion import VideoRef

    path, rng = tmp_path / "noise.mp4", np.random.default_rng(0)
    with av.open(str(path), "w", format="mp4") as container:
        stream = container.add_stream("libx264", rate=30, options={"crf": "10"})
        stream.width, stream.height, stream.pix_fmt, stream.time_base = 64, 48, "yuv420p", Fraction(1, 30)
        for k in range(80):
            frame = av.VideoFrame.from_ndarray(rng.integers(0, 256, (48, 64, 3), dtype=np.uint8), format="rgb24")
            frame.pts = k
            for packet in stream.encode(frame.reformat(format="yuv420p")):
                container.mux(packet)
        for packet in stream.encode(None):
            container.mux(packet)
    ref = VideoRef(str(path), sha256_file(path), 0.0)
    eps = [with_video(episode(i, 120), ref, 0.1) for i in range(16)]  # ~0.9 KB per output frame
    summary = write_dataset(tmp_path / "ds", eps, load_feature_spec().with_layout(video_files_size_in_mb=1))
    assert len(summary.video_files) >= 2
    reader = LeRobotReader(tmp_path / "ds")
    rows = reader.episodes
    per_file: dict[int, int] = {}
    for row in rows:
        file_index, lo = row[f"videos/{KEY}/file_index"], row[f"videos/{KEY}/from_timestamp"]
        assert lo == pytest.approx(per_file.get(file_index, 0) / FPS, abs=1e-12)
        per_file[file_index] = per_file.get(file_index, 0) + row["length"]
    assert sorted(per_file) == list(range(len(summary.video_files)))
    for file_index, frames in per_file.items():
        times, decoded = decode_video(tmp_path / "ds" / summary.video_files[file_index])
        assert len(decoded) == frames
        assert (tmp_path / "ds" / summary.video_files[file_index]).stat().st_size < 1.2 * 1024 * 1024
