"""Statistics: per-episode numbers equal numpy's; the streamed dataset statistics equal numpy over all the data
(min, max, mean, std, count) and LeRobot's count-weighted aggregation of per-episode quantiles."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.dataset.stats import RunningStats, episode_stats

QS = (0.01, 0.10, 0.50, 0.90, 0.99)
KEYS = ("q01", "q10", "q50", "q90", "q99")


def _episodes(seed=0):
    rng = np.random.default_rng(seed)
    # different lengths, offsets and spreads per episode, so pooled != mean of per-episode numbers
    return [(rng.normal(size=(n, 4)) * (1 + i) + 3 * i).astype(np.float32) for i, n in enumerate([5, 120, 37, 2, 300])]


def test_episode_stats_equal_numpy():
    x = _episodes()[1]
    st = episode_stats(x, QS, KEYS)
    x64 = x.astype(np.float64)
    np.testing.assert_array_equal(st["min"], x64.min(0))
    np.testing.assert_array_equal(st["max"], x64.max(0))
    np.testing.assert_allclose(st["mean"], x64.mean(0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(st["std"], x64.std(0), rtol=1e-12)
    for q, k in zip(QS, KEYS):
        np.testing.assert_array_equal(st[k], np.quantile(x64, q, axis=0))
    assert st["count"].tolist() == [120] and st["count"].dtype == np.int64


def test_bool_columns_give_fractions():
    x = np.array([[True, False], [True, True], [False, True], [True, True]])
    st = episode_stats(x, QS, KEYS)
    assert st["mean"].tolist() == [0.75, 0.75] and st["min"].tolist() == [0.0, 0.0]


def test_running_stats_equal_numpy_over_all_frames():
    eps = _episodes()
    acc = RunningStats(KEYS)
    for x in eps:
        acc.add(episode_stats(x, QS, KEYS))
    out = acc.result()
    pooled = np.concatenate(eps).astype(np.float64)
    np.testing.assert_array_equal(out["min"], pooled.min(0))
    np.testing.assert_array_equal(out["max"], pooled.max(0))
    np.testing.assert_allclose(out["mean"], pooled.mean(0), rtol=1e-12)
    np.testing.assert_allclose(out["std"], pooled.std(0), rtol=1e-10)
    assert out["count"].tolist() == [len(pooled)]
    # quantiles: LeRobot's aggregate_stats = sum_i count_i * q_i / N over the per-episode quantiles
    counts = np.array([len(x) for x in eps], float)
    for q, k in zip(QS, KEYS):
        per_episode = np.stack([np.quantile(x.astype(np.float64), q, axis=0) for x in eps])
        np.testing.assert_allclose(out[k], (counts[:, None] * per_episode).sum(0) / counts.sum(), rtol=1e-12)
    assert not np.allclose(out["q50"], np.quantile(pooled, 0.5, axis=0))  # it is not the pooled median


def test_running_stats_need_an_episode():
    with pytest.raises(ValueError, match="no episode"):
        RunningStats(KEYS).result()


# ------------------------------------------------------------------------------------------------- validity, types
from wbdata.dataset.normalization import ColumnPlan
from wbdata.dataset.stats import CodeCounts, DatasetStats, masked_episode_stats, masked_quantiles


def test_masked_stats_known_answer():
    # component 0 valid on frames 0, 1, 3 (values 1, 3, 8 -> mean 4, population var ((-3)^2 + 1 + 16)/3 = 26/3);
    # component 1 valid on frame 2 only (value 5 -> mean 5, std 0); component 2 never valid
    x = np.array([[1.0, 100.0, 7.0], [3.0, -100.0, 7.0], [1000.0, 5.0, 7.0], [8.0, 0.0, 7.0]])
    v = np.array([[1, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]], bool)
    st, n = masked_episode_stats(x, v, QS, KEYS)
    assert n.tolist() == [3, 1, 0] and st["count"].tolist() == [4]
    assert st["mean"][:2].tolist() == [4.0, 5.0]
    np.testing.assert_allclose(st["std"][:2], [np.sqrt(26 / 3), 0.0], rtol=1e-15)
    assert st["min"][:2].tolist() == [1.0, 5.0] and st["max"][:2].tolist() == [8.0, 5.0]
    assert st["q50"][:2].tolist() == [3.0, 5.0]
    # never valid: the identity statistics of schemas/dataset/normalization.yaml
    assert [st[k][2] for k in ("mean", "std", "min", "max", "q01", "q50", "q99")] == [0, 1, -1, 1, -1, 0, 1]


def test_masked_quantiles_equal_numpy_over_the_valid_rows():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(97, 9))
    v = rng.random((97, 9)) > rng.random(9)  # a different valid fraction per column
    v[:, 0] = True
    v[:, 1] = False
    v[:3, 1] = True  # three valid rows
    qs = masked_quantiles(x, v, QS)
    for j in range(9):
        np.testing.assert_array_equal(qs[:, j], np.quantile(x[v[:, j], j], QS))


def test_per_frame_validity_broadcasts():
    x = np.array([[1.0, 10.0], [2.0, 20.0], [9.0, 90.0]])
    st, n = masked_episode_stats(x, np.array([True, True, False]), QS, KEYS)
    assert n.tolist() == [2, 2] and st["mean"].tolist() == [1.5, 15.0] and st["max"].tolist() == [2.0, 20.0]


def test_running_masked_stats_equal_numpy_over_valid_frames():
    rng = np.random.default_rng(5)
    eps = [(rng.normal(size=(n, 3)) * (1 + i) + i, rng.random((n, 3)) > 0.3) for i, n in enumerate([40, 3, 75])]
    eps[1][1][:, 2] = False  # no valid frame of component 2 in episode 1: it must not move the result
    acc = RunningStats(KEYS)
    for x, v in eps:
        acc.add(*masked_episode_stats(x, v, QS, KEYS))
    out = acc.result()
    for j in range(3):
        pooled = np.concatenate([x[v[:, j], j] for x, v in eps])
        assert acc.valid_counts[j] == len(pooled)
        np.testing.assert_allclose(out["mean"][j], pooled.mean(), rtol=1e-12)
        np.testing.assert_allclose(out["std"][j], pooled.std(), rtol=1e-10)
        assert out["min"][j] == pooled.min() and out["max"][j] == pooled.max()
    assert out["count"].tolist() == [118]


def test_running_stats_without_any_valid_frame_are_identity():
    acc = RunningStats(KEYS)
    acc.add(*masked_episode_stats(np.ones((4, 2)), np.zeros((4, 2), bool), QS, KEYS))
    out = acc.result(quantiles=QS)
    assert out["mean"].tolist() == [0, 0] and out["std"].tolist() == [1, 1] and out["q10"].tolist() == [-1, -1]
    assert out["count"].tolist() == [4]


def _plan():
    # component 0 continuous, 1 binary, 2 categorical
    return ColumnPlan(
        "action.x",
        "label.x_valid",
        ("continuous", "binary", "categorical"),
        (None, {"0": 0, "1": 1}, {"idle": 0, "walk": 1, "run": 2}),
    )


def test_code_counts_over_valid_frames():
    x = np.array([[0.5, 1, 0], [0.1, 1, 1], [0.2, 0, 1], [0.3, 1, 7]], np.float32)
    v = np.array([[1, 1, 1], [1, 1, 1], [1, 0, 1], [1, 1, 1]], bool)
    counts = CodeCounts(_plan())
    counts.add(x, v)
    counts.add(x[:1], v[:1])
    assert counts.result() == {1: {"0": 0, "1": 4}, 2: {"idle": 2, "walk": 2, "run": 0, "7.0": 1}}


def test_dataset_stats_types_and_masks():
    """Binary/categorical components get identity stats (episode and dataset level) and code counts; continuous
    masked ones the stats of their valid frames; unplanned features plain LeRobot stats."""
    rng = np.random.default_rng(11)
    acc = DatasetStats(["action.x", "label.x_valid", "observation.y"], {"action.x": _plan()}, QS, KEYS)
    frames = []
    for n in (30, 45):
        x = np.stack([rng.normal(size=n), rng.integers(0, 2, n), rng.integers(0, 3, n)], axis=1).astype(np.float32)
        v = rng.random((n, 3)) > 0.25
        y = rng.normal(size=(n, 2)).astype(np.float32)
        ep = acc.add_episode({"action.x": x, "label.x_valid": v, "observation.y": y}, n)
        frames.append((x, v, y))
        assert ep["action.x"]["mean"][1:].tolist() == [0, 0] and ep["action.x"]["std"][1:].tolist() == [1, 1]
        assert ep["action.x"]["count"].tolist() == [n]
    out = acc.result()
    x = np.concatenate([f[0] for f in frames]).astype(np.float64)
    v = np.concatenate([f[1] for f in frames])
    np.testing.assert_allclose(out["action.x"]["mean"][0], x[v[:, 0], 0].mean(), rtol=1e-12)
    np.testing.assert_allclose(out["action.x"]["std"][0], x[v[:, 0], 0].std(), rtol=1e-10)
    assert out["action.x"]["mean"][1:].tolist() == [0, 0] and out["action.x"]["min"][1:].tolist() == [-1, -1]
    assert out["action.x"]["count"].tolist() == [75]
    y = np.concatenate([f[2] for f in frames]).astype(np.float64)
    np.testing.assert_allclose(out["observation.y"]["mean"], y.mean(0), rtol=1e-12)
    norm = acc.normalization({"action.x": ["a", "flag", "mode"]})["features"]["action.x"]
    comps = norm["components"]
    assert [c["normalize"] for c in comps] == [True, False, False] and comps[1]["name"] == "flag"
    assert [c["valid_frames"] for c in comps] == v.sum(0).tolist()
    assert comps[1]["code_counts"] == {"0": int((x[v[:, 1], 1] == 0).sum()), "1": int((x[v[:, 1], 1] == 1).sum())}
    assert sum(comps[2]["code_counts"].values()) == v[:, 2].sum() and "code_counts" not in comps[0]
    assert norm["valid_feature"] == "label.x_valid" and norm["frames"] == 75


def test_published_uwbc_json_says_per_slot_whether_to_normalise(tmp_path):
    """meta/uwbc.json normalization: every UWBC slot's type, decision and reason, its valid frames (= the True
    entries of label.uwbc_valid) and, for binary / categorical slots, frames per code over the valid frames."""
    import json

    from tests.dataset.helpers import episodes
    from wbdata.dataset.feature_spec import load_feature_spec
    from wbdata.dataset.reader import LeRobotReader
    from wbdata.dataset.writer import write_dataset
    from wbdata.uwbc.spec import default_spec

    eps = episodes(3)
    for ep in eps:  # codes in the binary / categorical slots
        ep.labels.uwbc.setflags(write=True)
        for r in default_spec().residuals:
            if r.type != "continuous":
                ep.labels.uwbc[:, r.slot] = np.arange(ep.num_frames) % max(2, len(r.codes))
    write_dataset(tmp_path / "ds", eps, load_feature_spec())
    reader = LeRobotReader(tmp_path / "ds")
    norm = reader.meta_json("meta/uwbc.json")["normalization"]["features"]
    data = reader.read_all(["action.uwbc", "label.uwbc_valid", "label.gate_valid"])
    slots = norm["action.uwbc"]["components"]
    assert norm["action.uwbc"]["valid_feature"] == "label.uwbc_valid" and len(slots) == 56
    assert [s["valid_frames"] for s in slots] == data["label.uwbc_valid"].sum(0).tolist()
    spec = default_spec()
    stand = slots[spec.residual("stand_flag").slot]
    assert stand["type"] == "binary" and stand["normalize"] is False and "binary" in stand["reason"]
    col = data["action.uwbc"][data["label.uwbc_valid"][:, stand["index"]], stand["index"]]
    assert stand["code_counts"] == {"0": int((col == 0).sum()), "1": int((col == 1).sum())}
    mode = slots[spec.residual("locomotion_mode").slot]
    assert mode["type"] == "categorical" and sum(mode["code_counts"].values()) == mode["valid_frames"]
    assert set(mode["code_counts"]) == set(spec.residual("locomotion_mode").codes)
    assert slots[0]["normalize"] is True and slots[0]["name"] == spec.slot_names[0] and "code_counts" not in slots[0]
    assert all(s["normalize"] is False for s in slots if s["type"] == "unassigned")
    assert norm["label.gate"]["components"][0]["valid_frames"] == int(data["label.gate_valid"].sum())
    stats = json.loads((tmp_path / "ds/meta/stats.json").read_text())
    assert stats["action.uwbc"]["std"][stand["index"]] == 1.0
    assert stats["action.uwbc"]["count"] == [sum(e.num_frames for e in eps)]  # LeRobot's (1,) frame count


def _mixed_episode(rng, n):
    """Columns of every kind DatasetStats lays out: plain float32 (a constant and a NaN-free spread), plain bool and
    int64, masked float32 with per-component validity (one component never valid, NaN at invalid frames), a masked
    one-component feature with per-frame validity, and a masked feature with binary / categorical components."""
    obs = rng.normal(size=(n, 3)).astype(np.float32)
    obs[:, 1] = 2.5  # constant column
    act = (rng.normal(size=(n, 5)) * 3).astype(np.float32)
    act_valid = rng.random((n, 5)) > rng.uniform(0.05, 0.9, 5)
    act_valid[:, 3] = False  # never valid
    act_valid[:2, 4] = True  # at least two valid frames
    act[~act_valid] = np.nan  # invalid frames may hold anything
    gate = rng.random((n, 1)).astype(np.float32)
    gate_valid = rng.random(n) > 0.3
    gate[~gate_valid] = np.nan
    codes = np.stack([rng.normal(size=n), rng.integers(0, 2, n), rng.integers(0, 3, n)], 1).astype(np.float32)
    return {
        "observation.x": obs,
        "label.flags": rng.random((n, 4)) > 0.5,
        "frame_index": np.arange(n, dtype=np.int64),
        "action.a": act,
        "label.a_valid": act_valid,
        "label.gate": gate,
        "label.gate_valid": gate_valid,
        "action.x": codes,
        "label.x_valid": rng.random((n, 3)) > 0.25,
    }


def _mixed_stats():
    keys = list(_mixed_episode(np.random.default_rng(0), 4))
    plans = {
        "action.a": ColumnPlan("action.a", "label.a_valid", ("continuous",) * 5, (None,) * 5),
        "label.gate": ColumnPlan("label.gate", "label.gate_valid", ("continuous",), (None,)),
        "action.x": _plan(),
    }
    return DatasetStats(keys, plans, QS, KEYS), plans


def test_dataset_stats_equal_the_per_feature_definitions_bit_for_bit():
    """DatasetStats lays every feature side by side in one matrix and sorts once per episode; each feature's numbers
    are still exactly those of episode_stats (the unmasked features, side by side as before) and
    masked_episode_stats, over episodes of growing and shrinking length (its scratch buffers are reused)."""
    from wbdata.dataset.normalization import load_normalization

    rng = np.random.default_rng(21)
    acc, plans = _mixed_stats()
    contract = load_normalization()
    reference = {k: RunningStats(KEYS) for k in acc.keys}
    plain = [k for k in acc.keys if k not in plans]
    for n in (50, 81, 3, 80, 1):
        cols = _mixed_episode(rng, n)
        got = acc.add_episode(cols, n)
        assert tuple(got) == acc.keys
        blocks = [np.asarray(cols[k], np.float64).reshape(n, -1) for k in plain]
        together = episode_stats(np.concatenate(blocks, axis=1), QS, KEYS)
        offsets = np.cumsum([0] + [b.shape[1] for b in blocks])
        for key, lo, hi in zip(plain, offsets[:-1], offsets[1:]):
            want = {s: v if s == "count" else v[lo:hi] for s, v in together.items()}
            assert list(got[key]) == list(want)
            for stat in want:
                np.testing.assert_array_equal(got[key][stat], want[stat], err_msg=f"{key} {stat} T={n}")
            reference[key].add(want)
        for key, plan in plans.items():
            want, counts = masked_episode_stats(cols[key], cols[plan.valid_key], QS, KEYS, contract)
            ident = ~plan.normalize(contract)
            if ident.any():
                want = {
                    s: v if s == "count" else np.where(ident, contract.identity_stats(3, QS, KEYS)[s], v)
                    for s, v in want.items()
                }
            for stat in want:
                np.testing.assert_array_equal(got[key][stat], want[stat], err_msg=f"{key} {stat} T={n}")
            reference[key].add(want, counts)
    out = acc.result()
    for key, ref in reference.items():
        want = ref.result(contract, QS)
        if key in plans and (~plans[key].normalize(contract)).any():
            continue  # identity components: checked in test_dataset_stats_types_and_masks
        for stat in want:
            np.testing.assert_array_equal(out[key][stat], want[stat], err_msg=f"{key} {stat}")


def test_dataset_stats_equal_numpy_over_the_valid_frames():
    """Against numpy on each component's valid frames: quantiles exactly (np.quantile), mean / std to 1e-12; a
    constant column has std 0 and every quantile the constant; a component never valid gets identity statistics;
    NaN at invalid frames changes nothing."""
    rng = np.random.default_rng(4)
    acc, plans = _mixed_stats()
    cols = _mixed_episode(rng, 200)
    got = acc.add_episode(cols, 200)
    for key in ("observation.x", "label.flags", "frame_index", "action.a", "label.gate"):
        x = np.asarray(cols[key], np.float64).reshape(200, -1)
        valid = np.ones(x.shape, bool) if key not in plans else np.asarray(cols[plans[key].valid_key])
        valid = np.broadcast_to(valid.reshape(200, -1), x.shape)
        for j in range(x.shape[1]):
            if key == "action.a" and j == 3:
                continue
            col = x[valid[:, j], j]
            quantiles = [got[key][k][j] for k in KEYS]
            np.testing.assert_array_equal(quantiles, np.quantile(col, QS), err_msg=f"{key}[{j}]")
            np.testing.assert_allclose(got[key]["mean"][j], col.mean(), rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(got[key]["std"][j], col.std(), rtol=1e-12, atol=1e-15)
            assert got[key]["min"][j] == col.min() and got[key]["max"][j] == col.max()
    assert got["observation.x"]["std"][1] == 0 and {got["observation.x"][k][1] for k in KEYS} == {2.5}
    assert [got["action.a"][k][3] for k in ("mean", "std", "min", "max", "q01", "q50", "q99")] == [
        0,
        1,
        -1,
        1,
        -1,
        0,
        1,
    ]
    assert np.isfinite(np.concatenate([got["label.gate"][k] for k in ("mean", "std", *KEYS)])).all()


def test_dataset_stats_nan_at_a_counted_frame_makes_the_statistics_nan():
    """numpy's rule (np.quantile, np.mean): a NaN among the frames counted makes every statistic of that component
    NaN, masked or not; the other components keep theirs."""
    rng = np.random.default_rng(8)
    acc, _ = _mixed_stats()
    cols = _mixed_episode(rng, 40)
    cols["observation.x"][5, 0] = np.nan
    cols["action.a"][np.flatnonzero(cols["label.a_valid"][:, 0])[0], 0] = np.nan
    got = acc.add_episode(cols, 40)
    for key in ("observation.x", "action.a"):
        assert all(np.isnan(got[key][k][0]) for k in ("mean", "std", *KEYS)), key
        assert np.isfinite(got[key]["q50"][2]), key


def test_dataset_stats_refuse_a_feature_that_changes_width():
    acc, _ = _mixed_stats()
    rng = np.random.default_rng(1)
    acc.add_episode(_mixed_episode(rng, 10), 10)
    cols = _mixed_episode(rng, 10)
    cols["observation.x"] = cols["observation.x"][:, :2]
    with pytest.raises(ValueError, match="observation.x"):
        acc.add_episode(cols, 10)


def test_code_counts_with_many_distinct_values_count_each_column():
    """More distinct values than MAX_CODES_AT_ONCE: counted per column, the same numbers as with few."""
    from wbdata.dataset.stats import MAX_CODES_AT_ONCE

    rng = np.random.default_rng(2)
    x = rng.integers(0, MAX_CODES_AT_ONCE + 9, size=(300, 3)).astype(np.float32)
    v = rng.random((300, 3)) > 0.2
    counts = CodeCounts(_plan())
    counts.add(x, v)
    few = CodeCounts(_plan())
    few.add(np.minimum(x, 2), v)
    for i in (1, 2):
        uniq, cnt = np.unique(x[v[:, i], i], return_counts=True)
        assert sum(counts.result()[i].values()) == v[:, i].sum()
        assert counts._counts[i] == dict(zip(uniq.tolist(), cnt.tolist()))
        assert few._counts[i] == dict(
            zip(*[a.tolist() for a in np.unique(np.minimum(x, 2)[v[:, i], i], return_counts=True)])
        )
