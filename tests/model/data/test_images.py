"""Camera frames in the batch: a version with a camera gives ``images`` (V, T_img, 3, H, W) uint8, the frames
LeRobot would decode at ``t + image_offsets`` (clamped into the episode), read from the episode's part of the
rolled mp4; a version without cameras has no ``images`` key (tests/model/data/test_loader.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from model.data.loader import BatchStream, WamDataset
from model.data.source import open_pinned
from tests.dataset.helpers import FPS, colour_index, episode, expected_source_frames, write_index_video

OFFSETS_S = (0.2, 0.0)
LENGTHS = (60, 50)


@pytest.fixture(scope="module")
def video_version(tmp_path_factory):
    from wbdata.dataset.feature_spec import load_feature_spec
    from wbdata.dataset.publishing import publish

    tmp = tmp_path_factory.mktemp("video_version")
    refs = [write_index_video(tmp / "a.mp4", 60), write_index_video(tmp / "b.mp4", 60, blue=200)]
    eps = [
        dataclasses.replace(episode(i, n), videos={"head": dataclasses.replace(r, offset_s=o)})
        for i, (n, r, o) in enumerate(zip(LENGTHS, refs, OFFSETS_S))
    ]
    publish("model_video", "1.0.0", eps, tmp / "reg", spec=load_feature_spec(), parent=None)
    return open_pinned("model_video@1.0.0", tmp / "reg")


@pytest.mark.parametrize("e,t", [(0, 0), (0, 31), (0, 59), (1, 0), (1, 47)])
def test_images_are_the_camera_frames_at_t_and_after(video_version, e, t):
    offsets = (0, 2, 5)
    ds = WamDataset(video_version, "amo", 4, image_offsets=offsets)
    s = ds[sum(LENGTHS[:e]) + t]
    images = s["images"]
    assert images.dtype == np.uint8 and images.shape == (1, 3, 3, 48, 64)
    expected = expected_source_frames(LENGTHS[e], FPS, OFFSETS_S[e])
    for j, o in enumerate(offsets):
        frame = images[0, j].transpose(1, 2, 0)
        assert colour_index(frame) == expected[min(t + o, LENGTHS[e] - 1)] % 256, (t, o)
        assert abs(frame[..., 2].mean() - (128, 200)[e]) < 6  # the episode's own video


def test_the_batch_carries_images(video_version):
    ds = WamDataset(video_version, "amo", 4)
    batch = next(iter(BatchStream(ds, 3, seed=0)))
    assert tuple(batch["images"].shape) == (3, 1, 1, 3, 48, 64)
    assert str(batch["images"].dtype) == "torch.uint8"
