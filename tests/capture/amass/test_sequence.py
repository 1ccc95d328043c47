"""The fields of an AMASS-style npz (wbdata/capture/amass/sequence.py): frame rates, genders, separate SMPL-X keys,
object arrays, NaN and bad fields named by field and frame, garbled files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.capture.amass_helpers import (
    READER,
    capture,
    config,
    write_capture,
)
from wbdata.errors import CaptureError, UntrustedFileError


@pytest.mark.parametrize("key", ["mocap_framerate", "mocap_frame_rate"])
def test_both_frame_rate_spellings(models, tmp_path, key):
    root, _ = models
    arrays = capture("smpl")
    del arrays["mocap_framerate"]
    arrays[key] = np.array(120.0)
    motion = READER.read(write_capture(tmp_path / "a.npz", **arrays), config(root)).segments[0]
    assert motion.fps == 120.0
    np.testing.assert_allclose(np.diff(motion.timestamps_s), 1 / 120.0)


def test_missing_frame_rate_names_the_field(models, tmp_path):
    root, _ = models
    arrays = capture("smpl")
    del arrays["mocap_framerate"]
    with pytest.raises(CaptureError) as err:
        READER.read(write_capture(tmp_path / "a.npz", **arrays), config(root))
    assert err.value.field == "mocap_framerate" and "mocap_frame_rate" in str(err.value)


@pytest.mark.parametrize(
    "gender", ["male", b"male", np.array(b"male"), np.array([b"male"]), np.bytes_(b"MALE "), "b'male'"]
)
def test_gender_as_str_or_bytes_selects_the_gendered_model(models, tmp_path, gender):
    root, written = models
    path = write_capture(tmp_path / "a.npz", **capture("smplh", gender=gender))
    motion = READER.read(path, config(root)).segments[0]
    assert motion.source["gender"] == "male"
    assert Path(motion.source["body_model"]["path"]).name == "SMPLH_MALE.npz"
    assert motion.subject_height_m == pytest.approx(1.71 * 1.04, abs=1e-5)


def test_object_array_refused_without_trust_flag_and_read_with_it(models, tmp_path):
    root, _ = models
    path = write_capture(tmp_path / "a.npz", **capture("smplh", gender=np.array(["male"], dtype=object)))
    with pytest.raises(UntrustedFileError) as err:
        READER.read(path, config(root))
    assert "--trust-pickle" in str(err.value) and err.value.field == "gender" and str(path) in str(err.value)
    motion = READER.read(path, config(root, trust_pickle=True)).segments[0]
    assert motion.source["gender"] == "male"


@pytest.mark.parametrize("field, frame", [("poses", 7), ("trans", 12)])
def test_nan_names_frame_and_field(models, tmp_path, field, frame):
    root, _ = models
    arrays = capture("smplh")
    arrays[field][frame, 2] = np.nan
    with pytest.raises(CaptureError) as err:
        READER.read(write_capture(tmp_path / "a.npz", **arrays), config(root))
    assert (err.value.frame, err.value.field) == (frame, field)
    assert f"frame {frame}" in str(err.value) and str(tmp_path / "a.npz") in str(err.value)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"poses": np.zeros((40, 99))}, "poses"),
        ({"trans": np.zeros((40, 2))}, "trans"),
        ({"trans": np.zeros((39, 3))}, "trans"),
        ({"betas": np.random.default_rng(0).normal(size=(40, 16))}, "betas"),
        ({"gender": "robot"}, "gender"),
        ({"mocap_framerate": np.array(-30.0)}, "mocap_framerate"),
        ({"poses": np.array(["a"] * 72 * 40).reshape(40, 72)}, "poses"),
    ],
)
def test_bad_fields_are_named(models, tmp_path, change, field):
    root, _ = models
    arrays = capture("smpl", **change)
    with pytest.raises(CaptureError) as err:
        READER.read(write_capture(tmp_path / "a.npz", **arrays), config(root))
    assert err.value.field == field


def test_truncated_garbled_and_non_npz_files_are_capture_errors(models, tmp_path):
    root, _ = models
    good = write_capture(tmp_path / "good.npz", **capture("smpl")).read_bytes()
    cases = {
        "truncated.npz": good[: len(good) // 2],
        "garbled.npz": b"PK\x03\x04" + bytes(range(256)) * 8,
        "flipped.npz": good[:200] + bytes(b ^ 0xFF for b in good[200:1200]) + good[1200:],
        "empty.npz": b"",
    }
    np.save(tmp_path / "array.npy", np.zeros(3))
    cases["array.npz"] = (tmp_path / "array.npy").read_bytes()
    for name, data in cases.items():
        path = tmp_path / name
        path.write_bytes(data)
        with pytest.raises(CaptureError) as err:
            READER.read(path, config(root))
        assert str(path) in str(err.value), name


def test_smplx_separate_keys_equal_the_poses_vector(models, tmp_path):
    root, _ = models
    arrays = capture("smplx", pose_scale=0.3, seed=4)
    poses = arrays.pop("poses")
    full = READER.read(write_capture(tmp_path / "a.npz", poses=poses, **arrays), config(root)).segments[0]
    split = dict(
        root_orient=poses[:, :3],
        pose_body=poses[:, 3:66],
        pose_jaw=poses[:, 66:69],
        pose_eye=poses[:, 69:75],
        pose_hand=poses[:, 75:],
        surface_model_type="smplx",
    )
    arrays["mocap_frame_rate"] = arrays.pop("mocap_framerate")
    sep = READER.read(write_capture(tmp_path / "b.npz", **split, **arrays), config(root)).segments[0]
    np.testing.assert_allclose(sep.joint_pos_world_m, full.joint_pos_world_m, atol=1e-12)
    np.testing.assert_allclose(sep.joint_quat_world_wxyz, full.joint_quat_world_wxyz, atol=1e-12)
