"""Malformed capture files of issue 9 item 6, built here (no external data): overflowing numbers (timestamps, a GMR
int of 10**400, positions of 1e300 m in PICO, BVH, AMASS and robot files), odd digits and
duplicate lines in BVH headers, a denormal frame time, a 10,000-deep hierarchy, npz members declaring terabytes.

Each builder takes a directory and returns the file it wrote; ``BAD_INPUTS`` maps a case name to
``(builder, frame, field)``: the frame (or None) and field the one-line error must name."""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tests.capture.bvh.helpers import lafan_tpose_text
from wbdata.sample_data import sample_capture_path

#: The first lines of the bundled synthetic PICO sample: the header line, then frames (about 1.4 s).
_SAMPLE_LINES = sample_capture_path().read_text(encoding="utf-8").splitlines()[:101]


def _pico_with_frame(directory: Path, name: str, index: int, edit: Callable[[dict], str]) -> Path:
    """The sample's first 100 frames with frame ``index`` (0-based after the header line) replaced by ``edit``'s
    JSON text (raw text, so numbers json.dumps cannot write, such as 1e300 as a timestamp, survive)."""
    lines = list(_SAMPLE_LINES)
    lines[1 + index] = edit(json.loads(lines[1 + index]))
    path = directory / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _raw_timestamp(text: str) -> Callable[[dict], str]:
    def edit(frame: dict) -> str:
        frame["timeStampNs"] = 123456789
        return json.dumps(frame).replace('"timeStampNs": 123456789', f'"timeStampNs": {text}')

    return edit


def pico_timestamp_near_2_64(d: Path) -> Path:
    return _pico_with_frame(d, "ts_2_64.txt", 40, _raw_timestamp("18446744073709551610"))


def pico_timestamp_1e300(d: Path) -> Path:
    return _pico_with_frame(d, "ts_1e300.txt", 40, _raw_timestamp("1e300"))


def pico_joint_1e300(d: Path) -> Path:
    def edit(frame: dict) -> str:
        frame["Body"]["joints"][5]["p"] = "1e300,0.9,0.1,0,0,0,1"
        return json.dumps(frame)

    return _pico_with_frame(d, "joint_1e300.txt", 40, edit)


def gmr_value_10_pow_400(d: Path) -> Path:
    """A GMR pkl (plain lists) whose root_pos holds the int 10**400 (beyond float range) in frame 7."""
    frames = 20
    root_pos = [[0.0, 0.0, 0.78] for _ in range(frames)]
    root_pos[7][0] = 10**400
    data = {
        "fps": 30,
        "root_pos": root_pos,
        "root_rot": [[0.0, 0.0, 0.0, 1.0]] * frames,
        "dof_pos": [[0.0] * 29] * frames,
    }
    path = d / "big_int.pkl"
    path.write_bytes(pickle.dumps(data, protocol=4))
    return path


def robot_csv_1e300(d: Path) -> Path:
    rows = np.zeros((60, 36))
    rows[:, 2], rows[:, 6] = 0.78, 1.0
    rows[30, 10] = 1e300
    path = d / "huge.csv"
    np.savetxt(path, rows, delimiter=",")
    return path


def beyondmimic_root_1e300(d: Path) -> Path:
    joint_pos = np.zeros((60, 36))
    joint_pos[:, 2], joint_pos[:, 3] = 0.78, 1.0  # root z m, qw
    joint_pos[30, 0] = 1e300
    path = d / "far_root.npz"
    np.savez(path, joint_pos=joint_pos, fps=np.array(50.0))
    return path


def amass_trans_1e300(d: Path) -> Path:
    trans = np.zeros((60, 3))
    trans[30, 0] = 1e300
    path = d / "far_trans.npz"
    np.savez(
        path,
        poses=np.zeros((60, 156)),
        trans=trans,
        betas=np.zeros(16),
        gender=np.array("neutral"),
        mocap_framerate=np.array(60.0),
    )
    return path


def bvh_root_position_1e300(d: Path) -> Path:
    lines = lafan_tpose_text(40).splitlines()
    row = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1 + 9  # frame 9
    values = lines[row].split()
    lines[row] = " ".join(["1e300", *values[1:]])  # Hips Xposition
    path = d / "far_root.bvh"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _bvh(d: Path, name: str, old: str, new: str) -> Path:
    text = lafan_tpose_text(40)
    assert old in text
    path = d / name
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def bvh_superscript_frame_count(d: Path) -> Path:
    return _bvh(d, "sup.bvh", "Frames: 40", "Frames: \u00b2")  # '²'.isdigit() is True, int('²') fails


def bvh_arabic_indic_channel_count(d: Path) -> Path:
    return _bvh(d, "arabic.bvh", "CHANNELS 6", "CHANNELS \u0663")  # Arabic-Indic three


def bvh_denormal_frame_time(d: Path) -> Path:
    return _bvh(d, "denormal.bvh", "Frame Time: 0.033333", "Frame Time: 5e-324")


def bvh_duplicate_channels(d: Path) -> Path:
    return _bvh(d, "dup.bvh", "CHANNELS 6 Xposition", "CHANNELS 3 Zrotation Yrotation Xrotation\nCHANNELS 6 Xposition")


def bvh_10000_deep(d: Path) -> Path:
    deep = "".join(f"JOINT d{i}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n" for i in range(10_000)) + "}\n" * 10_000
    return _bvh(d, "deep.bvh", "ROOT Hips\n{\n", "ROOT Hips\n{\n" + deep)


def _npy_header(shape: tuple[int, ...]) -> bytes:
    header = io.BytesIO()
    np.lib.format.write_array_header_2_0(header, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return header.getvalue()


def _npy(value: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, value)
    return buf.getvalue()


def _npz(path: Path, huge: str, shape: tuple[int, ...], members: dict[str, np.ndarray]) -> Path:
    """An npz whose member ``huge`` declares ``shape`` float64 (terabytes) but stores 64 KiB of zeros."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(f"{huge}.npy", _npy_header(shape) + bytes(1 << 16))
        for key, value in members.items():
            zf.writestr(f"{key}.npy", _npy(value))
    return path


def amass_npz_declaring_terabytes(d: Path) -> Path:
    return _npz(
        d / "tb_amass.npz",
        "poses",
        (10**12, 156),
        {"trans": np.zeros((6, 3)), "betas": np.zeros(16), "mocap_framerate": np.array(120.0)},
    )


def beyondmimic_npz_declaring_terabytes(d: Path) -> Path:
    return _npz(d / "tb_motion.npz", "joint_pos", (10**12, 36), {"fps": np.array(50.0)})


def label_npz_declaring_terabytes(d: Path) -> Path:
    """Looks like a label file of ``label-uwbc`` (its metadata member says so) with a uwbc member of terabytes."""
    meta = np.array(json.dumps({"format": "wbdata.uwbc_labels/2"}))
    return _npz(d / "tb.labels.npz", "uwbc", (10**12, 56), {"__meta_json__": meta})


#: case -> (builder, frame the error names or None, the field (or words) the error names)
BAD_INPUTS: dict[str, tuple[Callable[[Path], Path], int | None, str]] = {
    "pico_timestamp_near_2_64": (pico_timestamp_near_2_64, 40, "timeStampNs"),
    "pico_timestamp_1e300": (pico_timestamp_1e300, 40, "timeStampNs"),
    "pico_joint_1e300": (pico_joint_1e300, 40, "Body.joints[5]"),
    # refused while unpickling, before the dict exists: the reason names the value, not where it sits
    "gmr_value_10_pow_400": (gmr_value_10_pow_400, None, "an integer of 1329 bits"),
    "robot_csv_1e300": (robot_csv_1e300, 30, "left_knee_joint"),
    "beyondmimic_root_1e300": (beyondmimic_root_1e300, 30, "joint_pos[root_x]"),
    "amass_trans_1e300": (amass_trans_1e300, 30, "trans[x]"),
    "bvh_root_position_1e300": (bvh_root_position_1e300, 9, "MOTION (Hips position)"),
    "bvh_superscript_frame_count": (bvh_superscript_frame_count, None, "Frames"),
    "bvh_arabic_indic_channel_count": (bvh_arabic_indic_channel_count, None, "HIERARCHY"),
    "bvh_denormal_frame_time": (bvh_denormal_frame_time, None, "Frame Time"),
    "bvh_duplicate_channels": (bvh_duplicate_channels, None, "HIERARCHY"),
    "bvh_10000_deep": (bvh_10000_deep, None, "HIERARCHY"),
    "amass_npz_declaring_terabytes": (amass_npz_declaring_terabytes, None, "poses"),
    "beyondmimic_npz_declaring_terabytes": (beyondmimic_npz_declaring_terabytes, None, "joint_pos"),
    "label_npz_declaring_terabytes": (label_npz_declaring_terabytes, None, "uwbc"),
}
