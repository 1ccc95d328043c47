"""BVH parsing (wbdata/capture/bvh/parse.py): frame time, line endings, and every hierarchy, header and motion
error named by line, frame and field."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests.capture.bvh.helpers import (
    CHAIN,
    bvh_text,
    cmu_subset,
    read_error,
    split_cmu,
    write,
)
from wbdata.capture.bvh.fk import forward_kinematics
from wbdata.capture.bvh.parse import fps_from_frame_time, parse_bvh
from wbdata.errors import CaptureError


def test_fps_from_frame_time_snaps_to_the_printed_precision_only():
    assert fps_from_frame_time(".0083333") == 120.0
    assert fps_from_frame_time("0.033333") == 30.0
    assert fps_from_frame_time("0.04") == 25.0
    # 59.94 Hz video rate: 1/60 is 1.7e-5 away, far outside the printed precision -> not snapped.
    assert fps_from_frame_time("0.0166833") == pytest.approx(59.94, abs=1e-3)
    assert fps_from_frame_time("1e-2") == pytest.approx(100.0)


def test_parse_tolerates_crlf_tabs_and_lowercase_channel_names(tmp_path):
    text = CHAIN.replace("Zposition Xposition", "zPosition XPOSITION").replace("\n", "\r\n").replace("  ", "\t")
    clip = parse_bvh(text, "chain.bvh")
    np.testing.assert_allclose(forward_kinematics(clip)[0][0, 3], [2, 4, 6])


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("Zrotation Yrotation Xrotation", "Zrotation Yrotation Wrotation", "'Wrotation' is not a channel name"),
        ("OFFSET 1 0 0", "OFFSET 1 0", "'CHANNELS' is not a number"),
        ("JOINT B", "JOINT A", "duplicate joint name 'A'"),
        ("CHANNELS 3 Yrotation", "CHANNELS three Yrotation", "'three' is not a count"),
        ("Frames: 4", "Frames: four", "'Frames: four' is not a frame count"),
        ("Frame Time: 0.1", "Frame Time: -0.1", "'Frame Time: -0.1' is not a positive number"),
        ("Frame Time: 0.1", "Frame Rate: 10", "expected 'Frame Time: <value>'"),
        ("}\nMOTION", "}\nROOT Other\n{\n}\nMOTION", "more than one ROOT"),
    ],
)
def test_hierarchy_and_header_errors_name_the_problem(old, new, message):
    assert old in CHAIN
    with pytest.raises(CaptureError, match=re.escape(message)) as info:
        parse_bvh(CHAIN.replace(old, new, 1), "chain.bvh")
    assert str(info.value).startswith("chain.bvh")


def test_every_truncation_is_a_capture_error_or_a_valid_parse():
    """No prefix of a valid file escapes as IndexError / ValueError / KeyError."""
    for cut in range(len(CHAIN)):
        try:
            clip = parse_bvh(CHAIN[:cut], "chain.bvh")
        except CaptureError:
            continue
        assert clip.motion.shape == (4, 12)  # only the whole data block (maybe minus its last newline) parses


def test_missing_channel_values_name_the_frame_and_line(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    frames = frames[:20]
    frames[5] = frames[5].rsplit(" ", 1)[0]
    path = write(tmp_path, bvh_text(hierarchy, frames))
    err = read_error(path)
    assert err.frame == 5
    assert "frame 5" in str(err) and "95 values" in str(err) and "declare 96" in str(err)
    assert f"line {hierarchy.count(chr(10)) + 3 + 5}" in str(err)


def test_missing_channels_line_names_the_joint(tmp_path, cmu_text):
    text = cmu_subset(cmu_text)
    block = re.search(r"JOINT LeftLeg\n\s*\{\n\s*OFFSET[^\n]*\n(\s*CHANNELS[^\n]*\n)", text)
    text = text[: block.start(1)] + text[block.end(1) :]
    err = read_error(write(tmp_path, text))
    assert "LeftLeg" in str(err) and "no CHANNELS line" in str(err)


def test_truncated_motion_block_names_the_frame(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    full = bvh_text(hierarchy, frames[:20])
    start = full.index("\n" + frames[10] + "\n") + 1
    err = read_error(write(tmp_path, full[: start + len(frames[10]) // 2]))  # the file ends inside frame 10
    assert "truncated MOTION block" in str(err) and "frame 10" in str(err)
    assert err.frame == 10


def test_frames_count_mismatch(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames[:20], declared=25)))
    assert "Frames: 25" in str(err) and "only 20 frames" in str(err) and "truncated" in str(err)
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames[:20], declared=15)))
    assert "Frames: 15" in str(err) and "20 frames" in str(err)


def test_non_numeric_value_names_frame_line_and_column(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    frames = frames[:20]
    values = frames[3].split()
    values[7] = "abc"
    frames[3] = " ".join(values)
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames)))
    assert err.frame == 3
    assert "non-numeric value 'abc'" in str(err) and "frame 3" in str(err) and "column 7" in str(err)
    assert f"line {hierarchy.count(chr(10)) + 3 + 3}" in str(err)


@pytest.mark.parametrize("content", ["", "   \n\t\n"])
def test_empty_file(tmp_path, content):
    err = read_error(write(tmp_path, content))
    assert "empty file" in str(err)


def test_not_bvh_and_missing_motion_section(tmp_path):
    err = read_error(write(tmp_path, "ROOT Hips\n{\n}\n", "a.bvh"))
    assert "HIERARCHY" in str(err)
    err = read_error(write(tmp_path, CHAIN.split("MOTION")[0], "b.bvh"))
    assert "no MOTION section" in str(err)
