"""The streaming LeRobot v3.0 writer: frame columns, index ranges, file rollover, stats, tasks, metadata files."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.dataset.helpers import FPS, episode, episodes
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.writer import LeRobotWriter, write_dataset


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "ds"
    eps = episodes(7)
    eps[5] = episode(5, 60, task="")  # no instruction -> the spec's default task
    summary = write_dataset(root, eps, load_feature_spec())
    return root, eps, summary, LeRobotReader(root)


def test_info_json(written):
    root, eps, summary, reader = written
    info = reader.info
    n_frames = sum(e.num_frames for e in eps)
    assert info["codebase_version"] == "v3.0" and info["fps"] == 50 and isinstance(info["fps"], int)
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (7, n_frames, 4)
    assert info["splits"] == {"train": "0:7"} and info["video_path"] is None
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["robot_type"] == "Unitree_G1_Dex3"
    assert list(info["features"])[-5:] == ["timestamp", "frame_index", "episode_index", "index", "task_index"]
    for key, ft in info["features"].items():
        assert not (key.startswith(("label.", "reference.")) and key.startswith(("observation", "action")))
        assert set(ft) >= {"dtype", "shape", "names"}
    assert summary.episodes == 7 and summary.frames == n_frames


def test_frame_columns(written):
    root, eps, _, reader = written
    data = reader.read_all()
    n = sum(e.num_frames for e in eps)
    np.testing.assert_array_equal(data["index"], np.arange(n))  # global index contiguous
    starts = np.cumsum([0] + [e.num_frames for e in eps])
    for i, e in enumerate(eps):
        sl = slice(starts[i], starts[i + 1])
        fi = np.arange(e.num_frames)
        np.testing.assert_array_equal(data["episode_index"][sl], i)
        np.testing.assert_array_equal(data["frame_index"][sl], fi)
        np.testing.assert_array_equal(data["timestamp"][sl], (fi / FPS).astype(np.float32))  # = frame_index / fps
        assert data["timestamp"].dtype == np.float32
        np.testing.assert_array_equal(data["action.uwbc"][sl], e.labels.uwbc)
        np.testing.assert_array_equal(data["observation.state"][sl, :29], e.motion.joint_pos_rad.astype(np.float32))
        np.testing.assert_array_equal(data["label.uwbc_valid"][sl], e.labels.uwbc_valid)
        np.testing.assert_array_equal(data["label.frame_valid"][sl], e.motion.frame_valid)
        task = e.task or load_feature_spec().default_task
        assert reader.tasks[data["task_index"][starts[i]]] == task


def test_episodes_parquet_ranges(written):
    root, eps, _, reader = written
    starts = np.cumsum([0] + [e.num_frames for e in eps])
    for i, row in enumerate(reader.episodes):
        assert row["episode_index"] == i and row["length"] == eps[i].num_frames
        assert (row["dataset_from_index"], row["dataset_to_index"]) == (starts[i], starts[i + 1])
        assert row["tasks"] == [eps[i].task or load_feature_spec().default_task]
        ep = reader.episode(i)  # read from the file the row names
        np.testing.assert_array_equal(ep["index"], np.arange(starts[i], starts[i + 1]))
    table = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet")
    assert "stats/action.uwbc/q99" in table.column_names and "meta/episodes/file_index" in table.column_names
    # one row group per episode in the data file (random access, as lerobot writes it)
    assert pq.ParquetFile(root / "data/chunk-000/file-000.parquet").metadata.num_row_groups == 7


def test_data_footer_has_index_statistics_only_and_filters_still_find_episodes(written):
    """The data files' footer keeps min/max for the integer (index) columns only (lerobot filters on
    episode_index); filtering by episode still selects exactly that episode's frames."""
    root, eps, _, _ = written
    (path,) = sorted((root / "data").rglob("*.parquet"))
    meta = pq.ParquetFile(path).metadata
    names = [meta.schema.column(j).path for j in range(meta.num_columns)]
    with_stats = {n for j, n in enumerate(names) if meta.row_group(0).column(j).is_stats_set}
    assert with_stats == {"frame_index", "episode_index", "index", "task_index"}
    part = pq.read_table(path, filters=[("episode_index", "=", 2)])
    assert part.num_rows == eps[2].num_frames and set(part.column("episode_index").to_pylist()) == {2}


def test_tasks_parquet(written):
    root, eps, _, reader = written
    import pandas as pd

    tasks = pd.read_parquet(root / "meta/tasks.parquet")
    assert tasks.index.name == "task" and list(tasks["task_index"]) == list(range(4))
    assert list(tasks.index) == ["task 0", "task 1", "task 2", load_feature_spec().default_task]


def test_stats_equal_numpy_over_the_data(written):
    root, eps, _, reader = written
    data = reader.read_all()
    stats = json.loads((root / "meta/stats.json").read_text())
    assert set(stats) == set(reader.features)
    for key in ("observation.state", "label.uwbc_valid", "timestamp", "index"):
        x = data[key].astype(np.float64).reshape(len(data[key]), -1)
        st = stats[key]
        np.testing.assert_array_equal(st["min"], x.min(0))
        np.testing.assert_array_equal(st["max"], x.max(0))
        np.testing.assert_allclose(st["mean"], x.mean(0), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(st["std"], x.std(0), rtol=1e-9, atol=1e-12)
        assert st["count"] == [len(x)]
        # quantiles: count-weighted mean of the per-episode quantiles (LeRobot's aggregation)
        eps_q = [np.quantile(x[data["episode_index"] == i], 0.9, axis=0) for i in range(len(eps))]
        counts = np.array([e.num_frames for e in eps], float)
        np.testing.assert_allclose(st["q90"], (counts[:, None] * eps_q).sum(0) / counts.sum(), rtol=1e-9, atol=1e-12)
    # masked features: per component over its valid frames (label.uwbc_valid per slot, label.gate_valid per frame);
    # binary / categorical UWBC slots: identity statistics (their code counts are in meta/uwbc.json)
    from wbdata.dataset.normalization import uwbc_slot_types
    from wbdata.uwbc.spec import default_spec

    continuous = np.array([t == "continuous" for t, _ in uwbc_slot_types(default_spec())])
    for key, valid in (("action.uwbc", data["label.uwbc_valid"]), ("label.gate", data["label.gate_valid"])):
        x = data[key].astype(np.float64).reshape(len(data[key]), -1)
        v = np.broadcast_to(valid.reshape(len(x), -1), x.shape)
        st = stats[key]
        assert st["count"] == [len(x)]
        for j in range(x.shape[1]):
            if key == "action.uwbc" and not continuous[j]:
                assert [st[s][j] for s in ("mean", "std", "min", "max")] == [0, 1, -1, 1]
                continue
            xj = x[v[:, j], j]
            assert st["min"][j] == xj.min() and st["max"][j] == xj.max()
            np.testing.assert_allclose([st["mean"][j], st["std"][j]], [xj.mean(), xj.std()], rtol=1e-9)
    # per-episode stats in the episodes parquet: numpy over that episode's valid frames
    ep_stats = reader.episode_stats(3)
    in_ep = data["episode_index"] == 3
    x, v = data["action.uwbc"][in_ep].astype(np.float64), data["label.uwbc_valid"][in_ep]
    for j in np.flatnonzero(continuous):
        np.testing.assert_allclose(ep_stats["action.uwbc"]["std"][j], x[v[:, j], j].std(), rtol=1e-12)
        assert ep_stats["action.uwbc"]["q01"][j] == np.quantile(x[v[:, j], j], 0.01)


def test_meta_files(written):
    root, eps, summary, reader = written
    uwbc = reader.meta_json("meta/uwbc.json")
    assert uwbc["dim"] == 56 and len(uwbc["slot_names"]) == 56 and uwbc["spec"] == "uwbc-1"
    for p in ("amo", "sonic"):
        expected = np.logical_and.reduce([e.labels.masks[p] for e in eps])
        assert uwbc["profiles"][p]["mask"] == expected.tolist()
    lineage = reader.meta_json("meta/lineage.json")
    assert [e["episode_id"] for e in lineage["episodes"]] == [e.episode_id for e in eps]
    assert lineage["episodes"][2]["lineage"]["raw_sha256"] == eps[2].lineage["raw_sha256"]
    assert lineage["dataset"]["episodes"] == 7 and len(lineage["dataset"]["robot_model_hash"]) == 64
    assert reader.meta_json("meta/modality.json")["state"]["waist"] == {
        "start": 12,
        "end": 15,
        "original_key": "observation.state",
    }
    assert summary.tasks == {"task 0": 3, "task 1": 2, "task 2": 1, load_feature_spec().default_task: 1}
    assert summary.quality["verdicts"] == {"suspect": 2, "ok": 5} and summary.episodes_without_task == 1


def test_data_and_episode_files_roll_over_by_size(tmp_path):
    spec = load_feature_spec().with_layout(data_files_size_in_mb=1, chunks_size=2)
    root = tmp_path / "ds"
    eps = [episode(i, 700) for i in range(6)]  # ~0.4 MB of data per episode
    write_dataset(root, eps, spec)
    reader = LeRobotReader(root)
    files = sorted(p.relative_to(root).as_posix() for p in reader.data_files())
    assert files[:3] == [
        "data/chunk-000/file-000.parquet",
        "data/chunk-000/file-001.parquet",
        "data/chunk-001/file-000.parquet",
    ]
    assert all((root / f).stat().st_size < 1.1 * 1024 * 1024 for f in files)
    start = 0
    for i, row in enumerate(reader.episodes):
        path = root / reader.info["data_path"].format(
            chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]
        )
        idx = pq.read_table(path, columns=["episode_index", "index"]).to_pydict()
        assert idx["index"][idx["episode_index"].index(i)] == start == row["dataset_from_index"]
        start += row["length"]
    data = reader.read_all(["index"])
    np.testing.assert_array_equal(data["index"], np.arange(start))


def test_inconsistent_episode_is_refused_and_nothing_is_finalised(tmp_path):
    root = tmp_path / "ds"
    with pytest.raises(DatasetError, match="episode 'capture0001/0'.*30 fps"):
        with LeRobotWriter(root, load_feature_spec()) as writer:
            writer.add(episode(0))
            writer.add(episode(1, fps=30.0))
    assert not (root / "meta/info.json").exists()
    with pytest.raises(DatasetError, match="given twice"):
        write_dataset(tmp_path / "d2", [episode(0), episode(0)], load_feature_spec())
    with pytest.raises(DatasetError, match="no mask for profile 'gear_wbc'"):
        write_dataset(tmp_path / "d3", [episode(0)], load_feature_spec(), profiles=["gear_wbc"])
    with pytest.raises(DatasetError, match="at least one episode"):
        write_dataset(tmp_path / "d4", [], load_feature_spec())
    (tmp_path / "d5").mkdir()
    (tmp_path / "d5" / "x").write_text("")
    with pytest.raises(DatasetError, match="not empty"):
        LeRobotWriter(tmp_path / "d5", load_feature_spec())


def test_files_roll_over_by_episode_count(tmp_path, monkeypatch):
    import wbdata.dataset.writer as writer

    monkeypatch.setattr(writer, "EPISODE_ROWS_PER_FLUSH", 2)
    spec = load_feature_spec().with_layout(max_episodes_per_file=4)
    root = tmp_path / "ds"
    write_dataset(root, episodes(9, 20), spec)
    reader = LeRobotReader(root)
    assert [(r["data/chunk_index"], r["data/file_index"]) for r in reader.episodes] == [(0, i // 4) for i in range(9)]
    meta_files = sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet"))
    assert [pq.read_metadata(p).num_rows for p in meta_files] == [4, 4, 1]
    for i, path in enumerate(meta_files):
        rows = pq.read_table(path, columns=["episode_index", "meta/episodes/file_index"]).to_pydict()
        assert rows["meta/episodes/file_index"] == [i] * len(rows["episode_index"])  # each row names its own file
    assert reader.num_episodes == len(reader.episodes) == 9
