"""What the robot-file readers share (wbdata/capture/robot_files/track.py): resampling, min_segment_s, a missing
file, the reader protocol."""

from __future__ import annotations

import numpy as np
import pytest

from tests.capture.robot_files.helpers import (
    NUM_FRAMES,
    _config,
    _csv_table,
    _known,
    _only_motion,
    _write_csv,
)
from wbdata.capture.robot_files.beyondmimic import BeyondMimicReader
from wbdata.capture.robot_files.gmr_pkl import GmrPickleReader
from wbdata.capture.robot_files.robot_csv import RobotCsvReader
from wbdata.errors import CaptureError


def test_target_fps_resamples_linearly_with_slerp(tmp_path):
    known = _known()
    path = _write_csv(tmp_path / "r.csv", _csv_table(known))
    result = RobotCsvReader().read(path, _config(robot_csv_fps=30.0, target_fps=60.0))
    motion = _only_motion(result)
    assert motion.fps == 60.0 and motion.num_frames == 2 * NUM_FRAMES - 1
    np.testing.assert_allclose(motion.joint_pos_rad[::2], known.joint_pos_rad, atol=1e-12)
    np.testing.assert_allclose(
        motion.joint_pos_rad[1::2], 0.5 * (known.joint_pos_rad[:-1] + known.joint_pos_rad[1:]), atol=1e-12
    )
    np.testing.assert_allclose(
        motion.root_pos_world_m[1::2], 0.5 * (known.root_pos_m[:-1] + known.root_pos_m[1:]), atol=1e-12
    )
    # slerp hits the source rotations at the source times (up to the sign of q)
    dots = np.abs(np.sum(motion.root_quat_world_wxyz[::2] * known.root_quat_wxyz, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)
    assert motion.source["source_fps"] == 30.0 and motion.source["source_frames"] == NUM_FRAMES
    assert any("resampled from 30 Hz to 60 Hz" in c for c in motion.source["conversions"])


def test_motion_shorter_than_min_segment_yields_no_segment(tmp_path):
    path = _write_csv(tmp_path / "short.csv", _csv_table(_known(10)))
    result = RobotCsvReader().read(path, _config(min_segment_s=1.0))
    assert result.segments == []
    assert any("shorter than min_segment_s" in r for r in result.repairs)


def test_missing_file_is_a_capture_error(tmp_path):
    for reader in (BeyondMimicReader(), GmrPickleReader(), RobotCsvReader()):
        with pytest.raises(CaptureError, match="cannot read the file"):
            reader.read(tmp_path / "nope.bin", _config(trust_pickle=True))


def test_reader_protocol_attributes():
    for reader, name, suffixes in (
        (BeyondMimicReader(), "beyondmimic", (".npz",)),
        (GmrPickleReader(), "gmr_pkl", (".pkl", ".pickle")),
        (RobotCsvReader(), "robot_csv", (".csv",)),
    ):
        assert (reader.name, reader.suffixes) == (name, suffixes)
        assert isinstance(reader.version, int)
