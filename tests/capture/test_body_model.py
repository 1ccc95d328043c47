"""Body-model files are read by us, pickle-free, never handed to smplx's allow_pickle loader: a model with an
object member is refused without running it; a pickled SMPL model with a sparse regressor loads through the child."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.capture.pickle_payloads import _Touch, json_lines, run_cli
from tests.synthetic_smpl import write_model
from wbdata.capture.body_model import BodyModelError, load_body_model


def _smplx_model_with_object_member(directory: Path, key: str, marker: Path) -> Path:
    model = write_model(directory, "smplx", "neutral")
    with np.load(model.path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays[key] = np.array([_Touch(marker)], dtype=object)
    np.savez(model.path, **arrays)
    return model.path


def test_the_test_payload_runs_code_under_allow_pickle(tmp_path):
    """Loading the malicious model the way smplx does (np.load allow_pickle=True) does run the payload."""
    marker = tmp_path / "pwned"
    path = _smplx_model_with_object_member(tmp_path / "models", "extra", marker)
    with np.load(path, allow_pickle=True) as npz:
        npz["extra"]
    assert marker.exists()


def test_smplx_model_with_an_object_member_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "pwned"
    _smplx_model_with_object_member(tmp_path / "models", "extra", marker)
    with pytest.raises(BodyModelError) as err:
        load_body_model(tmp_path / "models", "smplx", "neutral", 10)
    message = str(err.value)
    assert "SMPLX_NEUTRAL.npz: member 'extra' has dtype object" in message and "\n" not in message
    assert not marker.exists()


def test_official_smplx_dictionaries_are_skipped_unread_and_the_model_loads(tmp_path):
    marker = tmp_path / "pwned"
    _smplx_model_with_object_member(tmp_path / "models", "joint2num", marker)
    model = load_body_model(tmp_path / "models", "smplx", "neutral", 10)
    assert model.family.name == "smplx" and model.j_regressor.shape[0] == 55
    assert not marker.exists()


def test_ingest_of_an_smplx_capture_with_a_malicious_model_is_one_line_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    _smplx_model_with_object_member(tmp_path / "models", "extra", marker)
    capture = tmp_path / "walk_smplx.npz"
    np.savez(
        capture,
        poses=np.zeros((40, 165)),
        trans=np.zeros((40, 3)),
        betas=np.zeros(16),
        gender="neutral",
        mocap_frame_rate=np.array(30.0),
    )
    result = run_cli("ingest", capture, "--ws", tmp_path / "ws", "--smpl-models", tmp_path / "models", "--json")
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    (report,) = json_lines(result.stdout)
    assert report["status"] == "rejected" and "member 'extra' has dtype object" in report["reason"]
    assert not marker.exists()


def test_smpl_pickle_model_with_sparse_regressor_loads_through_the_child(tmp_path):
    written = write_model(tmp_path, "smpl", "neutral", sparse_regressor=True)
    model = load_body_model(tmp_path, "smpl", "neutral", 10)
    np.testing.assert_allclose(model.j_regressor.numpy(), written.j_regressor)
