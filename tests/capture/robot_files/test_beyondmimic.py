"""BeyondMimic / holosoma / mjlab npz (wbdata/capture/robot_files/beyondmimic.py): both layouts round-trip from
known arrays; joint orders, root bodies, fps, NaN, object members and corrupt zips are handled or named."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from tests.capture.robot_files.helpers import (
    ISAACLAB_ORDER,
    NUM_FRAMES,
    _assert_motion_equals,
    _config,
    _Evil,
    _holosoma_npz,
    _known,
    _npz_with_raw_member,
    _only_motion,
    _write_npz,
)
from wbdata.capture.robot_files.beyondmimic import BeyondMimicReader
from wbdata.errors import CaptureError, UntrustedFileError
from wbdata.skeleton import g1_joint_names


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
