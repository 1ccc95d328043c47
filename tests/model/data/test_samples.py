"""model/data/samples.py: a sample at conditioning frame t, against the episodes the version was published from
(known answers), with LeRobot's window semantics at episode ends."""

from __future__ import annotations

import numpy as np
import pytest

from model.data.loader import WamDataset
from model.data.samples import delta_timestamps, horizon_offsets, load_batch_spec, window
from model.data.source import open_pinned
from tests.model.conftest import TINY_LENGTHS
from wbdata.errors import SchemaError

H = 8


def test_window_clamps_and_flags_like_lerobot():
    rows, pad = window(3, 5, horizon_offsets(4))
    np.testing.assert_array_equal(rows, [3, 4, 4, 4])
    np.testing.assert_array_equal(pad, [False, False, True, True])
    rows, pad = window(1, 5, np.array([-2, -1, 0, 1]))
    np.testing.assert_array_equal(rows, [0, 0, 1, 2])
    np.testing.assert_array_equal(pad, [True, False, False, False])
    with pytest.raises(IndexError):
        window(5, 5, horizon_offsets(2))


def test_delta_timestamps_round_back_to_the_offsets():
    spec = load_batch_spec()
    deltas = delta_timestamps(spec, horizon_offsets(24), 50)
    assert set(deltas) == {"action.manipulation", "label.manipulation_valid", "action.uwbc", "label.uwbc_valid"}
    assert [round(d * 50) for d in deltas["action.uwbc"]] == list(range(24))


def _expected_state(ep, t):
    obs = ep.observation
    return np.concatenate(
        [
            ep.motion.joint_pos_rad[t],
            ep.motion.hand_joint_pos[t],
            obs.joint_vel_rad_s[t],
            obs.gravity_pelvis[t],
            obs.ang_vel_pelvis_rad_s[t],
            obs.heading_sin_cos_episode[t],
            obs.pelvis_xy_episode_m[t],
        ]
    ).astype(np.float32)


@pytest.mark.parametrize("profile", ["amo", "sonic"])
@pytest.mark.parametrize("e,t", [(0, 0), (0, 35), (1, 46), (2, 10), (3, 2), (4, 39)])
def test_a_physical_sample_equals_the_published_episode(published, profile, e, t):
    """State at t; UWBC and manipulation at t..t+H-1 clamped into the episode; masks; gate; instruction."""
    source = open_pinned(published.ref, published.root, verify=False)
    ds = WamDataset(source, profile, H, normalize=False)
    ep = published.episodes[e]
    s = ds[int(np.sum(TINY_LENGTHS[:e])) + t]
    assert (s["episode_index"], s["frame_index"], s["instruction"]) == (e, t, ep.task)
    np.testing.assert_array_equal(s["state"], _expected_state(ep, t))
    assert s["state"].shape == (len(ds.state_names),) == (82,)
    n = ep.num_frames
    rows = np.minimum(np.arange(t, t + H), n - 1)
    np.testing.assert_array_equal(s["is_pad"], np.arange(t, t + H) >= n)
    labels = ep.labels
    np.testing.assert_array_equal(s["manipulation"], labels.manipulation[rows])
    np.testing.assert_array_equal(s["manipulation_mask"], labels.manipulation_valid[rows] & ~s["is_pad"][:, None])
    values, valid = labels.uwbc.copy(), labels.uwbc_valid.copy()
    values[:, 46:], valid[:, 46:] = labels.residuals[profile], labels.residuals_valid[profile]
    mask = source.profile_mask(profile)
    want_mask = valid[rows] & mask[None, :] & ~s["is_pad"][:, None]
    np.testing.assert_array_equal(s["uwbc_mask"], want_mask)
    np.testing.assert_array_equal(s["uwbc"], np.where(want_mask, values[rows], 0.0).astype(np.float32))
    assert (s["uwbc"][~s["uwbc_mask"]] == 0).all()
    gate = labels.gate[t]
    assert s["gate"] == (np.float32(gate) if np.isfinite(gate) else 0.0)


def test_the_profile_mask_is_the_versions_capability_mask(published):
    source = open_pinned(published.ref, published.root, verify=False)
    for profile in ("amo", "sonic"):
        provided = np.logical_and.reduce([ep.labels.masks[profile] for ep in published.episodes])
        np.testing.assert_array_equal(source.profile_mask(profile), provided)


def test_a_short_episode_pads_every_step_past_its_end(published):
    source = open_pinned(published.ref, published.root, verify=False)
    ds = WamDataset(source, "amo", 24, normalize=False)
    s = ds[int(np.sum(TINY_LENGTHS[:3])) + 8]  # the last frame of the 9-frame episode
    assert s["is_pad"].tolist() == [False] + [True] * 23
    assert not s["uwbc_mask"][1:].any() and not s["manipulation_mask"][1:].any()
    np.testing.assert_array_equal(s["manipulation"][1:], np.repeat(s["manipulation"][:1], 23, axis=0))


def test_the_gate_is_zero_where_undefined(published):
    source = open_pinned(published.ref, published.root, verify=False)
    ds = WamDataset(source, "amo", 4, normalize=False)
    gates = np.array([ds[i]["gate"] for i in range(6)])
    assert (gates[:3] == 0).all() and (gates[3:] > 0).all() and (gates <= 1).all()  # NaN for frames 0..2


def test_a_bad_batch_contract_names_the_file_and_key(tmp_path):
    from wbdata.schema import schemas_root

    text = (schemas_root() / "model/batch.yaml").read_text().replace("mode: mean_std", "mode: zscore")
    bad = tmp_path / "batch.yaml"
    bad.write_text(text)
    with pytest.raises(SchemaError, match=r"batch.yaml: key 'normalization.mode'"):
        load_batch_spec(bad)


def test_camera_frames_span_the_horizon_like_dreamzero():
    from model.data.samples import video_frame_offsets

    np.testing.assert_array_equal(video_frame_offsets(96, 33), np.arange(0, 97, 3))  # DZ: 33 frames, 96 actions
    np.testing.assert_array_equal(video_frame_offsets(8, 9), np.arange(9))  # tiny-cpu: K=2, A=4, 1 latent/block
    np.testing.assert_array_equal(video_frame_offsets(8, 1), [0])
    with pytest.raises(ValueError, match="9 future camera frames over a horizon of 8"):
        video_frame_offsets(8, 10)
