"""Conformance: our samples equal the real ``LeRobotDataset``'s with the equivalent ``delta_timestamps``, value for
value, at frames of the session's published version chosen to cover every case (episode starts, middles, each
frame of the last horizon before every episode end, the whole 9-frame episode shorter than the horizon, three data
files; LeRobot's items cost ~0.1 s each, so not all 190): the windows of the manipulation and UWBC streams and of their validity, ``is_pad``, the
state at t, the gate, the task, the indices. LeRobot 0.6.1 runs in its own Python 3.12 venv
(tests/dataset/lerobot_venv.py); tests/model/data/lerobot_samples_probe.py dumps its items to an npz.

Runs when ``$WBDATA_LEROBOT_CONFORMANCE=1`` (installing the venv if needed) or when the venv already exists.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from model.data.loader import WamDataset
from model.data.samples import delta_timestamps, load_batch_spec
from model.data.source import open_pinned
from tests.dataset.lerobot_venv import ensure_venv, run_probe, venv_dir, venv_python

CONFORMANCE_ENV = "WBDATA_LEROBOT_CONFORMANCE"
PROBE = Path(__file__).with_name("lerobot_samples_probe.py")
HORIZON = 24  # longer than the 9-frame episode: every step past its end is padding
PROFILES = ("amo", "sonic")  # the target profile and one whose residuals come from label.uwbc_residuals

pytestmark = pytest.mark.skipif(
    not (os.environ.get(CONFORMANCE_ENV) == "1" or venv_python().is_file()),
    reason=f"set {CONFORMANCE_ENV}=1 to install lerobot 0.6.1 into a Python 3.12 venv and run the conformance test",
)


@pytest.fixture(scope="module")
def lerobot_items(published, tmp_path_factory):
    venv = venv_dir()
    if os.environ.get(CONFORMANCE_ENV) == "1":
        try:
            venv = ensure_venv()
        except RuntimeError as exc:
            pytest.fail(f"cannot prepare the lerobot venv: {exc}")
    # else the venv exists: the probe itself tells whether it imports lerobot (one ~40 s import, not three)
    source = open_pinned(published.ref, published.root, verify=False)
    spec = load_batch_spec()
    ds = WamDataset(source, PROFILES[0], HORIZON, normalize=False)
    deltas = delta_timestamps(spec, ds.offsets, source.fps)
    for profile in PROFILES:  # the residual columns a non-target profile's UWBC vector is assembled from
        for key in source.uwbc_columns(profile):
            deltas.setdefault(key, deltas[spec.uwbc.feature])
    tmp = tmp_path_factory.mktemp("lerobot_samples")
    query = {
        "repo_id": "wbdata/model_tiny",
        "delta_timestamps": deltas,
        "indices": probe_indices(source),
        "keys": [*spec.state_features, spec.gate.feature, spec.gate.valid],
    }
    (tmp / "query.json").write_text(json.dumps(query))
    proc = run_probe(venv, PROBE, [str(source.path), str(tmp / "query.json"), str(tmp / "out.npz")], tmp)
    if proc.returncode != 0 and os.environ.get(CONFORMANCE_ENV) != "1" and "No module named 'lerobot" in proc.stderr:
        pytest.skip(f"the lerobot venv at {venv} does not import lerobot; set {CONFORMANCE_ENV}=1 to rebuild it")
    assert proc.returncode == 0, proc.stderr[-4000:]
    with np.load(tmp / "out.npz", allow_pickle=False) as z:
        return source, {k: z[k] for k in z.files}


def test_lerobot_rounds_our_deltas_back_to_the_horizon(lerobot_items):
    _, items = lerobot_items
    assert items["action.uwbc"].shape[1:] == (HORIZON, 56)
    assert items["action.manipulation_is_pad"].shape[1] == HORIZON


@pytest.mark.parametrize("profile", PROFILES)
def test_our_samples_equal_lerobots_value_for_value(lerobot_items, profile):
    source, lr = lerobot_items
    spec = load_batch_spec()
    ds = WamDataset(source, profile, HORIZON, normalize=False)
    mask = source.profile_mask(profile)
    indices = probe_indices(source)
    np.testing.assert_array_equal(lr["index"], indices)
    pads = 0
    for i, index in enumerate(indices):
        s = ds[index]
        assert (s["episode_index"], s["frame_index"]) == (lr["episode_index"][i], lr["frame_index"][i])
        assert s["instruction"] == lr["task"][i]
        is_pad = lr[f"{spec.uwbc.feature}_is_pad"][i]
        for key in deltas_keys(lr):
            np.testing.assert_array_equal(lr[f"{key}_is_pad"][i], is_pad, err_msg=key)
        np.testing.assert_array_equal(s["is_pad"], is_pad)
        pads += int(is_pad.sum())
        state = np.concatenate([np.atleast_1d(lr[k][i]) for k in spec.state_features])
        np.testing.assert_array_equal(s["state"], state)
        np.testing.assert_array_equal(s["manipulation"], lr[spec.manipulation.feature][i])
        np.testing.assert_array_equal(s["manipulation_mask"], lr[spec.manipulation.valid][i] & ~is_pad[:, None])
        window = {key: lr[key][i] for key in source.uwbc_columns(profile)}
        values, valid, profile_mask = source.uwbc_for_profile(window, profile)
        np.testing.assert_array_equal(profile_mask, mask)
        want_mask = valid & mask[None, :] & ~is_pad[:, None]
        np.testing.assert_array_equal(s["uwbc_mask"], want_mask)
        np.testing.assert_array_equal(s["uwbc"], np.where(want_mask, values, np.float32(0)))
        gate, gate_valid = float(lr[spec.gate.feature][i]), bool(lr[spec.gate.valid][i])
        assert s["gate"] == (np.float32(min(max(gate, 0.0), 1.0)) if gate_valid else 0.0)
    assert pads > HORIZON * 5  # every episode end, and the short episode, were padded
    assert lr["index"].shape[0] >= 35


def probe_indices(source) -> list[int]:
    """Global indices: per episode frames 0, 1, the middle, and H+1, H, H-1, 13, 2, 1 frames before its end."""
    out = set()
    for ep in source.episodes:
        n, lo = ep["length"], ep["dataset_from_index"]
        for t in (0, 1, n // 2, n - HORIZON - 1, n - HORIZON, n - HORIZON + 1, n - 13, n - 2, n - 1):
            if 0 <= t < n:
                out.add(lo + t)
    return sorted(out)


def deltas_keys(lr):
    return sorted(k[: -len("_is_pad")] for k in lr if k.endswith("_is_pad"))
