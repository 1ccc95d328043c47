"""GMR pkl (wbdata/capture/robot_files/gmr_pkl.py): round trip and xyzw -> wxyz, refused without --trust-pickle,
malicious pickles refused even with it, bad fields named."""

from __future__ import annotations

import io
import os
import pickle

import numpy as np
import pytest

from tests.capture.robot_files.helpers import (
    ISAACLAB_ORDER,
    NUM_FRAMES,
    _assert_motion_equals,
    _config,
    _Evil,
    _gmr_dict,
    _known,
    _only_motion,
    _write_pickle,
)
from wbdata.capture.robot_files.gmr_pkl import GmrPickleReader
from wbdata.capture.safe_unpickler import SafeUnpickler
from wbdata.capture.trusted_unpickle import unpickle_limits
from wbdata.errors import CaptureError, UntrustedFileError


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
        SafeUnpickler(io.BytesIO(payload), limits=unpickle_limits()).load()
    arrays = {"a": np.arange(6.0).reshape(2, 3), "s": np.float32(2.5), "names": np.array(["a", "b"])}
    loaded = SafeUnpickler(io.BytesIO(pickle.dumps(arrays, protocol=4)), limits=unpickle_limits()).load()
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
