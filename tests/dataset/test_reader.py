"""The pyarrow reader: an episode's columns, its statistics row, a profile's UWBC vector, and clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.dataset.helpers import episodes
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.metadata import INFO_PATH, UWBC_PATH
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.writer import write_dataset


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "ds"
    eps = episodes(3)
    write_dataset(root, eps, load_feature_spec())
    return root, eps


def test_episode_columns_and_stats(written):
    root, eps = written
    reader = LeRobotReader(root)
    assert (reader.num_episodes, reader.fps, reader.num_frames) == (3, 50, sum(e.num_frames for e in eps))
    cols = reader.episode(1, ["action.uwbc", "frame_index"])
    assert set(cols) == {"action.uwbc", "frame_index"}
    np.testing.assert_array_equal(cols["action.uwbc"], eps[1].labels.uwbc)
    np.testing.assert_array_equal(cols["frame_index"], np.arange(eps[1].num_frames))
    stats = reader.episode_stats(2)
    root_pos = eps[2].motion.root_pos_world_m.astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(stats["reference.root_pos_world_m"]["max"], root_pos.max(axis=0))
    assert stats["reference.root_pos_world_m"]["count"] == [eps[2].num_frames]
    assert reader.tasks == ["task 0", "task 1", "task 2"]  # by task_index = order of first appearance


def test_uwbc_for_profile(written):
    root, eps = written
    reader = LeRobotReader(root)
    meta = reader.meta_json(UWBC_PATH)
    values, valid, mask = reader.uwbc_for_profile("sonic", 0)
    assert mask.tolist() == meta["profiles"]["sonic"]["mask"]
    start = values.shape[1] - eps[0].labels.residual_width
    np.testing.assert_array_equal(values[:, :start], eps[0].labels.uwbc[:, :start])
    np.testing.assert_array_equal(values[:, start:], eps[0].labels.residuals["sonic"])
    np.testing.assert_array_equal(valid[:, start:], eps[0].labels.residuals_valid["sonic"])


def test_errors_name_the_dataset(written, tmp_path):
    root, _ = written
    reader = LeRobotReader(root)
    with pytest.raises(DatasetError, match="no episode 3 \\(3 episodes\\)"):
        reader.episode(3)
    with pytest.raises(DatasetError, match="no video feature 'observation.images.head'"):
        reader.video_file(0, "observation.images.head")
    with pytest.raises(DatasetError, match="meta/nope.json: unreadable"):
        reader.meta_json("meta/nope.json")
    with pytest.raises(DatasetError, match="not a readable LeRobot v3.0 dataset"):
        LeRobotReader(tmp_path)
    copy = tmp_path / "old"
    (copy / "meta").mkdir(parents=True)
    for rel in ("meta/stats.json", "meta/tasks.parquet"):
        (copy / rel).write_bytes((root / rel).read_bytes())
    info = json.loads((root / INFO_PATH).read_text())
    (copy / INFO_PATH).write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    with pytest.raises(DatasetError, match="codebase_version 'v2.1', expected v3.0"):
        LeRobotReader(copy)
