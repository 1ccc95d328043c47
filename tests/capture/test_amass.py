"""AmassReader and the SMPL-family body model wrapper, on synthetic model files (tests/synthetic_smpl.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.synthetic_smpl import REAL_NUM_VERTICES, SyntheticModel, write_model
from wbdata.capture.amass import AmassReader
from wbdata.capture.body_model import BodyModelError, body_joints_m, family_layout, load_body_model
from wbdata.capture.config import IngestConfig
from wbdata.errors import CaptureError, UntrustedFileError
from wbdata.rotations import axis_angle_to_matrix, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24

WIDTH = {"smpl": 72, "smplh": 156, "smplx": 165}
FAMILIES = list(WIDTH)
# SMPL-24 joint -> model joint name, written out independently of schemas/capture/smpl_families.yaml.
HAND_NAMES = {
    "smpl": ("left_hand", "right_hand"),
    "smplh": ("left_middle1", "right_middle1"),
    "smplx": ("left_middle1", "right_middle1"),
}
C = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float)  # canonical axes -> SMPL rest axes (frames.yaml amass_zup)
READER = AmassReader()


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> tuple[Path, dict[tuple[str, str], SyntheticModel]]:
    root = tmp_path_factory.mktemp("smpl_models")
    written = {(fam, "neutral"): write_model(root, fam, "neutral") for fam in FAMILIES}
    written[("smplh", "male")] = write_model(root, "smplh", "male")
    written[("smplh", "female")] = write_model(root, "smplh", "female", subdir=False)  # files directly in <dir>
    return root, written


def smpl24_of(model: SyntheticModel, family: str, joints: np.ndarray) -> np.ndarray:
    """Pick the SMPL-24 joints out of (..., J, 3) model joints by name."""
    names = model.joint_names
    index = list(range(22)) + [names.index(n) for n in HAND_NAMES[family]]
    return joints[..., index, :]


def write_capture(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


def capture(family: str, num_frames: int = 40, seed: int = 0, *, pose_scale: float = 0.0, **extra) -> dict:
    rng = np.random.default_rng(seed)
    arrays = {
        "poses": rng.normal(0.0, pose_scale, (num_frames, WIDTH[family])),
        "trans": rng.normal(0.0, 0.5, (num_frames, 3)),
        "betas": np.zeros(16),
        "gender": "neutral",
        "mocap_framerate": np.array(30.0),
    }
    arrays.update(extra)
    return arrays


def config(model_dir: Path | None = None, **kw) -> IngestConfig:
    return IngestConfig.defaults().with_overrides(
        smpl_model_dir=str(model_dir) if model_dir else None, min_segment_s=0.0, **kw
    )


# ---- body model joints --------------------------------------------------------------------------------------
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


# ---- file fields --------------------------------------------------------------------------------------------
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


def test_object_array_refused_without_trust_flag_and_read_with_it(models, tmp_path):
    root, _ = models
    path = write_capture(tmp_path / "a.npz", **capture("smplh", gender=np.array(["male"], dtype=object)))
    with pytest.raises(UntrustedFileError) as err:
        READER.read(path, config(root))
    assert "--trust-pickle" in str(err.value) and err.value.field == "gender" and str(path) in str(err.value)
    motion = READER.read(path, config(root, trust_pickle=True)).segments[0]
    assert motion.source["gender"] == "male"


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


# ---- joints without model files -----------------------------------------------------------------------------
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


# ---- validation ---------------------------------------------------------------------------------------------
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


def test_sniff(tmp_path):
    amass = write_capture(tmp_path / "a.npz", **capture("smpl"))
    separate = write_capture(
        tmp_path / "b.npz", root_orient=np.zeros((2, 3)), pose_body=np.zeros((2, 63)), trans=np.zeros((2, 3))
    )
    beyond_mimic = write_capture(tmp_path / "c.npz", joint_pos=np.zeros((2, 29)), fps=np.array(50.0))
    text = tmp_path / "d.npz"
    text.write_text("poses.npy trans.npy")
    truncated = tmp_path / "e.npz"
    truncated.write_bytes(amass.read_bytes()[:100])
    sniff = lambda p: READER.sniff(p, p.read_bytes()[:4096])  # noqa: E731
    assert sniff(amass) and sniff(separate)
    assert not sniff(beyond_mimic) and not sniff(text) and not sniff(truncated)


# ---- layouts, orientation, resampling ----------------------------------------------------------------------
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


def test_standing_amass_subject_faces_minus_y_with_left_on_plus_x(models, tmp_path):
    root, _ = models
    arrays = capture("smplh")
    arrays["poses"][:, :3] = [np.pi / 2, 0.0, 0.0]  # Rx(+90 deg): SMPL Y-up -> Z-up, the subject faces -y
    motion = READER.read(write_capture(tmp_path / "a.npz", **arrays), config(root)).segments[0]
    rz = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)  # Rz(-90 deg): canonical x (forward) = world -y
    np.testing.assert_allclose(
        quat_wxyz_to_matrix(motion.joint_quat_world_wxyz), np.broadcast_to(rz, (40, 24, 3, 3)), atol=1e-9
    )
    skel = smpl24()
    pos = motion.joint_pos_world_m[0]
    assert pos[skel.index("Left_Hip"), 0] > pos[skel.index("Right_Hip"), 0]  # left = +x when facing -y
    assert pos[skel.index("Head"), 2] > pos[skel.index("Left_Ankle"), 2] + 1.2  # Z up


def test_target_fps_resamples_and_keeps_source_samples(models, tmp_path):
    root, _ = models
    arrays = capture("smpl", pose_scale=0.2)
    path = write_capture(tmp_path / "a.npz", **arrays)
    source = READER.read(path, config(root)).segments[0]
    result = READER.read(path, config(root, target_fps=60.0))
    motion = result.segments[0]
    assert motion.fps == 60.0 and motion.num_frames == 2 * 40 - 1
    np.testing.assert_allclose(motion.joint_pos_world_m[::2], source.joint_pos_world_m, atol=1e-9)
    assert any("resampled 30 Hz -> 60 Hz" in r for r in result.repairs)


def test_sequence_shorter_than_min_segment_is_dropped_with_a_note(models, tmp_path):
    root, _ = models
    path = write_capture(tmp_path / "a.npz", **capture("smpl", num_frames=10))
    result = READER.read(path, IngestConfig.defaults().with_overrides(smpl_model_dir=str(root), min_segment_s=1.0))
    assert result.segments == [] and "min_segment_s" in result.repairs[-1]


def test_registry_detects_amass_files(tmp_path):
    from wbdata.capture.registry import detect_format

    amass = write_capture(tmp_path / "a.npz", **capture("smplh"))
    separate = write_capture(
        tmp_path / "b.npz",
        root_orient=np.zeros((2, 3)),
        pose_body=np.zeros((2, 63)),
        trans=np.zeros((2, 3)),
        mocap_frame_rate=np.array(30.0),
    )
    assert detect_format(amass).name == "amass" and detect_format(separate).name == "amass"
