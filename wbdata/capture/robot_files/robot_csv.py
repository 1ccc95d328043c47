"""Robot CSV (BeyondMimic / Unitree retargeted LAFAN1 layout) -> RobotMotion.

``robot_csv`` (.csv)
    One row per frame, 36 comma-separated numbers: ``x, y, z`` (m), ``qx, qy, qz, qw`` (**xyzw**, converted), then
    the 29 joint positions (rad, SDK order); the layout of BeyondMimic's / Unitree's retargeted LAFAN1 CSVs. No time
    column: the rate is ``IngestConfig.robot_csv_fps``. An optional header row (non-numeric first row) is skipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbdata.capture.base import CaptureResult
from wbdata.capture.config import IngestConfig
from wbdata.capture.limits import check_count
from wbdata.capture.robot_files.track import (
    RobotReaderBase,
    Track,
    finish,
    require_nonempty_file,
)
from wbdata.errors import CaptureError
from wbdata.rotations import quat_xyzw_to_wxyz
from wbdata.skeleton import g1_joint_names

_CSV_ROOT = ("x", "y", "z", "qx", "qy", "qz", "qw")


def csv_column_names() -> tuple[str, ...]:
    """Name of each of the 36 CSV columns, in file order."""
    return _CSV_ROOT + g1_joint_names()


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _numeric_row(line: str, width: int | None = None) -> bool:
    """True when every comma-separated field of ``line`` is a number (and there are ``width`` of them)."""
    fields = line.split(",")
    return (width is None or len(fields) == width) and all(_is_number(f) for f in fields)


def _locate_bad_row(path: Path, data_lines: list[str], first_line_no: int, width: int) -> CaptureError | None:
    """Error path only: the first data row that does not parse as ``width`` numbers, as a CaptureError."""
    frame = 0
    for offset, line in enumerate(data_lines):
        content = line.split("#", 1)[0]
        if not content.strip():
            continue
        fields = content.split(",")
        line_no = first_line_no + offset
        if len(fields) != width:
            return CaptureError(
                path,
                f"line {line_no} has {len(fields)} values, expected {width} (truncated or malformed row)",
                frame=frame,
                field="row",
            )
        for col, text in enumerate(fields):
            if not _is_number(text):
                return CaptureError(
                    path,
                    f"line {line_no}: {text.strip()!r} is not a number",
                    frame=frame,
                    field=f"column {col + 1} ({csv_column_names()[col]})",
                )
        frame += 1
    return None


class RobotCsvReader(RobotReaderBase):
    """Robot CSV: ``x, y, z, qx, qy, qz, qw, q0..q28`` per row, rate ``IngestConfig.robot_csv_fps``.

    Root quaternion convention: **xyzw** (scalar last, columns 4-7) in the file; converted to wxyz.
    """

    name = "robot_csv"
    version = 1
    suffixes = (".csv",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """Suffix .csv, or a first line of 36 comma-separated numbers."""
        if Path(path).suffix.lower() == ".csv":
            return True
        first = head.split(b"\n", 1)[0].decode("utf-8-sig", "replace").strip()
        return _numeric_row(first, len(csv_column_names()))

    def read(self, path: Path, config: IngestConfig) -> CaptureResult:
        path = Path(path)
        require_nonempty_file(path)
        columns = csv_column_names()
        width = len(columns)
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise CaptureError(path, f"not a UTF-8 text file (byte {exc.start})") from None
        except OSError as exc:
            raise CaptureError(path, f"cannot read the file: {exc.strerror or exc}") from None
        check_count(path, text.count("\n") + 1, "max_lines", "lines")
        lines = text.splitlines()
        first = next((i for i, line in enumerate(lines) if line.strip()), None)
        if first is None:
            raise CaptureError(path, "empty file (no rows)")
        # A header names columns: no field of it is a number. A row with some numbers is data (maybe malformed).
        header = not any(_is_number(f) for f in lines[first].split("#", 1)[0].split(","))
        start = first + 1 if header else first
        data_lines = lines[start:]
        if not any(line.split("#", 1)[0].strip() for line in data_lines):
            raise CaptureError(path, "no data rows after the header")
        try:
            table = np.loadtxt(data_lines, delimiter=",", dtype=np.float64, ndmin=2, comments="#")
        except ValueError as exc:
            located = _locate_bad_row(path, data_lines, start + 1, width)
            raise (located or CaptureError(path, f"not a numeric CSV: {exc}")) from None
        if table.shape[1] != width:
            raise CaptureError(
                path,
                f"expected {width} columns (x, y, z, qx, qy, qz, qw, then {width - 7} joint positions in Unitree SDK "
                f"order), found {table.shape[1]}",
                field="columns",
            )
        fields = tuple(f"column {i + 1} ({name})" for i, name in enumerate(columns))
        track = Track(
            table[:, 0:3],
            quat_xyzw_to_wxyz(table[:, 3:7]),
            table[:, 7:],
            float(config.robot_csv_fps),
            pos_fields=fields[0:3],
            quat_field="columns 4-7 (qx, qy, qz, qw)",
            quat_fields=(fields[6], fields[3], fields[4], fields[5]),
            joint_fields=fields[7:],
        )
        details = {
            "layout": "robot CSV: x, y, z, qx, qy, qz, qw, 29 joints",
            "root_quat_convention_in_file": "xyzw",
            "header_row": header,
            "conversions": ["root quaternion xyzw -> wxyz", f"rate {config.robot_csv_fps:g} Hz from robot_csv_fps"],
        }
        return finish(path, self, track, config, details)
