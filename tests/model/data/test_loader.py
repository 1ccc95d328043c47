"""model/data/loader.py: rows read per row group with column projection equal the published data; the seeded order
resumes exactly from a checkpointed state; 2 workers give the batches of 0 workers; ranks partition the stream."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from model.data.loader import BatchStream, ParquetRows, ResumableSampler, WamDataset, collate, epoch_order
from model.data.source import open_pinned
from tests.model.conftest import TINY_LENGTHS
from wbdata.dataset import open_version


@pytest.fixture(scope="module")
def dataset(published):
    return WamDataset(open_pinned(published.ref, published.root, verify=False), "amo", 8)


def _assert_batches_equal(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], torch.Tensor):
            assert torch.equal(a[key], b[key]), key
        else:
            assert a[key] == b[key], key


def _take(stream, n):
    out = []
    for batch in stream:
        out.append(batch)
        if len(out) == n:
            break
    return out


def test_rows_across_files_and_row_groups_equal_the_published_data(published):
    source = open_pinned(published.ref, published.root, verify=False)
    everything = open_version(published.ref, published.root).reader().read_all()
    rows = ParquetRows(source.episodes)
    cols = ["action.uwbc", "index", "label.gate"]
    for ep in source.episodes:
        got = rows.read(ep["data_file"], ep["dataset_from_index"], ep["dataset_to_index"], cols)
        assert set(got) == set(cols)  # column projection: nothing else is read
        sl = slice(ep["dataset_from_index"], ep["dataset_to_index"])
        for key in cols:
            np.testing.assert_array_equal(got[key], everything[key][sl], err_msg=key)
    # a range inside one episode's row group, and one spanning the two row groups of a file
    f0 = source.episodes[0]["data_file"]
    np.testing.assert_array_equal(rows.read(f0, 38, 45, ["index"])["index"], np.arange(38, 45))


def test_the_dataset_covers_every_frame_once(dataset):
    assert len(dataset) == sum(TINY_LENGTHS)
    seen = [(int(dataset[i]["episode_index"]), int(dataset[i]["frame_index"])) for i in range(len(dataset))]
    assert seen == [(e, t) for e, n in enumerate(TINY_LENGTHS) for t in range(n)]


def test_the_dataset_holds_no_data_and_a_bounded_cache(published):
    ds = WamDataset(open_pinned(published.ref, published.root, verify=False), "amo", 8, cache_episodes=2)
    for i in range(0, len(ds), 7):
        ds[i]
    assert len(ds._cache) == 2
    assert len(pickle.dumps(ds)) < 200_000  # what a worker receives: metadata and statistics, no frames


def test_each_epoch_is_a_seeded_permutation():
    a, b = epoch_order(100, 7, 0), epoch_order(100, 7, 1)
    assert sorted(a) == list(range(100)) == sorted(b) and not np.array_equal(a, b)
    np.testing.assert_array_equal(a, epoch_order(100, 7, 0))
    assert not np.array_equal(a, epoch_order(100, 8, 0))


def test_the_sampler_resumes_its_stream_from_its_state():
    s = ResumableSampler(10, 3)
    it = iter(s)
    head = [next(it) for _ in range(13)]  # crosses into epoch 1
    state = s.state_dict()
    assert state == {"seed": 3, "epoch": 1, "position": 3, "num_items": 10}
    tail = [next(it) for _ in range(9)]
    again = ResumableSampler(10, 3)
    again.load_state_dict(state)
    it2 = iter(again)
    assert [next(it2) for _ in range(9)] == tail
    assert head[:10] == epoch_order(10, 3, 0).tolist() and head[10:] == epoch_order(10, 3, 1)[:3].tolist()
    with pytest.raises(ValueError, match="seed 3: this sampler has 10 items, seed 4"):
        ResumableSampler(10, 4).load_state_dict(state)


def test_ranks_partition_the_global_stream():
    full = iter(ResumableSampler(12, 5))
    ranks = [iter(ResumableSampler(12, 5, rank=r, world_size=3)) for r in range(3)]
    stream = [next(full) for _ in range(24)]
    for r, it in enumerate(ranks):
        assert [next(it) for _ in range(8)] == stream[r::3]


def test_a_batch_stream_resumes_with_the_next_batch(dataset):
    reference = _take(BatchStream(dataset, 16, seed=11), 14)  # 224 samples: crosses the 190-sample epoch
    first = BatchStream(dataset, 16, seed=11)
    _take(first, 9)
    state = first.state_dict()
    assert state["epoch"] == 0 and state["position"] == 144
    resumed = _take(BatchStream(dataset, 16, seed=11, state=state), 5)
    for a, b in zip(reference[9:], resumed):
        _assert_batches_equal(a, b)


def test_two_workers_give_the_batches_of_zero_workers(dataset):
    zero = _take(BatchStream(dataset, 8, seed=2, num_workers=0), 6)
    two_stream = BatchStream(dataset, 8, seed=2, num_workers=2)
    two = _take(two_stream, 6)
    for a, b in zip(zero, two):
        _assert_batches_equal(a, b)
    assert two_stream.state_dict()["position"] == 48


def test_the_batch_has_the_contract_shapes(dataset):
    batch = collate([dataset[i] for i in (0, 50, 100)])
    assert batch["state"].shape == (3, 82) and batch["state"].dtype == torch.float32
    assert batch["manipulation"].shape == (3, 8, 28) and batch["manipulation_mask"].dtype == torch.bool
    assert batch["uwbc"].shape == (3, 8, 56) and batch["uwbc_mask"].shape == (3, 8, 56)
    assert batch["is_pad"].shape == (3, 8) and batch["gate"].shape == (3,)
    assert batch["episode_index"].dtype == torch.int64 and batch["frame_index"].tolist() == [0, 10, 13]
    assert batch["instruction"] == [dataset[0]["instruction"], dataset[50]["instruction"], dataset[100]["instruction"]]
    assert "images" not in batch  # this version has no cameras


def test_a_grouped_epoch_shuffles_frames_within_groups_of_episodes():
    starts = np.array([0, 5, 12, 20, 21, 30, 42])  # six episodes
    order = epoch_order(42, 1, 0, group_starts=starts, episodes_per_group=2)
    assert sorted(order) == list(range(42))
    np.testing.assert_array_equal(order, epoch_order(42, 1, 0, group_starts=starts, episodes_per_group=2))
    episode_of = np.searchsorted(starts, order, side="right") - 1
    by_first_appearance = list(dict.fromkeys(episode_of.tolist()))
    pos = 0
    for g in range(3):  # each group is exactly the frames of two episodes, then the next group starts
        members = by_first_appearance[2 * g : 2 * g + 2]
        size = sum(int(starts[e + 1] - starts[e]) for e in members)
        assert set(episode_of[pos : pos + size].tolist()) == set(members)
        pos += size
    assert pos == 42
    assert not np.array_equal(order, np.sort(order))  # frames are shuffled inside a group


def test_the_stream_reads_each_episode_about_once_per_group(published):
    ds = WamDataset(open_pinned(published.ref, published.root, verify=False), "amo", 8, cache_episodes=1)
    stream = BatchStream(ds, 10, seed=4, episodes_per_group=2)
    assert ds.cache_episodes == 4
    reads = []
    original = ds.episode_arrays

    def counting(k):
        if int(ds.episodes[k]["episode_index"]) not in ds._cache:
            reads.append(k)
        return original(k)

    ds.episode_arrays = counting
    _take(stream, 19)  # one epoch: 190 frames
    assert len(reads) == len(TINY_LENGTHS)


def test_a_published_versions_batch_drives_the_tiny_model(published):
    """The loader's batch is what WholeBodyWAM.loss consumes (real data reaches the model only this way)."""
    from tests.model.batches import tiny_model

    model = tiny_model()
    ds = WamDataset(open_pinned(published.ref, published.root, verify=False), "amo", model.config.horizon)
    batch = next(iter(BatchStream(ds, 4, seed=0)))
    out = model.loss(batch, generator=torch.Generator().manual_seed(0))
    assert torch.isfinite(out.loss) and set(out.terms) == {"manipulation", "uwbc"}
    out.loss.backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad and p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)
