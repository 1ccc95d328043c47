"""Robot CSV (wbdata/capture/robot_files/robot_csv.py): round trip and xyzw -> wxyz, header rows, bad rows and
values named by frame, line and column, degrees refused, quaternions renormalised or refused."""

from __future__ import annotations

import numpy as np
import pytest

from tests.capture.robot_files.helpers import (
    NUM_FRAMES,
    _assert_motion_equals,
    _config,
    _csv_table,
    _known,
    _only_motion,
    _write_csv,
)
from wbdata.capture.robot_files.robot_csv import RobotCsvReader
from wbdata.errors import CaptureError
from wbdata.skeleton import g1_joint_names


def test_csv_round_trips_and_converts_xyzw_to_wxyz(tmp_path):
    known = _known()
    path = _write_csv(tmp_path / "dance.csv", _csv_table(known))
    result = RobotCsvReader().read(path, _config(robot_csv_fps=25.0))
    motion = _only_motion(result)
    _assert_motion_equals(motion, known, fps=25.0)
    x, y, z, w = _csv_table(known)[1, 3:7]
    np.testing.assert_array_equal(motion.root_quat_world_wxyz[1], [w, x, y, z])
    assert result.format == "robot_csv"
    assert motion.source["header_row"] is False
    assert motion.source["frames"] == NUM_FRAMES and motion.source["fps"] == 25.0


def test_csv_header_row_is_skipped(tmp_path):
    known = _known()
    header = ",".join(("x", "y", "z", "qx", "qy", "qz", "qw") + g1_joint_names())
    path = _write_csv(tmp_path / "h.csv", _csv_table(known), header=header)
    motion = _only_motion(RobotCsvReader().read(path, _config()))
    _assert_motion_equals(motion, known, fps=30.0)
    assert motion.source["header_row"] is True


def test_csv_path_with_spaces_and_unicode(tmp_path):
    known = _known()
    path = _write_csv(tmp_path / "my clips" / "Łódź tänzer 01.csv", _csv_table(known))
    motion = _only_motion(RobotCsvReader().read(path, _config()))
    _assert_motion_equals(motion, known, fps=30.0)
    assert motion.source["path"] == str(path.resolve())


def test_csv_wrong_column_count(tmp_path):
    path = _write_csv(tmp_path / "c.csv", _csv_table(_known())[:, :35])
    with pytest.raises(CaptureError, match="expected 36 columns.*found 35") as err:
        RobotCsvReader().read(path, _config())
    assert err.value.field == "columns"


def test_csv_truncated_row_names_frame_and_line(tmp_path):
    path = _write_csv(tmp_path / "t.csv", _csv_table(_known()), header="x,y,z")
    lines = path.read_text().splitlines()
    lines[10] = ",".join(lines[10].split(",")[:20])  # data row 9 (line 1 is the header)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CaptureError, match="line 11 has 20 values, expected 36") as err:
        RobotCsvReader().read(path, _config())
    assert err.value.frame == 9


def test_csv_garbage_value_names_column(tmp_path):
    path = _write_csv(tmp_path / "g.csv", _csv_table(_known()))
    lines = path.read_text().splitlines()
    fields = lines[3].split(",")
    fields[10] = "oops"
    lines[3] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CaptureError, match="'oops' is not a number") as err:
        RobotCsvReader().read(path, _config())
    assert (err.value.frame, err.value.field) == (3, "column 11 (left_knee_joint)")


def test_csv_nan_names_frame_and_column(tmp_path):
    table = _csv_table(_known())
    table[17, 2] = np.nan
    path = _write_csv(tmp_path / "n.csv", table)
    with pytest.raises(CaptureError, match="not a finite number") as err:
        RobotCsvReader().read(path, _config())
    assert (err.value.frame, err.value.field) == (17, "column 3 (z)")


def test_csv_degrees_are_refused(tmp_path):
    table = _csv_table(_known())
    table[:, 7:] = np.rad2deg(table[:, 7:])
    path = _write_csv(tmp_path / "d.csv", table)
    with pytest.raises(CaptureError, match="look like degrees") as err:
        RobotCsvReader().read(path, _config())
    assert err.value.frame == 0 and err.value.field == "column 8 (left_hip_pitch_joint)"


def test_csv_values_beyond_limits_but_in_radians_are_kept(tmp_path):
    known = _known()
    known.joint_pos_rad[:, g1_joint_names().index("left_knee_joint")] = -1.5  # G1 knee lower limit is ~-0.09 rad
    motion = _only_motion(RobotCsvReader().read(_write_csv(tmp_path / "k.csv", _csv_table(known)), _config()))
    np.testing.assert_array_equal(motion.joint_pos_rad, known.joint_pos_rad)


def test_csv_zero_quaternion_names_frame(tmp_path):
    table = _csv_table(_known())
    table[6, 3:7] = 0.0
    path = _write_csv(tmp_path / "z.csv", table)
    with pytest.raises(CaptureError, match="norm 0") as err:
        RobotCsvReader().read(path, _config())
    assert err.value.frame == 6 and "qx, qy, qz, qw" in err.value.field


def test_csv_slightly_off_quaternion_is_renormalised_and_reported(tmp_path):
    known = _known()
    table = _csv_table(known)
    table[:, 3:7] *= 1.002
    result = RobotCsvReader().read(_write_csv(tmp_path / "s.csv", table), _config())
    motion = _only_motion(result)
    np.testing.assert_allclose(motion.root_quat_world_wxyz, known.root_quat_wxyz, atol=1e-12)
    assert any(f"renormalised {NUM_FRAMES} root quaternions" in r for r in result.repairs)
    assert motion.source["repairs"] == result.repairs


@pytest.mark.parametrize("content", [b"", b"\n  \n\n"])
def test_csv_empty_file(tmp_path, content):
    path = tmp_path / "empty.csv"
    path.write_bytes(content)
    with pytest.raises(CaptureError, match="empty"):
        RobotCsvReader().read(path, _config())


def test_csv_header_only_and_single_row(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("x,y,z\n")
    with pytest.raises(CaptureError, match="no data rows"):
        RobotCsvReader().read(path, _config())
    one = _write_csv(tmp_path / "one.csv", _csv_table(_known())[:1])
    with pytest.raises(CaptureError, match="at least 2 frames"):
        RobotCsvReader().read(one, _config())


def test_csv_sniff(tmp_path):
    reader = RobotCsvReader()
    row = ",".join(["0.5"] * 36).encode()
    assert reader.sniff(tmp_path / "a.CSV", b"x,y,z")
    assert reader.sniff(tmp_path / "a.txt", row + b"\r\n" + row)
    assert not reader.sniff(tmp_path / "a.txt", ",".join(["0.5"] * 35).encode())
    assert not reader.sniff(tmp_path / "a.txt", b'{"notice": 1}')
