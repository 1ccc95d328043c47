"""The BVH reader (wbdata/capture/bvh/reader.py) on the real CMU clip and bad input: sniffing, rate and source,
metres, resampling, NaN frames, wrong units, short clips."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tests.capture.bvh.helpers import (
    CMU_PATH,
    CMU_UNIT_M,
    SHORT,
    J,
    bvh_text,
    cmu_subset,
    read_error,
    split_cmu,
    write,
)
from wbdata.capture.bvh.reader import BvhReader
from wbdata.capture.config import IngestConfig


def test_sniff_accepts_hierarchy_after_bom_and_whitespace():
    reader = BvhReader()
    assert reader.name == "bvh" and reader.version == 1 and reader.suffixes == (".bvh",)
    assert reader.sniff(Path("a.bvh"), b"HIERARCHY\nROOT Hips\n")
    assert reader.sniff(Path("a.bvh"), b"\xef\xbb\xbf  \r\nHIERARCHY\r\n")
    assert not reader.sniff(Path("a.bvh"), b"ROOT Hips\n{")
    assert not reader.sniff(Path("a.txt"), b'{"Body": []}')
    assert not reader.sniff(Path("a.bvh"), b"")


def test_cmu_clip_frames_rate_and_source(cmu_motion):
    m = cmu_motion
    assert m.num_frames == 2752
    assert m.fps == 120.0
    np.testing.assert_allclose(m.timestamps_s, np.arange(2752) / 120.0)
    assert m.duration_s == pytest.approx(2751 / 120.0)
    assert not m.frame_valid[0] and m.frame_valid[1:].all()  # frame 0 is the cgspeed rest pose (a teleport)
    assert np.isfinite(m.joint_pos_world_m).all() and np.isfinite(m.joint_quat_world_wxyz).all()
    src = m.source
    assert src["format"] == "bvh" and src["skeleton"] == "cmu_cgspeed"
    assert src["unit_scale_m"] == CMU_UNIT_M and src["frames"] == 2752 and src["fps"] == 120.0
    assert src["path"] == str(CMU_PATH.resolve()) and len(src["sha256"]) == 64


def test_cmu_clip_is_in_metres_with_plausible_height(cmu_motion):
    pos = cmu_motion.joint_pos_world_m
    assert 1.5 <= cmu_motion.subject_height_m <= 1.9
    thigh = np.linalg.norm(pos[:, J["Left_Knee"]] - pos[:, J["Left_Hip"]], axis=-1)
    shin = np.linalg.norm(pos[:, J["Right_Ankle"]] - pos[:, J["Right_Knee"]], axis=-1)
    assert np.all((0.3 < thigh) & (thigh < 0.6)) and np.all((0.3 < shin) & (shin < 0.6))
    # Hand-computed from the file: LeftLeg OFFSET (2.44811, -6.72613, 0) units.
    assert thigh[0] == pytest.approx(np.hypot(2.44811, 6.72613) * CMU_UNIT_M, rel=1e-6)


def test_cmu_target_fps_resamples_duration_and_samples(cmu_motion):
    result = BvhReader().read(CMU_PATH, IngestConfig.defaults().with_overrides(target_fps=50.0))
    m = result.segments[0]
    assert m.fps == 50.0
    assert m.num_frames == int(np.floor(2751 / 120 * 50)) + 1 == 1147
    np.testing.assert_allclose(m.timestamps_s, np.arange(1147) / 50.0)
    assert abs(m.duration_s - cmu_motion.duration_s) < 1 / 50
    assert any("resampled" in r for r in result.repairs)
    # Output frames on a source sample (50 fps frame 5 = t 0.1 s = 120 fps frame 12) equal it exactly.
    for k_new, k_src in ((0, 0), (5, 12), (1145, 2748)):
        np.testing.assert_allclose(m.joint_pos_world_m[k_new], cmu_motion.joint_pos_world_m[k_src], atol=1e-9)
        dots = np.abs(np.sum(m.joint_quat_world_wxyz[k_new] * cmu_motion.joint_quat_world_wxyz[k_src], axis=-1))
        np.testing.assert_allclose(dots, 1.0, atol=1e-9)


def test_nan_frames_are_invalid_and_held_or_rejected(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    frames = frames[:20]
    few = list(frames)
    for k in (4, 5):
        values = few[k].split()
        values[10] = "nan"
        few[k] = " ".join(values)
    result = BvhReader().read(write(tmp_path, bvh_text(hierarchy, few), "few.bvh"), SHORT)
    m = result.segments[0]
    np.testing.assert_array_equal(np.flatnonzero(~m.frame_valid), [4, 5])
    np.testing.assert_allclose(m.joint_pos_world_m[4], m.joint_pos_world_m[3])  # held
    assert any("NaN" in r and "frame 4" in r for r in result.repairs)
    many = [" ".join(["nan"] + f.split()[1:]) for f in frames[:15]] + frames[15:]
    err = read_error(write(tmp_path, bvh_text(hierarchy, many), "many.bvh"))
    assert "NaN" in str(err) and "15 of 20 frames" in str(err) and err.frame == 0


def test_millimetre_copy_is_rejected_as_implausible_units(tmp_path, cmu_text):
    scale = CMU_UNIT_M * 1000.0  # the same clip with every length in millimetres
    hierarchy, frames = split_cmu(cmu_subset(cmu_text, 20))
    hierarchy = re.sub(
        r"OFFSET\s+(\S+)\s+(\S+)\s+(\S+)",
        lambda mt: "OFFSET " + " ".join(f"{float(v) * scale:.4f}" for v in mt.groups()),
        hierarchy,
    )
    frames = [" ".join([f"{float(v) * scale:.4f}" for v in f.split()[:3]] + f.split()[3:]) for f in frames]
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames)))
    assert "units look wrong" in str(err) and "cmu_cgspeed" in str(err) and err.field == "units"


def test_path_with_spaces_and_unicode_reads(tmp_path, cmu_text):
    path = write(tmp_path, cmu_subset(cmu_text, 20), "my clips/tänzer 01.bvh")
    m = BvhReader().read(path, SHORT).segments[0]
    assert m.num_frames == 20 and m.source["path"] == str(path.resolve())


def test_short_clip_is_dropped_by_min_segment(tmp_path, cmu_text):
    result = BvhReader().read(
        write(tmp_path, cmu_subset(cmu_text, 20)), IngestConfig.defaults().with_overrides(min_segment_s=1.0)
    )
    assert result.segments == [] and "min_segment_s" in result.repairs[-1]
