"""The SMPL-family body model wrapper (wbdata/capture/body_model.py): joints regressed and posed as smplx does them,
betas, hand joints. Model files are read by us, pickle-free, never handed to smplx's allow_pickle loader: a model
with an object member is refused without running it; a pickled SMPL model with a sparse regressor loads through the
child."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.capture.amass_helpers import FAMILIES, READER, C, capture, config, smpl24_of, write_capture
from tests.capture.pickle_payloads import _Touch, json_lines, run_cli
from tests.synthetic_smpl import REAL_NUM_VERTICES, write_model
from wbdata.capture.body_model import BodyModelError, body_joints_m, family_layout, load_body_model
from wbdata.rotations import axis_angle_to_matrix, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24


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


@pytest.mark.parametrize("family", FAMILIES)
def test_zero_pose_joints_are_regressed_rest_joints_plus_trans(models, tmp_path, family):
    root, written = models
    arrays = capture(family)
    path = write_capture(tmp_path / "a.npz", **arrays)
    result = READER.read(path, config(root))
    motion = result.segments[0]
    model = written[(family, "neutral")]
    expected = smpl24_of(model, family, model.j_regressor @ model.v_template)[None] + arrays["trans"][:, None]
    assert motion.joint_pos_world_m.shape == (40, 24, 3)
    np.testing.assert_allclose(motion.joint_pos_world_m, expected, atol=1e-6)
    assert motion.fps == 30.0
    assert motion.source["joints_from"] == "body_model" and motion.source["family"] == family
    assert motion.subject_height_m == pytest.approx(1.71, abs=1e-5)  # rest-mesh height of the synthetic model


@pytest.mark.parametrize("family", FAMILIES)
def test_rotating_one_joint_moves_only_its_descendants(models, tmp_path, family):
    root, written = models
    skel = smpl24()
    knee, ankle, foot = (skel.index(n) for n in ("Left_Knee", "Left_Ankle", "Left_Foot"))
    arrays = capture(family, num_frames=2)
    arrays["poses"][1, 3 * knee : 3 * knee + 3] = [np.pi / 2, 0.0, 0.0]
    motion = READER.read(write_capture(tmp_path / "a.npz", **arrays), config(root)).segments[0]
    pos = motion.joint_pos_world_m - arrays["trans"][:, None]
    moved = np.linalg.norm(pos[1] - pos[0], axis=-1) > 1e-9
    assert set(np.flatnonzero(moved)) == {ankle, foot}
    rest = smpl24_of(written[(family, "neutral")], family, written[(family, "neutral")].rest_joints_m())
    rx = axis_angle_to_matrix(np.array([np.pi / 2, 0.0, 0.0]))
    np.testing.assert_allclose(pos[1, ankle], rest[knee] + rx @ (rest[ankle] - rest[knee]), atol=1e-6)
    # Orientations: G = R_canonical C^T is the rotation about the knee on the knee's subtree, identity elsewhere.
    glob = quat_wxyz_to_matrix(motion.joint_quat_world_wxyz[1]) @ C.T
    for j in range(24):
        subtree = j in (knee, ankle, foot)
        np.testing.assert_allclose(glob[j], rx if subtree else np.eye(3), atol=1e-9)


def test_betas_shape_the_skeleton_and_all_16_smplh_betas_are_used(models, tmp_path):
    root, written = models
    betas = np.linspace(0.5, -0.5, 16)
    path = write_capture(tmp_path / "a.npz", **capture("smplh", betas=betas))
    motion = READER.read(path, config(root)).segments[0]
    model = written[("smplh", "neutral")]
    expected = smpl24_of(model, "smplh", model.rest_joints_m(betas))
    np.testing.assert_allclose(motion.joint_pos_world_m[0] - np.load(path)["trans"][0], expected, atol=1e-6)
    assert motion.source["body_model"]["num_betas"] == 16
    without_last = smpl24_of(model, "smplh", model.rest_joints_m(betas[:10]))
    assert np.abs(expected - without_last).max() > 1e-4  # betas 10..15 matter


def test_smplx_model_with_10_shape_components_ignores_extra_betas_and_says_so(models, tmp_path):
    root, _ = models
    path = write_capture(tmp_path / "a.npz", **capture("smplx", betas=np.ones(16)))
    result = READER.read(path, config(root))
    assert any("betas[10:16] ignored" in r for r in result.repairs)


def test_body_joints_equal_smplx_forward_on_a_full_size_model(tmp_path):
    import torch

    write_model(tmp_path, "smplx", "neutral", num_vertices=REAL_NUM_VERTICES["smplx"])
    model = load_body_model(tmp_path, "smplx", "neutral", 10)
    rng = np.random.default_rng(3)
    n = 6
    pose, betas, trans = rng.normal(0, 0.4, (n, 165)), rng.normal(0, 1, 10), rng.normal(0, 1, (n, 3))
    ours = body_joints_m(model, pose, betas, trans)
    t = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32)  # noqa: E731
    with torch.no_grad():
        out = model.module(
            betas=t(np.repeat(betas[None], n, 0)),
            global_orient=t(pose[:, :3]),
            body_pose=t(pose[:, 3:66]),
            jaw_pose=t(pose[:, 66:69]),
            leye_pose=t(pose[:, 69:72]),
            reye_pose=t(pose[:, 72:75]),
            left_hand_pose=t(pose[:, 75:120]),
            right_hand_pose=t(pose[:, 120:]),
            transl=t(trans),
            expression=torch.zeros(n, 10),
        )
    assert type(model.module).__name__ == "SMPLX"
    np.testing.assert_allclose(
        ours, out.joints.numpy()[:, [*range(22), 28, 43]], atol=2e-6
    )  # its forward runs in float32


def test_family_hand_joints_are_the_middle_finger_bases():
    from smplx.joint_names import JOINT_NAMES, SMPLH_JOINT_NAMES

    for family, names in (("smplh", SMPLH_JOINT_NAMES), ("smplx", JOINT_NAMES)):
        index = family_layout(family).smpl24_index
        assert [names[i] for i in index[22:]] == ["left_middle1", "right_middle1"]
        assert names[:22] == [n.lower() for n in smpl24().joint_names[:22]]
