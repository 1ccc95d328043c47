"""Tests of wbdata/capture/robot_files.py: BeyondMimic/holosoma npz, GMR pkl and robot CSV readers.

Every fixture is written in tmp_path by the test itself, from known arrays.
"""

from __future__ import annotations

import dataclasses
import io
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

import wbdata.capture.robot_files as robot_files
from wbdata.capture.config import IngestConfig
from wbdata.capture.robot_files import (
    BeyondMimicReader,
    GmrPickleReader,
    RobotCsvReader,
    robot_file_bounds,
)
from wbdata.capture.safe_npz import RestrictedUnpickler
from wbdata.errors import CaptureError, SchemaError, UntrustedFileError
from wbdata.motion import RobotMotion
from wbdata.skeleton import g1_joint_names

NUM_FRAMES = 60  # 1.18 s at 50 Hz: longer than the default min_segment_s (1 s)

# Non-symmetric unit quaternions (wxyz) whose float64 norm is exactly 1.0, so renormalising leaves them
# bit-identical and the reader's output can be compared exactly.
QUAT_A_WXYZ = np.array([0.7059025442445032, 0.3480365654178443, -0.4186604062930267, 0.45309558744689377])
QUAT_B_WXYZ = np.array([0.42859456543367414, 0.6432851433954004, 0.23160300841438622, -0.590636071757292])

# Isaac Lab's breadth-first G1 articulation order (what BeyondMimic's csv_to_npz writes).
ISAACLAB_ORDER = (
    "left_hip_pitch_joint", "right_hip_pitch_joint", "waist_yaw_joint",
    "left_hip_roll_joint", "right_hip_roll_joint", "waist_roll_joint",
    "left_hip_yaw_joint", "right_hip_yaw_joint", "waist_pitch_joint",
    "left_knee_joint", "right_knee_joint",
    "left_shoulder_pitch_joint", "right_shoulder_pitch_joint",
    "left_ankle_pitch_joint", "right_ankle_pitch_joint",
    "left_shoulder_roll_joint", "right_shoulder_roll_joint",
    "left_ankle_roll_joint", "right_ankle_roll_joint",
    "left_shoulder_yaw_joint", "right_shoulder_yaw_joint",
    "left_elbow_joint", "right_elbow_joint",
    "left_wrist_roll_joint", "right_wrist_roll_joint",
    "left_wrist_pitch_joint", "right_wrist_pitch_joint",
    "left_wrist_yaw_joint", "right_wrist_yaw_joint",
)  # fmt: skip


@dataclasses.dataclass
class Known:
    """Known motion in wbdata conventions (wxyz, SDK order)."""

    root_pos_m: np.ndarray
    root_quat_wxyz: np.ndarray
    joint_pos_rad: np.ndarray

    @property
    def root_quat_xyzw(self) -> np.ndarray:
        return self.root_quat_wxyz[:, [1, 2, 3, 0]]

    def columns(self, names: tuple[str, ...]) -> np.ndarray:
        """Joint columns in the order of ``names``."""
        sdk = g1_joint_names()
        return self.joint_pos_rad[:, [sdk.index(n) for n in names]]


def _known(num_frames: int = NUM_FRAMES) -> Known:
    t = np.arange(num_frames)
    root = np.stack([0.01 * t, -0.02 * t + 0.5, 0.79 + 0.001 * t], axis=1)
    quat = np.where((t % 2 == 0)[:, None], QUAT_A_WXYZ, QUAT_B_WXYZ)
    # every joint column distinct and inside +-2 rad, so a column swap or unit error shows
    joints = 0.05 * (np.arange(29)[None, :] - 14) + 0.01 * np.sin(0.3 * t)[:, None]
    return Known(root, quat, joints)


def _config(**overrides) -> IngestConfig:
    return dataclasses.replace(IngestConfig(), **overrides)


def _only_motion(result) -> RobotMotion:
    assert len(result.segments) == 1
    motion = result.segments[0]
    assert isinstance(motion, RobotMotion)
    return motion


def _assert_motion_equals(motion: RobotMotion, known: Known, fps: float) -> None:
    np.testing.assert_array_equal(motion.root_pos_world_m, known.root_pos_m)
    np.testing.assert_array_equal(motion.root_quat_world_wxyz, known.root_quat_wxyz)
    np.testing.assert_array_equal(motion.joint_pos_rad, known.joint_pos_rad)
    assert motion.fps == fps
    assert motion.joint_names == g1_joint_names()
    assert motion.frame_valid.all()


class _Evil:
    """Pickles to a call of os.system that would create ``marker``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch '{self.marker}'",))


# ---- BeyondMimic / holosoma npz ---------------------------------------------------------------------------------


def _write_npz(path: Path, **arrays) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return path


def _holosoma_npz(path: Path, known: Known, **extra) -> Path:
    joint_pos = np.concatenate([known.root_pos_m, known.root_quat_wxyz, known.joint_pos_rad], axis=1)
    arrays = {"fps": np.array([50]), "joint_pos": joint_pos, "joint_vel": np.zeros((len(joint_pos), 35))}
    arrays.update(extra)
    return _write_npz(path, **arrays)


def test_beyondmimic_holosoma_layout_round_trips(tmp_path):
    known = _known()
    bodies = np.zeros((NUM_FRAMES, 2, 3))
    bodies[:, 1] = known.root_pos_m  # body 0 is MuJoCo's world body in holosoma's converter
    path = _holosoma_npz(
        tmp_path / "walk.npz",
        known,
        joint_names=np.array(g1_joint_names()),
        body_names=np.array(["world", "pelvis"]),
        body_pos_w=bodies,
        body_quat_w=np.tile([1.0, 0.0, 0.0, 0.0], (NUM_FRAMES, 2, 1)),
    )
    result = BeyondMimicReader().read(path, _config())
    motion = _only_motion(result)
    _assert_motion_equals(motion, known, fps=50.0)
    assert result.format == "beyondmimic"
    assert motion.source["format"] == "beyondmimic"
    assert motion.source["path"] == str(path.resolve())
    assert motion.source["fps"] == 50.0
    assert motion.source["frames"] == NUM_FRAMES
    assert motion.source["root_quat_convention_in_file"] == "wxyz"


def test_beyondmimic_holosoma_scalar_fps_and_no_names_means_sdk_order(tmp_path):
    known = _known()
    joint_pos = np.concatenate([known.root_pos_m, known.root_quat_wxyz, known.joint_pos_rad], axis=1)
    path = _write_npz(tmp_path / "m.npz", fps=np.float64(30.0), joint_pos=joint_pos.astype(np.float64))
    _assert_motion_equals(_only_motion(BeyondMimicReader().read(path, _config())), known, fps=30.0)


def test_beyondmimic_joint_names_reorder_to_sdk_order(tmp_path):
    known = _known()
    shuffled = tuple(reversed(g1_joint_names()))
    joint_pos = np.concatenate([known.root_pos_m, known.root_quat_wxyz, known.columns(shuffled)], axis=1)
    path = _write_npz(tmp_path / "m.npz", fps=np.array([50]), joint_pos=joint_pos, joint_names=np.array(shuffled))
    motion = _only_motion(BeyondMimicReader().read(path, _config()))
    np.testing.assert_array_equal(motion.joint_pos_rad, known.joint_pos_rad)
    assert any("reordered" in c for c in motion.source["conversions"])


def test_beyondmimic_isaaclab_layout_takes_root_from_pelvis_body(tmp_path):
    known = _known()
    body_pos = np.random.default_rng(0).normal(size=(NUM_FRAMES, 3, 3))
    body_quat = np.tile([1.0, 0.0, 0.0, 0.0], (NUM_FRAMES, 3, 1))
    body_pos[:, 2] = known.root_pos_m
    body_quat[:, 2] = known.root_quat_wxyz
    path = _write_npz(
        tmp_path / "bm.npz",
        fps=np.array([50]),
        joint_pos=known.columns(ISAACLAB_ORDER).astype(np.float64),
        joint_names=np.array(ISAACLAB_ORDER),
        body_pos_w=body_pos,
        body_quat_w=body_quat,
        body_names=np.array(["left_hip_pitch_link", "right_hip_pitch_link", "pelvis"]),
    )
    _assert_motion_equals(_only_motion(BeyondMimicReader().read(path, _config())), known, fps=50.0)


def test_beyondmimic_isaaclab_layout_without_body_names_uses_body_zero(tmp_path):
    known = _known()
    body_pos = np.zeros((NUM_FRAMES, 2, 3))
    body_quat = np.tile([1.0, 0.0, 0.0, 0.0], (NUM_FRAMES, 2, 1))
    body_pos[:, 0] = known.root_pos_m
    body_quat[:, 0] = known.root_quat_wxyz
    path = _write_npz(
        tmp_path / "bm.npz",
        fps=np.array([50]),
        joint_pos=known.columns(ISAACLAB_ORDER),
        joint_names=np.array(ISAACLAB_ORDER),
        body_pos_w=body_pos,
        body_quat_w=body_quat,
    )
    _assert_motion_equals(_only_motion(BeyondMimicReader().read(path, _config())), known, fps=50.0)


def test_beyondmimic_29_joints_without_joint_names_is_refused(tmp_path):
    known = _known()
    path = _write_npz(
        tmp_path / "bm.npz",
        fps=np.array([50]),
        joint_pos=known.joint_pos_rad,
        body_pos_w=known.root_pos_m[:, None],
        body_quat_w=known.root_quat_wxyz[:, None],
    )
    with pytest.raises(CaptureError, match="joint order is unknown") as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "joint_names"


def test_beyondmimic_29_joints_without_body_arrays_is_refused(tmp_path):
    known = _known()
    path = _write_npz(
        tmp_path / "bm.npz", fps=np.array([50]), joint_pos=known.joint_pos_rad, joint_names=np.array(g1_joint_names())
    )
    with pytest.raises(CaptureError, match="body_pos_w and body_quat_w") as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "body_pos_w"


def test_beyondmimic_root_disagreeing_with_pelvis_body_is_refused(tmp_path):
    known = _known()
    bodies = known.root_pos_m[:, None].copy()
    bodies[7:, 0, 2] += 0.2
    path = _holosoma_npz(
        tmp_path / "m.npz",
        known,
        body_names=np.array(["pelvis"]),
        body_pos_w=bodies,
        body_quat_w=known.root_quat_wxyz[:, None],
    )
    with pytest.raises(CaptureError, match="from body 'pelvis'") as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.frame == 7


def test_beyondmimic_wrong_width_names_field_and_shape(tmp_path):
    path = _write_npz(tmp_path / "m.npz", fps=np.array([50]), joint_pos=np.zeros((NUM_FRAMES, 30)))
    with pytest.raises(CaptureError, match=r"expected shape \(T, 36\)") as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "joint_pos"


def test_beyondmimic_bad_body_arrays_name_field_and_shape(tmp_path):
    known = _known()
    path = _write_npz(
        tmp_path / "bm.npz",
        fps=np.array([50]),
        joint_pos=known.joint_pos_rad,
        joint_names=np.array(g1_joint_names()),
        body_pos_w=np.zeros((NUM_FRAMES, 3, 2)),
        body_quat_w=np.zeros((NUM_FRAMES, 3, 4)),
    )
    with pytest.raises(
        CaptureError, match=rf"expected shape \({NUM_FRAMES}, N, 3\), got \({NUM_FRAMES}, 3, 2\)"
    ) as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "body_pos_w"
    flat = _write_npz(tmp_path / "flat.npz", fps=np.array([50]), joint_pos=np.zeros(36))
    with pytest.raises(CaptureError, match=r"expected shape \(T, 36\)"):
        BeyondMimicReader().read(flat, _config())


@pytest.mark.parametrize("fps", [np.array([0]), np.array([30, 30]), np.array(["30"]), np.array([np.nan])])
def test_beyondmimic_bad_fps_is_refused(tmp_path, fps):
    path = _holosoma_npz(tmp_path / "m.npz", _known(), fps=fps)
    with pytest.raises(CaptureError) as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "fps"


def test_beyondmimic_missing_fps_is_refused(tmp_path):
    path = _write_npz(tmp_path / "m.npz", joint_pos=np.zeros((NUM_FRAMES, 36)))
    with pytest.raises(CaptureError, match="missing") as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "fps"


def test_beyondmimic_nan_names_frame_and_joint(tmp_path):
    known = _known()
    known.joint_pos_rad[12, g1_joint_names().index("left_knee_joint")] = np.nan
    path = _holosoma_npz(tmp_path / "m.npz", known)
    with pytest.raises(CaptureError, match="not a finite number") as err:
        BeyondMimicReader().read(path, _config())
    assert (err.value.frame, err.value.field) == (12, "joint_pos[left_knee_joint]")


def test_beyondmimic_object_array_refused_without_trust(tmp_path):
    known = _known()
    path = _holosoma_npz(tmp_path / "m.npz", known, joint_names=np.array(list(g1_joint_names()), dtype=object))
    with pytest.raises(UntrustedFileError, match="--trust-pickle") as err:
        BeyondMimicReader().read(path, _config())
    assert err.value.field == "joint_names"
    assert str(path) in str(err.value)
    # with trust, the object array goes through the restricted unpickler and is used
    motion = _only_motion(BeyondMimicReader().read(path, _config(trust_pickle=True)))
    _assert_motion_equals(motion, known, fps=50.0)


def _npz_with_raw_member(path: Path, arrays: dict, name: str, dtype: np.dtype, shape: tuple, payload: bytes) -> Path:
    """An npz whose member ``name`` is a hand-built .npy (header for ``dtype``/``shape``, then ``payload``)."""
    _write_npz(path, **arrays)
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        npy, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr(f"{name}.npy", npy.getvalue() + payload)
    return path


def test_beyondmimic_malicious_object_array_refused_even_with_trust(tmp_path):
    marker = tmp_path / "pwned"
    known = _known()
    joint_pos = np.concatenate([known.root_pos_m, known.root_quat_wxyz, known.joint_pos_rad], axis=1)
    path = _npz_with_raw_member(
        tmp_path / "evil.npz",
        {"fps": np.array([50]), "joint_pos": joint_pos},
        "joint_names",
        np.dtype(object),
        (29,),
        pickle.dumps(_Evil(marker), protocol=4),
    )
    with pytest.raises(CaptureError, match="refused to unpickle") as err:
        BeyondMimicReader().read(path, _config(trust_pickle=True))
    assert err.value.field == "joint_names"
    assert not marker.exists()


def test_beyondmimic_unused_object_member_is_never_read(tmp_path):
    marker = tmp_path / "pwned"
    known = _known()
    joint_pos = np.concatenate([known.root_pos_m, known.root_quat_wxyz, known.joint_pos_rad], axis=1)
    path = _npz_with_raw_member(
        tmp_path / "m.npz",
        {"fps": np.array([50]), "joint_pos": joint_pos},
        "joint_vel",
        np.dtype(object),
        (1,),
        pickle.dumps(_Evil(marker), protocol=4),
    )
    _assert_motion_equals(_only_motion(BeyondMimicReader().read(path, _config())), known, fps=50.0)
    assert not marker.exists()


def test_beyondmimic_corrupt_zip_is_a_capture_error(tmp_path):
    path = tmp_path / "broken.npz"
    path.write_bytes(b"PK\x03\x04" + b"\x00" * 40)
    with pytest.raises(CaptureError, match="not a readable npz"):
        BeyondMimicReader().read(path, _config())


def test_beyondmimic_sniff(tmp_path):
    reader = BeyondMimicReader()
    ours = _holosoma_npz(tmp_path / "a.npz", _known())
    amass = _write_npz(tmp_path / "b.npz", poses=np.zeros((2, 156)), trans=np.zeros((2, 3)), mocap_framerate=120.0)
    text = tmp_path / "c.npz"
    text.write_text("not a zip")
    assert reader.sniff(ours, ours.read_bytes()[:4096])
    assert not reader.sniff(amass, amass.read_bytes()[:4096])
    assert not reader.sniff(text, text.read_bytes())


# ---- GMR pkl ------------------------------------------------------------------------------------------------------


def _gmr_dict(known: Known, **overrides) -> dict:
    data = {
        "fps": 30,
        "root_pos": known.root_pos_m.copy(),
        "root_rot": known.root_quat_xyzw.copy(),
        "dof_pos": known.joint_pos_rad.copy(),
        "local_body_pos": np.zeros((len(known.root_pos_m), 3, 3), np.float32),
        "link_body_list": ["pelvis", "left_hip_pitch_link", "torso_link"],
    }
    data.update(overrides)
    return data


def _write_pickle(path: Path, obj, protocol: int = pickle.DEFAULT_PROTOCOL) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        pickle.dump(obj, fh, protocol=protocol)
    return path


@pytest.mark.parametrize("protocol", [2, 4, 5])
def test_gmr_round_trips_and_converts_xyzw_to_wxyz(tmp_path, protocol):
    known = _known()
    path = _write_pickle(tmp_path / "clip.pkl", _gmr_dict(known, fps=np.float64(30.0)), protocol)
    result = GmrPickleReader().read(path, _config(trust_pickle=True))
    motion = _only_motion(result)
    _assert_motion_equals(motion, known, fps=30.0)
    # the file's xyzw (x, y, z, w) became (w, x, y, z): check one non-symmetric quaternion component-wise
    x, y, z, w = known.root_quat_xyzw[0]
    np.testing.assert_array_equal(motion.root_quat_world_wxyz[0], [w, x, y, z])
    assert result.format == "gmr_pkl"
    assert motion.source["frames"] == NUM_FRAMES and motion.source["fps"] == 30.0
    assert motion.source["root_quat_convention_in_file"] == "xyzw"


def test_gmr_without_trust_is_refused_naming_the_file_and_flag(tmp_path):
    path = _write_pickle(tmp_path / "clip.pkl", _gmr_dict(_known()))
    with pytest.raises(UntrustedFileError) as err:
        GmrPickleReader().read(path, _config())
    message = str(err.value)
    assert str(path) in message
    assert "--trust-pickle" in message


def test_gmr_malicious_pickle_refused_even_with_trust(tmp_path):
    marker = tmp_path / "pwned"
    path = _write_pickle(tmp_path / "evil.pkl", _gmr_dict(_known(), fps=_Evil(marker)))
    with pytest.raises(CaptureError, match="refused to unpickle.*system"):
        GmrPickleReader().read(path, _config(trust_pickle=True))
    assert not marker.exists()


def test_restricted_unpickler_refuses_globals_outside_the_allow_list():
    payload = pickle.dumps(os.system, protocol=4)
    with pytest.raises(pickle.UnpicklingError):
        RestrictedUnpickler(io.BytesIO(payload)).load()
    arrays = {"a": np.arange(6.0).reshape(2, 3), "s": np.float32(2.5), "names": np.array(["a", "b"])}
    loaded = RestrictedUnpickler(io.BytesIO(pickle.dumps(arrays, protocol=4))).load()
    np.testing.assert_array_equal(loaded["a"], arrays["a"])
    assert loaded["s"] == np.float32(2.5) and loaded["names"].tolist() == ["a", "b"]


def test_gmr_dof_names_reorder_to_sdk_order(tmp_path):
    known = _known()
    data = _gmr_dict(known, dof_pos=known.columns(ISAACLAB_ORDER), dof_names=list(ISAACLAB_ORDER))
    path = _write_pickle(tmp_path / "clip.pkl", data)
    motion = _only_motion(GmrPickleReader().read(path, _config(trust_pickle=True)))
    np.testing.assert_array_equal(motion.joint_pos_rad, known.joint_pos_rad)


@pytest.mark.parametrize(
    ("overrides", "field", "message"),
    [
        ({"dof_pos": np.zeros((NUM_FRAMES, 23))}, "dof_pos", rf"expected shape \({NUM_FRAMES}, 29\)"),
        ({"root_rot": np.zeros((NUM_FRAMES, 3))}, "root_rot", rf"expected shape \({NUM_FRAMES}, 4\)"),
        ({"root_pos": [[0.0, 0.0], [1.0]]}, "root_pos", "expected numbers"),
        ({"fps": -30}, "fps", "positive"),
    ],
)
def test_gmr_bad_fields_are_named(tmp_path, overrides, field, message):
    path = _write_pickle(tmp_path / "clip.pkl", _gmr_dict(_known(), **overrides))
    with pytest.raises(CaptureError, match=message) as err:
        GmrPickleReader().read(path, _config(trust_pickle=True))
    assert err.value.field == field


def test_gmr_missing_key_and_non_dict(tmp_path):
    data = _gmr_dict(_known())
    del data["dof_pos"]
    with pytest.raises(CaptureError, match="missing") as err:
        GmrPickleReader().read(_write_pickle(tmp_path / "a.pkl", data), _config(trust_pickle=True))
    assert err.value.field == "dof_pos"
    with pytest.raises(CaptureError, match="expected a dict"):
        GmrPickleReader().read(_write_pickle(tmp_path / "b.pkl", [1, 2]), _config(trust_pickle=True))


def test_gmr_truncated_pickle_is_a_capture_error(tmp_path):
    full = pickle.dumps(_gmr_dict(_known()), protocol=4)
    path = tmp_path / "cut.pkl"
    path.write_bytes(full[: len(full) // 2])
    with pytest.raises(CaptureError, match="not a readable pickle"):
        GmrPickleReader().read(path, _config(trust_pickle=True))


def test_gmr_nan_quaternion_and_degrees(tmp_path):
    known = _known()
    rot = known.root_quat_xyzw.copy()
    rot[5, 3] = np.nan  # w of frame 5
    with pytest.raises(CaptureError) as err:
        GmrPickleReader().read(
            _write_pickle(tmp_path / "a.pkl", _gmr_dict(known, root_rot=rot)), _config(trust_pickle=True)
        )
    assert (err.value.frame, err.value.field) == (5, "root_rot[w]")
    degrees = np.rad2deg(known.joint_pos_rad)
    with pytest.raises(CaptureError, match="look like degrees") as err:
        GmrPickleReader().read(
            _write_pickle(tmp_path / "b.pkl", _gmr_dict(known, dof_pos=degrees)), _config(trust_pickle=True)
        )
    assert err.value.frame == 0 and err.value.field.startswith("dof_pos[")


def test_gmr_sniff(tmp_path):
    reader = GmrPickleReader()
    assert reader.sniff(tmp_path / "x.PKL", b"")
    assert reader.sniff(tmp_path / "x.bin", pickle.dumps({"a": 1}, protocol=4))
    assert not reader.sniff(tmp_path / "x.bin", b"\x80\x09junk")
    assert not reader.sniff(tmp_path / "x.bin", b"1,2,3")


# ---- robot CSV ----------------------------------------------------------------------------------------------------


def _csv_table(known: Known) -> np.ndarray:
    return np.concatenate([known.root_pos_m, known.root_quat_xyzw, known.joint_pos_rad], axis=1)


def _write_csv(path: Path, table: np.ndarray, header: str | None = None) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    np.savetxt(buffer, table, fmt="%.17g", delimiter=",")
    path.write_text((header + "\n" if header else "") + buffer.getvalue(), encoding="utf-8")
    return path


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


# ---- shared behaviour ---------------------------------------------------------------------------------------------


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


def test_bounds_schema_errors_name_the_key(monkeypatch):
    good = {
        "schema": "wbdata.robot_files",
        "version": 1,
        "root_body": {"name": "pelvis", "agreement_m": 0.001},
        "root_quaternion": {"renormalise_within": 0.01, "report_above": 1e-4},
        "joint_positions": {"max_abs_rad": "2pi"},
    }
    monkeypatch.setattr(robot_files, "load_schema", lambda rel, kind: good)
    robot_file_bounds.cache_clear()
    try:
        with pytest.raises(SchemaError, match="joint_positions.max_abs_rad"):
            robot_file_bounds()
    finally:
        robot_file_bounds.cache_clear()
