"""Input size guards (schemas/capture/ingest.yaml ``limits:``) and the number/header edge cases of issue 9: each is a
one-line CaptureError naming the file and field, and memory stays bounded (peaks measured with tracemalloc)."""

from __future__ import annotations

import io
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests.capture.bvh.helpers import lafan_tpose_text
from wbdata.capture.config import IngestConfig
from wbdata.capture.limits import check_npz_sizes
from wbdata.capture.registry import read_capture
from wbdata.dataset.refs import check_name, check_version
from wbdata.errors import CaptureError, WbdataError

CONFIG = IngestConfig.defaults().with_overrides(min_segment_s=0.0, max_joint_speed_m_s=1e9)


def _peak_error(path: Path, fmt: str | None = None) -> tuple[CaptureError, int]:
    """The CaptureError of reading ``path`` (as format ``fmt``, else detected) and the peak traced bytes."""
    tracemalloc.start()
    try:
        with pytest.raises(CaptureError) as info:
            read_capture(path, CONFIG, fmt)
        return info.value, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _one_line(exc: Exception, path: Path) -> str:
    text = str(exc)
    assert "\n" not in text and str(path) in text
    return text


# ---- memory amplification (issue 9 item 7): before the guards 1.4 GB, 3.2 GB and 2.5 GB -------------------------
def test_pico_file_of_tiny_lines_stays_small(tmp_path):
    path = tmp_path / "tiny.txt"
    path.write_bytes(b'{"timeStampNs":1}\n' + b"1\n" * 440_000)  # 880 KB, 440,001 lines
    exc, peak = _peak_error(path, "pico")
    assert exc.frame == 1 and "line 2" in _one_line(exc, path)
    assert peak < 120 * 2**20, f"peak {peak / 2**20:.0f} MiB"


def _with_empty_joints(text: str, count: int, path: Path) -> Path:
    """``text`` (a BVH) with ``count`` channel-less joints added under the root, written to ``path``."""
    empty = "".join(f"JOINT pad{i}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n}}\n" for i in range(count))
    head, rest = text.split("ROOT Hips\n{\n", 1)
    path.write_text(head + "ROOT Hips\n{\n" + empty + rest)
    return path


def test_bvh_with_thousands_of_empty_joints_is_refused_before_fk(tmp_path):
    path = _with_empty_joints(lafan_tpose_text(3), 50_000, tmp_path / "pad.bvh")  # ~2.2 MB
    exc, peak = _peak_error(path)
    assert exc.field == "HIERARCHY" and "max_joints" in _one_line(exc, path)
    assert peak < 400 * 2**20, f"peak {peak / 2**20:.0f} MiB"


def test_bvh_with_few_hundred_unmapped_joints_reads_with_fk_on_mapped_joints_only(tmp_path):
    text = lafan_tpose_text(200)
    path = _with_empty_joints(text, 400, tmp_path / "pad.bvh")
    plain = tmp_path / "plain.bvh"
    plain.write_text(text)
    a, b = read_capture(path, CONFIG).segments[0], read_capture(plain, CONFIG).segments[0]
    np.testing.assert_allclose(a.joint_pos_world_m, b.joint_pos_world_m, atol=1e-12)


def _npz_declaring(path: Path, shape: tuple[int, ...], stored_bytes: int = 1 << 16) -> Path:
    """An npz whose poses.npy header declares ``shape`` float64 but holds only ``stored_bytes`` of zeros."""
    header = io.BytesIO()
    np.lib.format.write_array_header_2_0(header, {"descr": "<f8", "fortran_order": False, "shape": shape})
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("poses.npy", header.getvalue() + bytes(stored_bytes))
        buf = io.BytesIO()
        np.save(buf, np.array(120.0))
        zf.writestr("mocap_framerate.npy", buf.getvalue())
    return path


@pytest.mark.parametrize(
    "shape, limit",
    [
        ((2_000_000, 165), "max_declared_array_bytes"),  # 2.6 GB
        ((10**12, 156), "max_declared_array_bytes"),  # terabytes
        ((100_000, 165), "max_npz_expansion_ratio"),
    ],
)  # 132 MB from 1 MB
def test_npz_declared_sizes_are_checked_before_decoding(tmp_path, shape, limit):
    path = _npz_declaring(tmp_path / "bomb.npz", shape, 1 << 20)
    exc, peak = _peak_error(path, "amass")
    assert exc.field == "poses" and limit in _one_line(exc, path)
    assert peak < 32 * 2**20, f"peak {peak / 2**20:.0f} MiB"


def test_npz_sizes_of_a_real_array_are_its_bytes(tmp_path):
    path = tmp_path / "a.npz"
    np.savez_compressed(path, poses=np.zeros((7, 165)), fps=np.array(30.0))
    assert check_npz_sizes(path) == {"poses": 7 * 165 * 8, "fps": 8}


# ---- headers and numbers (issue 9 item 6 and Low) ------------------------------------------------------------------
def _bvh(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = lafan_tpose_text(3)
    assert old in text
    path = tmp_path / "edit.bvh"
    path.write_text(text.replace(old, new, count))
    return path


@pytest.mark.parametrize(
    "old, new, field, words",
    [
        ("Frame Time: 0.033333", "Frame Time: 5e-324", "Frame Time", "outside"),  # denormal
        ("Frame Time: 0.033333", "Frame Time: 1e300", "Frame Time", "outside"),  # fps 1e-300
        ("Frames: 3", "Frames: \u00b2", "Frames", "not a frame count"),  # superscript two: isdigit() but not int()
        ("CHANNELS 6", "CHANNELS \u0663", "HIERARCHY", "not a count"),  # Arabic-Indic three
        ("CHANNELS 6", "CHANNELS 99999999999", "HIERARCHY", "not a count"),
        (
            "CHANNELS 6 Xposition",
            "CHANNELS 3 Zrotation Yrotation Xrotation\nCHANNELS 6 Xposition",
            "HIERARCHY",
            "second CHANNELS",
        ),
    ],
)
def test_bvh_header_edge_cases_are_field_errors(tmp_path, old, new, field, words):
    path = _bvh(tmp_path, old, new)
    exc, _ = _peak_error(path)
    assert exc.field == field and words in _one_line(exc, path)


def test_bvh_10000_deep_hierarchy_is_a_depth_error(tmp_path):
    deep = "".join(f"JOINT d{i}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n" for i in range(10_000)) + "}\n" * 10_000
    path = _bvh(tmp_path, "ROOT Hips\n{\n", "ROOT Hips\n{\n" + deep)
    exc, _ = _peak_error(path)
    assert exc.field == "HIERARCHY" and "max_hierarchy_depth" in _one_line(exc, path)


@pytest.mark.parametrize("ts", ["18446744073709551610", "1e300", "-5"])
def test_pico_timestamps_outside_int64_are_field_errors(tmp_path, ts):
    path = tmp_path / "ts.txt"
    path.write_text('{"timeStampNs": 1000}\n{"timeStampNs": ' + ts + "}\n")
    exc, _ = _peak_error(path, "pico")
    assert exc.field == "timeStampNs" and exc.frame is not None and "line 2" in _one_line(exc, path)


def _amass(path: Path, **overrides: np.ndarray) -> Path:
    arrays = {
        "poses": np.zeros((6, 156)),
        "trans": np.zeros((6, 3)),
        "betas": np.zeros(16),
        "gender": np.array("neutral"),
        "mocap_framerate": np.array(120.0),
    }
    np.savez(path, **{**arrays, **overrides})
    return path


def test_complex_amass_arrays_are_refused_not_cast(tmp_path):
    exc, _ = _peak_error(_amass(tmp_path / "c.npz", poses=np.zeros((6, 156), complex)))
    assert exc.field == "poses" and "real" in str(exc)


@pytest.mark.parametrize("fps", [1e-300, 1e9])
def test_amass_frame_rate_outside_the_bounds_is_refused(tmp_path, fps):
    exc, _ = _peak_error(_amass(tmp_path / "f.npz", mocap_framerate=np.array(fps)))
    assert exc.field == "mocap_framerate" and "outside" in str(exc)


def test_gmr_int_beyond_float_range_is_a_field_error(tmp_path):
    from wbdata.capture.robot_files.track import float_array

    with pytest.raises(CaptureError) as info:
        float_array(tmp_path / "g.pkl", "root_pos", [[10**400, 0, 0]], (None, 3))
    assert info.value.field == "root_pos"


@pytest.mark.parametrize("check, value", [(check_name, "pick\n"), (check_version, "1.0.0\n")])
def test_names_and_versions_with_a_trailing_newline_are_refused(check, value):
    with pytest.raises(WbdataError):
        check(value)


def test_bvh_rotation_beyond_the_angle_bound_is_a_field_error(tmp_path):
    """sin/cos of 1e300 degrees is finite garbage (numpy raises nothing): refused naming line, frame and channel;
    an unwrapped 720 degrees (the same rotation as the T-pose's) still reads."""
    text = lafan_tpose_text(300)
    head, _, motion = text.partition("MOTION\n")
    lines = motion.splitlines()

    def with_root_rotation(value: str, name: str):
        frame1 = lines[3].split()  # "Frames:", "Frame Time:", then frames 0, 1, ...: frame 1 is lines[3]
        frame1[3] = str(float(frame1[3]) + float(value))  # the root's first rotation channel (Zrotation)
        path = tmp_path / name
        path.write_text(head + "MOTION\n" + "\n".join(lines[:3] + [" ".join(frame1)] + lines[4:]) + "\n")
        return path

    with pytest.raises(CaptureError) as info:
        read_capture(with_root_rotation("1e300", "garbage.bvh"), IngestConfig.defaults())
    err = info.value
    assert err.frame == 1 and "Zrotation" in err.field and "max_abs_angle_deg" in str(err)
    assert read_capture(with_root_rotation("720", "unwrapped.bvh"), IngestConfig.defaults()).segments
