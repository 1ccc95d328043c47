"""PICO parsing (wbdata/capture/pico/parse.py): malformed lines, values and joint lists are errors naming the line
and field; a truncated last line is dropped with a note; an empty file or a header alone is refused."""

from __future__ import annotations

import pytest

from tests.capture.pico.helpers import (
    CONFIG,
    READER,
    edit,
    read_error,
    write,
)


def test_truncated_last_line_is_dropped_with_a_note(tmp_path, short_lines):
    lines = list(short_lines)
    lines[-1] = lines[-1][: len(lines[-1]) // 2]
    result = READER.read(write(tmp_path / "cut.txt", lines, newline_at_end=False), CONFIG)
    assert result.segments[0].source["frames_read"] == len(short_lines) - 2
    assert any(f"dropped the last line ({len(lines)})" in r and "cut off" in r for r in result.repairs)


def test_malformed_line_in_the_middle_is_an_error_naming_it(tmp_path, short_lines):
    lines = list(short_lines)
    lines[99] = lines[99][:500]
    err = read_error(write(tmp_path / "bad.txt", lines))
    assert "line 100 is not valid JSON" in str(err) and "bad.txt" in str(err)


def test_non_numeric_value_names_line_and_field(tmp_path, short_lines):
    def poison(frame):
        frame["Body"]["joints"][7]["p"] = frame["Body"]["joints"][7]["p"].replace(",", ",x", 1)

    err = read_error(write(tmp_path / "text.txt", edit(short_lines, 20, poison)))
    assert err.field == "Body.joints[7].p" and "line 20" in str(err) and "not a number" in str(err)


@pytest.mark.parametrize(("change", "count"), [(-1, 23), (+1, 25)])
def test_missing_or_extra_joints_name_line_and_count(tmp_path, short_lines, change, count):
    def fn(frame):
        joints = frame["Body"]["joints"]
        if change < 0:
            joints.pop()
        else:
            joints.append(dict(joints[-1]))

    err = read_error(write(tmp_path / "joints.txt", edit(short_lines, 77, fn)))
    assert err.field == "Body.joints" and "line 77" in str(err) and f"has {count} joints, expected 24" in str(err)


def test_wrong_number_of_values_in_a_pose(tmp_path, short_lines):
    def fn(frame):
        frame["Body"]["joints"][2]["p"] = "0.1,0.2,0.3"

    err = read_error(write(tmp_path / "short.txt", edit(short_lines, 30, fn)))
    assert err.field == "Body.joints[2].p" and "3 values, expected 7" in str(err)


def test_empty_file_and_header_only(tmp_path, sample_lines):
    assert "empty file" in str(read_error(write(tmp_path / "empty.txt", [])))
    assert "no frame lines" in str(read_error(write(tmp_path / "header.txt", sample_lines[:1])))
