"""AMASS joint positions (wbdata/capture/amass/joints.py): the body model where the model directory has it (lookup
layouts, wrong family, pickles), the file's joints array otherwise, and an error saying what to provide."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.capture.amass_helpers import (
    READER,
    capture,
    config,
    smpl24_of,
    write_capture,
)
from tests.synthetic_smpl import write_model
from wbdata.capture.body_model import BodyModelError, load_body_model
from wbdata.errors import CaptureError


def test_model_file_directly_in_the_model_dir_is_found(models, tmp_path):
    root, _ = models
    path = write_capture(tmp_path / "a.npz", **capture("smplh", gender="female"))
    motion = READER.read(path, config(root)).segments[0]
    assert Path(motion.source["body_model"]["path"]) == (root / "SMPLH_FEMALE.npz").resolve()


def test_amass_body_model_download_layout_is_found(tmp_path):
    write_model(tmp_path / "smplh" / "male", "smplh", "male", subdir=False, file_name="model.npz")
    path = write_capture(tmp_path / "a.npz", **capture("smplh", gender=b"male"))
    motion = READER.read(path, config(tmp_path)).segments[0]
    assert motion.source["body_model"]["path"].endswith("smplh/male/model.npz")


def test_no_models_and_no_joints_says_what_to_provide(tmp_path):
    path = write_capture(tmp_path / "a.npz", **capture("smplh", gender="male"))
    with pytest.raises(CaptureError) as err:
        READER.read(path, config(None))
    msg = str(err.value)
    assert "--smpl-models" in msg and "WBDATA_SMPL_MODELS" in msg and "'joints'" in msg
    assert "smplh/SMPLH_MALE" in msg


def test_model_dir_without_the_needed_file_lists_where_it_looked(tmp_path):
    write_model(tmp_path / "models", "smpl", "neutral")
    path = write_capture(tmp_path / "a.npz", **capture("smplx"))
    with pytest.raises(CaptureError) as err:
        READER.read(path, config(tmp_path / "models"))
    msg = str(err.value)
    assert "smplx/SMPLX_NEUTRAL.npz" in msg and "SMPLX_NEUTRAL.pkl" in msg and "'joints'" in msg


def test_model_of_the_wrong_family_is_rejected_naming_the_model_file(tmp_path):
    write_model(tmp_path, "smplh", "neutral", file_name="SMPLX_NEUTRAL.npz", subdir=False)
    with pytest.raises(BodyModelError, match="SMPLX_NEUTRAL.npz"):
        load_body_model(tmp_path, "smplx", "neutral", 10)


def test_smpl_pickle_needing_chumpy_gives_an_actionable_error(tmp_path):
    # Original SMPL pickles reference chumpy classes: refused (never imported), with the way out in the message.
    payload = b"cchumpy_not_installed_for_test\nCh\n)R."
    (tmp_path / "smpl").mkdir()
    (tmp_path / "smpl" / "SMPL_NEUTRAL.pkl").write_bytes(payload)
    with pytest.raises(BodyModelError, match="chumpy_not_installed_for_test.Ch.*convert the model to plain numpy"):
        load_body_model(tmp_path, "smpl", "neutral", 10)


def test_model_pickle_cannot_run_code_even_from_the_model_dir(tmp_path):
    import os
    import pickle

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {tmp_path / 'pwned'}",))

    (tmp_path / "smpl").mkdir()
    (tmp_path / "smpl" / "SMPL_NEUTRAL.pkl").write_bytes(pickle.dumps({"v_template": Evil()}))
    with pytest.raises(BodyModelError, match="refused to unpickle"):
        load_body_model(tmp_path, "smpl", "neutral", 10)
    assert not (tmp_path / "pwned").exists()


def test_joints_array_is_used_without_model_files(models, tmp_path):
    _, written = models
    rng = np.random.default_rng(5)
    joints = written[("smpl", "neutral")].rest_joints_m()[None] + rng.normal(0, 0.01, (40, 24, 3))
    path = write_capture(tmp_path / "a.npz", **capture("smpl", joints=joints))
    motion = READER.read(path, config(None)).segments[0]
    np.testing.assert_allclose(motion.joint_pos_world_m, joints)
    assert motion.source["joints_from"] == "joints_array"
    assert 1.4 < motion.subject_height_m < 2.0  # estimated from the joints


def test_model_order_joints_array_picks_the_family_hand_joints(models, tmp_path):
    _, written = models
    model = written[("smplx", "neutral")]
    rng = np.random.default_rng(6)
    joints = rng.normal(0, 0.3, (40, 127, 3))  # smplx output order: 55 model joints + extra keypoints
    joints[:, :55] = model.rest_joints_m()[None] + rng.normal(0, 0.01, (40, 55, 3))
    path = write_capture(tmp_path / "a.npz", **capture("smplx", joints=joints))
    motion = READER.read(path, config(None)).segments[0]
    np.testing.assert_allclose(motion.joint_pos_world_m, smpl24_of(model, "smplx", joints))


def test_too_few_joints_is_an_error_naming_the_field(tmp_path):
    path = write_capture(tmp_path / "a.npz", **capture("smplh", joints=np.zeros((40, 22, 3))))
    with pytest.raises(CaptureError) as err:
        READER.read(path, config(None))
    assert err.value.field == "joints" and "22 joints" in str(err.value)
