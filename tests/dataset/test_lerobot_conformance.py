"""Conformance with the real LeRobot loader: a version we published, loaded by ``LeRobotDataset(repo_id, root=path)``
of lerobot 0.6.1 (in its own Python 3.12 venv, tests/dataset/lerobot_venv.py), reads back exactly our values:
frames with ``delta_timestamps`` windows and padding at episode edges, episode filtering, tasks, metadata, stats,
policy feature typing (labels are not model inputs) and Hub tag parsing; a DataLoader batch works.

Runs when ``$WBDATA_LEROBOT_CONFORMANCE=1`` (installing the venv if needed: ~5 GB, minutes) or when the venv already
exists; skipped otherwise.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tests.dataset.helpers import FPS, colour_index, episode, expected_source_frames, write_index_video
from tests.dataset.lerobot_venv import ensure_venv, run_probe, venv_python, venv_ready
from wbdata.dataset.columns import resolve_schema
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.publishing import publish
from wbdata.dataset.refs import hub_tag

CONFORMANCE_ENV = "WBDATA_LEROBOT_CONFORMANCE"
PROBE = Path(__file__).with_name("lerobot_probe.py")
REPO_ID = "wbdata/g1_conformance"

pytestmark = pytest.mark.skipif(
    not (os.environ.get(CONFORMANCE_ENV) == "1" or venv_python().is_file()),
    reason=f"set {CONFORMANCE_ENV}=1 to install lerobot 0.6.1 into a Python 3.12 venv and run the conformance test",
)

DELTAS = {
    "observation.state": [-2 / FPS, -1 / FPS, 0.0],
    "action.uwbc": [0.0, 1 / FPS, 2 / FPS, 3 / FPS],
    "action.manipulation": [0.0, 1 / FPS],
    "label.gate": [-1 / FPS, 0.0],
}


@pytest.fixture(scope="module")
def probed(tmp_path_factory):
    if os.environ.get(CONFORMANCE_ENV) != "1" and not venv_ready():
        pytest.skip(
            f"the lerobot venv at {venv_python().parent.parent} does not import lerobot 0.6.1; set "
            f"{CONFORMANCE_ENV}=1 to rebuild it"
        )
    try:
        venv = ensure_venv()
    except RuntimeError as exc:
        pytest.fail(f"cannot prepare the lerobot venv: {exc}")
    tmp = tmp_path_factory.mktemp("conformance")
    spec = load_feature_spec().with_layout(data_files_size_in_mb=1)
    eps = [episode(0, 700), episode(1, 650, task="pick up the box"), episode(2, 90), episode(3, 700)]
    version = publish("g1_conformance", "1.0.0", eps, tmp / "reg", spec=spec)
    starts = np.cumsum([0] + [e.num_frames for e in eps])
    indices = [0, 1, int(starts[1]) - 1, int(starts[1]), int(starts[2]) + 45, int(starts[3]) + 1, int(starts[-1]) - 1]
    query = {
        "repo_id": REPO_ID,
        "delta_timestamps": DELTAS,
        "indices": indices,
        "episodes": [1, 2],
        "hub_tag": hub_tag("1.0.0"),
        "write_root": str(tmp / "written_by_lerobot"),
    }
    video_eps = _video_episodes(tmp)
    video_version = publish("g1_video", "1.0.0", video_eps, tmp / "reg", spec=load_feature_spec())
    video_indices = [0, 7, 59, 60, 61, 100]
    query["video"] = {
        "root": str(video_version.path),
        "repo_id": "wbdata/g1_video",
        "key": VIDEO_KEY,
        "indices": video_indices,
    }
    rendered = _rendered_version(tmp)
    query["cameras"] = {"root": str(rendered.path), "repo_id": "wbdata/g1_rendered", "indices": RENDERED_INDICES}
    (tmp / "query.json").write_text(json.dumps(query))
    proc = run_probe(venv, PROBE, [str(version.path), str(tmp / "query.json"), str(tmp / "out.json")], tmp)
    assert proc.returncode == 0, proc.stderr[-4000:]
    out = json.loads((tmp / "out.json").read_text())
    out["write_root"] = query["write_root"]
    out["video_episodes"] = video_eps
    out["rendered_path"] = str(rendered.path)
    return version, eps, starts, indices, out


RENDERED_CAMERAS = ("head", "left_wrist", "right_wrist")
RENDERED_SIZE = (32, 24)
RENDERED_LENGTHS = (8, 6)
RENDERED_INDICES = [0, 5, 7, 8, 13]


def _rendered_version(tmp):
    """Two mocap-like episodes (no recorded video) published with the three rig cameras rendered (api.publish)."""
    from wbdata import api

    eps = [episode(4 + i, n) for i, n in enumerate(RENDERED_LENGTHS)]
    return api.publish(
        eps,
        name="g1_rendered",
        version="1.0.0",
        root=tmp / "reg",
        render_cameras=RENDERED_CAMERAS,
        render_size=RENDERED_SIZE,
    )


VIDEO_KEY = "observation.images.head"
VIDEO_OFFSETS_S = (0.2, 0.0)


def _video_episodes(tmp):
    """Two 50 fps episodes (60 and 50 frames) over two synthetic 30 fps videos whose frames encode their index."""
    import dataclasses

    refs = [write_index_video(tmp / "a.mp4", 60), write_index_video(tmp / "b.mp4", 60, blue=200)]
    return [
        dataclasses.replace(episode(i, n), videos={"head": dataclasses.replace(r, offset_s=o)})
        for i, (n, r, o) in enumerate(zip((60, 50), refs, VIDEO_OFFSETS_S))
    ]


def _ours(version):
    return version.reader().read_all()


def test_metadata(probed):
    version, eps, starts, _, out = probed
    reader = version.reader()
    assert out["len"] == starts[-1] and out["num_episodes"] == 4 and out["fps"] == 50
    assert out["codebase_version"] == "v3.0" and out["robot_type"] == "Unitree_G1_Dex3"
    assert out["tasks"] == reader.tasks == ["task 0", "pick up the box", "task 2"]
    assert {k: (v["dtype"], v["shape"], v["names"]) for k, v in out["features"].items()} == {
        k: (v["dtype"], v["shape"], v["names"]) for k, v in reader.features.items()
    }
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in out["episodes"]] == list(
        zip(starts[:-1], starts[1:])
    )
    assert len({(e["data/chunk_index"], e["data/file_index"]) for e in out["episodes"]}) > 1  # several data files
    assert [e["tasks"] for e in out["episodes"]] == [[t] for t in ("task 0", "pick up the box", "task 2", "task 0")]
    for key, stats in reader.stats.items():
        assert out["stats"][key] == stats, key


def test_frames_with_delta_timestamps_equal_ours(probed):
    version, eps, starts, indices, out = probed
    ours = _ours(version)
    episode_of = np.searchsorted(starts, np.arange(starts[-1]), side="right") - 1
    for i in indices:
        item = out["items"][str(i)]
        e = episode_of[i]
        lo, hi = starts[e], starts[e + 1]
        assert item["index"]["data"] == i and item["episode_index"]["data"] == e
        assert item["frame_index"]["data"] == i - lo
        assert np.float32(item["timestamp"]["data"]) == np.float32((i - lo) / FPS)
        assert item["task"] == version.reader().tasks[ours["task_index"][i]]
        for key, arr in ours.items():
            if key in DELTAS:
                deltas = [round(d * FPS) for d in DELTAS[key]]
                rows = [min(max(i + d, lo), hi - 1) for d in deltas]
                np.testing.assert_array_equal(np.asarray(item[key]["data"], dtype=arr.dtype), arr[rows], err_msg=key)
                assert item[f"{key}_is_pad"]["data"] == [not lo <= i + d < hi for d in deltas]
            else:
                np.testing.assert_array_equal(np.asarray(item[key]["data"], dtype=arr.dtype), arr[i], err_msg=key)
            assert item[key]["dtype"] == {"float32": "float32", "bool": "bool", "int64": "int64"}[str(arr.dtype)]


def test_frames_equal_the_input_episodes(probed):
    version, eps, starts, indices, out = probed
    schema = resolve_schema(load_feature_spec(), eps[0])
    for i in indices:
        e = int(np.searchsorted(starts, i, side="right") - 1)
        t = i - starts[e]
        item, ep = out["items"][str(i)], eps[e]
        state = np.asarray(item["observation.state"]["data"], np.float32)[-1]  # delta 0 is the last in the window
        np.testing.assert_array_equal(state[:29], ep.motion.joint_pos_rad[t].astype(np.float32))
        np.testing.assert_array_equal(state[29:], ep.motion.hand_joint_pos[t].astype(np.float32))
        np.testing.assert_array_equal(np.asarray(item["action.uwbc"]["data"], np.float32)[0], ep.labels.uwbc[t])
        np.testing.assert_array_equal(item["label.uwbc_valid"]["data"], ep.labels.uwbc_valid[t])
        # LeRobot's action: the manipulation stream, then the 56 slots, 0 where invalid
        valid = np.concatenate([ep.labels.manipulation_valid[t], ep.labels.uwbc_valid[t]])
        expected = np.where(valid, np.concatenate([ep.labels.manipulation[t], ep.labels.uwbc[t]]), 0)
        np.testing.assert_array_equal(np.asarray(item["action"]["data"], np.float32), expected.astype(np.float32))
        np.testing.assert_array_equal(item["label.action_valid"]["data"], valid)
        obs = ep.observation
        for key, value in (
            ("observation.joint_vel_rad_s", obs.joint_vel_rad_s),
            ("observation.imu_gravity_pelvis", obs.gravity_pelvis),
            ("observation.imu_ang_vel_pelvis_rad_s", obs.ang_vel_pelvis_rad_s),
            ("observation.odometry_heading_episode", obs.heading_sin_cos_episode),
            ("observation.odometry_pelvis_xy_episode_m", obs.pelvis_xy_episode_m),
        ):
            np.testing.assert_array_equal(
                np.asarray(item[key]["data"], np.float32), value[t].astype(np.float32), err_msg=key
            )
        residuals = np.concatenate([ep.labels.residuals[p] for p in sorted(ep.labels.residuals)], axis=1)
        np.testing.assert_array_equal(np.asarray(item["label.uwbc_residuals"]["data"], np.float32), residuals[t])
        gate = ep.labels.gate[t]
        assert np.float32(item["label.gate"]["data"][-1]) == (gate if np.isfinite(gate) else 0.0)
        np.testing.assert_array_equal(
            np.asarray(item["reference.root_quat_world_wxyz"]["data"], np.float32),
            ep.motion.root_quat_world_wxyz[t].astype(np.float32),
        )
    assert schema.feature("observation.state").names == tuple(out["features"]["observation.state"]["names"])
    assert schema.feature("action").names == tuple(out["features"]["action"]["names"])


def test_episode_subset_dataloader_and_policy_features(probed):
    version, eps, starts, _, out = probed
    assert out["subset"]["len"] == eps[1].num_frames + eps[2].num_frames
    assert out["subset"]["first"]["index"]["data"] == starts[1]
    assert out["batch_shapes"]["action.uwbc"] == [16, 4, 56] and out["batch_shapes"]["observation.state"] == [16, 3, 43]
    # LeRobot's policy typing: observation.* -> STATE, action.* -> ACTION, and none of our label/reference columns
    observed = (
        "observation.state",
        "observation.joint_vel_rad_s",
        "observation.imu_gravity_pelvis",
        "observation.imu_ang_vel_pelvis_rad_s",
        "observation.odometry_heading_episode",
        "observation.odometry_pelvis_xy_episode_m",
    )
    assert out["policy_features"] == {
        **{k: "FeatureType.STATE" for k in observed},
        "action": "FeatureType.ACTION",  # the one stock policies train on (PreTrainedConfig.action_feature)
        "action.uwbc": "FeatureType.ACTION",
        "action.manipulation": "FeatureType.ACTION",
    }
    assert out["tag_is_codebase_version"] == {hub_tag("1.0.0"): False, "v3.0": True}


def test_our_reader_reads_a_dataset_lerobot_wrote(probed):
    from wbdata.dataset.reader import LeRobotReader

    *_, out = probed
    reader = LeRobotReader(out["write_root"])
    frames = out["written"]
    assert reader.num_episodes == 2 and reader.num_frames == len(frames) == 11 and reader.fps == 30
    assert reader.tasks == ["written task 0", "written task 1"]
    data = reader.read_all()
    np.testing.assert_array_equal(
        data["observation.state"], np.array([f["observation.state"] for f in frames], np.float32)
    )
    np.testing.assert_array_equal(data["label.flag"], [f["label.flag"][0] for f in frames])
    np.testing.assert_array_equal(reader.episode(1)["index"], np.arange(5, 11))


def test_lerobot_decodes_our_video_frames(probed):
    """LeRobotDataset(video_backend="pyav") finds each frame via videos/<key>/from_timestamp + timestamp (within its
    1e-4 s tolerance) and decodes the nearest source frame we wrote (flat colours: h264 loss far below a step)."""
    *_, out = probed
    video, eps = out["video"], out["video_episodes"]
    assert video["len"] == 110 and video["video_keys"] == [VIDEO_KEY] == video["camera_keys"]
    assert video["stats_shape"] == [3, 1, 1] and video["policy_features"][VIDEO_KEY] == "FeatureType.VISUAL"
    starts = [0, eps[0].num_frames]
    for i, item in video["items"].items():
        e = 0 if int(i) < starts[1] else 1
        t = int(i) - starts[e]
        assert item["episode_index"] == e and item["shape"] == [3, 48, 64] and item["dtype"] == "float32"
        assert np.float32(item["timestamp"]) == np.float32(t / FPS)
        want = expected_source_frames(eps[e].num_frames, FPS, VIDEO_OFFSETS_S[e])[t]
        mean = np.asarray(item["mean_rgb"]) * 255
        assert colour_index(mean[None, :]) == want, i
        assert abs(mean[2] - (128, 200)[e]) < 6


def test_lerobot_decodes_our_rendered_camera_features(probed):
    """The rendered views of a published version are camera features to lerobot (VISUAL inputs of a policy) and
    LeRobotDataset(video_backend="pyav") decodes every one at every frame: (3, H, W) float in [0, 1], the frame we
    encoded for that index (its per-channel mean equals our own decode of the file)."""
    from tests.dataset.helpers import decode_video
    from wbdata.dataset.reader import LeRobotReader

    *_, out = probed
    cams = out["cameras"]
    keys = [f"observation.images.{c}" for c in RENDERED_CAMERAS]
    assert cams["len"] == sum(RENDERED_LENGTHS) and cams["fps"] == FPS and sorted(cams["camera_keys"]) == sorted(keys)
    assert {k: cams["policy_features"][k] for k in keys} == {k: "FeatureType.VISUAL" for k in keys}
    reader = LeRobotReader(out["rendered_path"])
    ours = {k: decode_video(reader.video_file(0, k)[0])[1] for k in keys}
    width, height = RENDERED_SIZE
    for i in RENDERED_INDICES:
        item = cams["items"][str(i)]
        assert item["episode_index"] == (0 if i < RENDERED_LENGTHS[0] else 1)
        for key in keys:
            frame = item[key]
            assert frame["shape"] == [3, height, width] and frame["dtype"] == "float32"
            assert frame["std"] > 0.02  # a rendered scene, not a blank frame
            mean = np.asarray(frame["mean_rgb"]) * 255
            np.testing.assert_allclose(mean, ours[key][i].reshape(-1, 3).mean(axis=0), atol=1.0, err_msg=f"{key} {i}")
