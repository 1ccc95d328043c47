"""The PICO reader (wbdata/capture/pico/reader.py) on the bundled sample: sniffing, the default and a target rate,
video beside the file, the timeline (gaps split, short segments dropped, backwards steps refused), Motion mode."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from tests.capture.pico.helpers import (
    CONFIG,
    GEN,
    READER,
    edit,
    read_error,
    shift_timestamps,
    write,
)
from wbdata.motion import HumanMotion
from wbdata.sample_data import sample_capture_path


def test_sample_is_regenerated_byte_identical(tmp_path):
    out = tmp_path / "regen.txt"
    assert GEN.main(["--out", str(out)]) == 0
    assert out.read_bytes() == sample_capture_path().read_bytes()


def test_sniff(tmp_path, sample_lines):
    head = sample_capture_path().read_bytes()[:4096]
    assert READER.sniff(sample_capture_path(), head)
    # no header: the first frame line is longer than the sniffed bytes
    no_header = write(tmp_path / "no_header.txt", sample_lines[1:5])
    assert READER.sniff(no_header, no_header.read_bytes()[:4096])
    assert not READER.sniff(tmp_path / "x.txt", b"HIERARCHY\nROOT Hips\n{\n")
    assert not READER.sniff(tmp_path / "x.txt", b'{"fps": 30, "frames": []}\n')
    assert not READER.sniff(tmp_path / "x.txt", b"1.0,2.0,3.0\n")


def test_sample_reads_at_the_default_rate(sample, motion):
    assert len(sample.segments) == 1 and sample.format == "pico"
    assert motion.fps == CONFIG.default_fps_unfixed_rate == 50.0
    assert motion.duration_s == pytest.approx(GEN.DURATION_S, abs=0.03)
    np.testing.assert_allclose(motion.timestamps_s, np.arange(motion.num_frames) / 50.0)
    assert motion.frame_valid.all()
    assert motion.subject_height_m == pytest.approx(1.70, abs=0.04)
    src = motion.source
    assert src["format"] == "pico" and src["reader_version"] == 1 and src["handedness"] == "right"
    assert src["frames_read"] == len(sample_capture_path().read_text().splitlines()) - 1
    assert src["duplicates_dropped"] == GEN.NUM_DUPLICATES
    assert src["gaps"] == []  # the 0.12 s dropout is shorter than max_gap_s
    assert 65.0 < src["original_mean_rate_hz"] < 73.0
    assert any("repeated sample" in r for r in sample.repairs)


def test_target_fps_is_honoured():
    m = READER.read(sample_capture_path(), CONFIG.with_overrides(target_fps=30.0)).segments[0]
    assert m.fps == 30.0
    np.testing.assert_allclose(np.diff(m.timestamps_s), 1 / 30.0)


def test_humanmotion_of_the_sample_round_trips(tmp_path, motion):
    motion.save(tmp_path / "m.npz")
    back = HumanMotion.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.joint_pos_world_m, motion.joint_pos_world_m)
    assert back.source == json.loads(json.dumps(motion.source))
    assert set(back.devices) == set(motion.devices)


def test_video_beside_a_unicode_path_with_spaces(tmp_path, short_lines):
    folder = tmp_path / "my captures ü" / "日本 session"
    txt = write(folder / "trackingData_20260314_101107.txt", short_lines)
    video = folder / "CameraRecord_20260314_101107.mp4"  # the Unity client's name for the video
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42 not a real video")
    m = READER.read(txt, CONFIG).segments[0]
    assert m.video is not None
    assert Path(m.video.path) == video.resolve()
    assert m.video.sha256 == hashlib.sha256(video.read_bytes()).hexdigest()
    assert m.video.offset_s == pytest.approx(GEN.HEADER_LEAD_MS / 1000.0)  # header stamps the video's first frame
    same_stem = folder / "trackingData_20260314_101107.mp4"
    same_stem.write_bytes(b"another")
    assert Path(READER.read(txt, CONFIG).segments[0].video.path) == same_stem.resolve()
    err = read_error(write(folder / "leer ä.txt", []))
    assert "leer ä.txt" in str(err) and "empty" in str(err)


def test_no_video_when_none_is_beside(motion):
    assert motion.video is None


def test_non_monotonic_timestamps_are_rejected_naming_the_line(tmp_path, short_lines):
    a, b = json.loads(short_lines[119]), json.loads(short_lines[120])
    lines = edit(short_lines, 120, lambda f: f.update(timeStampNs=b["timeStampNs"]))
    lines = edit(lines, 121, lambda f: f.update(timeStampNs=a["timeStampNs"]))
    err = read_error(write(tmp_path / "back.txt", lines))
    assert err.field == "timestamp" and "line 121" in str(err) and "backwards" in str(err)


def test_motion_mode_recording_is_rejected_with_a_clear_reason(tmp_path, short_lines):
    lines = [short_lines[0]]
    for line in short_lines[1:120]:
        frame = json.loads(line)
        body = frame.pop("Body")["joints"]
        frame["Motion"] = {
            "joints": [
                {"p": body[j]["p"], "va": "0,0,0,0,0,0", "wva": "0,0,0,0,0,0", "sn": sn}
                for j, sn in ((7, "PC2310MLKC190058G"), (8, "PC2310MLKC190071G"), (0, "PC2310MLKC190102G"))
            ],
            "len": 3,
        }
        lines.append(json.dumps(frame, separators=(",", ":")))
    err = read_error(write(tmp_path / "motion.txt", lines))
    assert "Motion mode recording has no solved body; record in Body mode" in str(err)
    assert "3 raw tracker(s)" in str(err) and "PC2310MLKC190058G" in str(err)


def _shift_after(lines: list[str], first_line: int, seconds: float) -> list[str]:
    ns = round(seconds * 1e9)
    return lines[: first_line - 1] + [shift_timestamps(line, ns) for line in lines[first_line - 1 :]]


def test_long_gap_splits_the_capture_into_segments(tmp_path, short_lines, short_motion):
    path = write(tmp_path / "gap.txt", _shift_after(short_lines, 130, 0.5))
    result = READER.read(path, CONFIG)
    first, second = result.segments
    assert first.source["segment_lines"][1] == 129 and second.source["segment_lines"][0] == 130
    assert second.source["segment_start_s"] > first.source["segment_start_s"] + first.duration_s + 0.5
    assert first.duration_s + second.duration_s == pytest.approx(short_motion.duration_s, abs=0.05)
    assert second.timestamps_s[0] == 0.0 and first.subject_height_m == second.subject_height_m
    assert [m.source["segment_index"] for m in result.segments] == [0, 1]
    assert any("split at a 0.5" in r and "line 129" in r for r in result.repairs)
    err = read_error(path, CONFIG.with_overrides(gap_policy="reject"))
    assert "line 129" in str(err) and "line 130" in str(err) and "gap_policy" in str(err)


def test_short_segment_after_a_gap_is_dropped_with_a_note(tmp_path, short_lines):
    result = READER.read(write(tmp_path / "tail.txt", _shift_after(short_lines, len(short_lines) - 40, 0.5)), CONFIG)
    assert len(result.segments) == 1
    assert any("shorter than min_segment_s" in r for r in result.repairs)


def test_an_empty_body_list_is_a_tracking_loss_not_an_error(tmp_path, short_lines):
    lines = edit(short_lines, 2, lambda f: f["Body"].update(joints=[]))
    result = READER.read(write(tmp_path / "calib.txt", lines), CONFIG)
    assert not result.segments[0].frame_valid[0]
    assert any("line 2" in r and "tracking losses" in r for r in result.repairs)
