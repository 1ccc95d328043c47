"""What keeps publish memory flat in the number of episodes: the data card's gate distribution read one row group at
a time with exact streamed quantiles (never every frame at once), and an episodes parquet whose footer (which
pyarrow holds in memory until the file closes) has few row groups and min/max only for the index columns."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

import wbdata.dataset.quantiles as quantiles
from tests.dataset.helpers import episode
from wbdata.dataset.cards import gate_distribution_text
from wbdata.dataset.feature_spec import load_feature_spec
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.writer import EPISODE_ROWS_PER_FLUSH, write_dataset
from wbdata.uwbc.gate import format_gate_distribution, gate_distribution

QUANTILES = (0.0, 0.1, 0.25, 0.333, 0.5, 0.75, 0.9, 1.0)


def _values(name: str) -> np.ndarray:
    rng = np.random.default_rng(7)
    return {
        "uniform": rng.random(50_001),
        "mostly zero": np.where(rng.random(40_000) < 0.7, 0.0, rng.random(40_000)),
        "one tight cluster": np.concatenate([np.full(20_000, 0.5), 0.5 + 1e-12 * rng.random(20_000), [0.0, 1.0]]),
        "two far-apart values": np.concatenate([np.zeros(5_000), np.full(5_000, 1e-300)]),
        "float32 values": rng.random(20_000).astype(np.float32).astype(np.float64),
        "one value": np.array([0.3]),
        "two values": np.array([0.9, 0.2]),
        "constant": np.full(1_000, 0.25),
    }[name]


@pytest.mark.parametrize(
    "name",
    ["uniform", "mostly zero", "one tight cluster", "two far-apart values", "float32 values", "one value",
     "two values", "constant"],
)  # fmt: skip
def test_streamed_quantiles_are_numpys_exactly_in_a_few_passes(name, monkeypatch):
    monkeypatch.setattr(quantiles, "SELECT_SORT_AT_MOST", 64)  # histogram passes, not one sort of everything
    x = _values(name)
    batches = np.array_split(x, 7)
    reads = []

    def passes():
        reads.append(1)
        return iter(batches)

    got = quantiles.streamed_quantiles(passes, QUANTILES, len(x), float(x.min()), float(x.max()))
    assert np.array_equal(got, np.quantile(x, QUANTILES))
    assert len(reads) <= 4


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """25 episodes of different lengths (gate, validity and arm capability as labelled)."""
    root = tmp_path_factory.mktemp("memory") / "ds"
    write_dataset(root, (episode(i, 150 + 37 * i) for i in range(25)), load_feature_spec())
    return LeRobotReader(root)


def test_the_card_gate_distribution_is_the_all_frames_one_without_loading_them(dataset, monkeypatch):
    columns = dataset.read_all(["label.gate", "label.gate_valid", "label.gate_c_arm_m_s"])
    valid = columns["label.gate_valid"].astype(bool) & (columns["label.gate_c_arm_m_s"] > 0).any(axis=1)
    expected = format_gate_distribution(gate_distribution(columns["label.gate"], valid))

    def no_read_all(*args, **kwargs):
        raise AssertionError("the card read every frame at once")

    monkeypatch.setattr(LeRobotReader, "read_all", no_read_all)
    assert gate_distribution_text(dataset) == expected
    assert "frames with a task direction" in expected


def test_the_episodes_footer_has_few_row_groups_and_index_statistics_only(dataset):
    (path,) = sorted((dataset.root / "meta/episodes").rglob("*.parquet"))
    meta = pq.ParquetFile(path).metadata
    assert meta.num_rows == 25 and meta.num_row_groups == -(-25 // EPISODE_ROWS_PER_FLUSH)
    names = [meta.schema.column(j).path for j in range(meta.num_columns)]
    with_stats = {n for j, n in enumerate(names) if meta.row_group(0).column(j).is_stats_set}
    assert "episode_index" in with_stats and not any(n.startswith("stats/") for n in with_stats)
    assert any(n.startswith("stats/") for n in names)
    # a reader's filter on the episode index still finds each row
    assert dataset.episode_stats(24)["action.uwbc"]["mean"] == pytest.approx(
        pq.read_table(path, filters=[("episode_index", "=", 24)]).column("stats/action.uwbc/mean").to_pylist()[0]
    )
