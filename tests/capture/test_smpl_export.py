"""HumanMotion -> AMASS-style SMPL sequence export, read back with AmassReader (skeleton FK, no model files)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.synthetic_smpl import write_model
from wbdata.capture.amass.reader import AmassReader
from wbdata.capture.config import IngestConfig
from wbdata.capture.frames import frame_convention
from wbdata.capture.skeleton_fk import global_rotations, joint_positions
from wbdata.capture.smpl_export import export_smpl_sequence
from wbdata.errors import MotionValidationError
from wbdata.motion import HumanMotion
from wbdata.rotations import axis_angle_to_matrix, matrix_to_quat_wxyz, quat_wxyz_to_matrix
from wbdata.skeleton import smpl24

SKEL = smpl24()
PARENTS = SKEL.parents
CONV = frame_convention("amass_zup")
FPS = 30.0
CONFIG = IngestConfig.defaults().with_overrides(min_segment_s=0.0)


def random_rest_skeleton(rng: np.random.Generator) -> np.ndarray:
    """(24, 3) rest joints, SMPL model frame: a human-like skeleton with random bone offsets (+-3 cm)."""
    from tests.synthetic_smpl import build_model_arrays

    base = build_model_arrays("smpl")["J"]
    return base + rng.normal(0.0, 0.03, base.shape) * (np.arange(24) > 0)[:, None] + [0.01, -0.2, 0.03]


def motion_from_chain(local_rot: np.ndarray, rest: np.ndarray, trans: np.ndarray, **kw) -> HumanMotion:
    glob = global_rotations(local_rot, PARENTS)
    pos = joint_positions(glob, PARENTS, rest, trans)
    quat = matrix_to_quat_wxyz(CONV.rotations(glob))
    n = len(trans)
    return HumanMotion(
        pos, quat, np.arange(n) / FPS, FPS, kw.pop("height", 1.7), kw.pop("valid", np.ones(n, bool)), **kw
    )


def random_smooth_motion(seed: int = 0, num_frames: int = 90) -> tuple[HumanMotion, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / FPS
    freq = rng.uniform(0.2, 1.5, (1, 24, 3))
    phase = rng.uniform(0.0, 2 * np.pi, (1, 24, 3))
    local = axis_angle_to_matrix(0.6 * np.sin(2 * np.pi * freq * t[:, None, None] + phase))
    turn = axis_angle_to_matrix(np.array([np.pi / 2, 0.0, 0.0]))  # SMPL Y-up -> Z-up, as AMASS root_orient
    local[:, 0] = turn @ local[:, 0]
    trans = np.stack([0.8 * t, 0.2 * np.sin(t), 0.9 + 0.03 * np.sin(3 * t)], axis=1)
    rest = random_rest_skeleton(rng)
    return motion_from_chain(local, rest, trans), rest


def rotation_error(a_wxyz: np.ndarray, b_wxyz: np.ndarray) -> float:
    return float(np.abs(quat_wxyz_to_matrix(a_wxyz) - quat_wxyz_to_matrix(b_wxyz)).max())


def test_round_trip_reproduces_positions_and_orientations(tmp_path):
    motion, rest = random_smooth_motion()
    path = export_smpl_sequence(motion, tmp_path / "seq.npz")
    result = AmassReader().read(path, CONFIG)  # no model dir: the exported skeleton is used
    back = result.segments[0]
    assert back.source["joints_from"] == "capture_skeleton" and result.repairs == []
    assert np.abs(back.joint_pos_world_m - motion.joint_pos_world_m).max() < 1e-3
    assert rotation_error(back.joint_quat_world_wxyz, motion.joint_quat_world_wxyz) < 1e-6
    assert back.fps == FPS and back.num_frames == motion.num_frames
    assert back.subject_height_m == motion.subject_height_m


def test_export_file_is_amass_style_and_pickle_free(tmp_path):
    motion, rest = random_smooth_motion(seed=1)
    path = export_smpl_sequence(motion, tmp_path / "seq.npz")
    with np.load(path, allow_pickle=False) as npz:
        data = {k: npz[k] for k in npz.files}
    assert data["poses"].shape == (90, 72) and data["trans"].shape == (90, 3)
    assert float(data["mocap_framerate"]) == FPS and str(data["gender"]) == "neutral"
    np.testing.assert_array_equal(data["betas"], np.zeros(10))
    np.testing.assert_array_equal(data["skeleton_parents"], PARENTS)
    np.testing.assert_allclose(data["joints"], motion.joint_pos_world_m)
    # AMASS convention: pelvis world position = rest pelvis + trans.
    np.testing.assert_allclose(data["skeleton_rest_joints_m"][0] + data["trans"], motion.joint_pos_world_m[:, 0])
    # The fitted rest skeleton has the source bone offsets (the rest root is placed at the origin).
    np.testing.assert_allclose(
        data["skeleton_rest_joints_m"] - data["skeleton_rest_joints_m"][0], rest - rest[0], atol=1e-9
    )
    assert all(v.dtype != object for v in data.values())


def test_non_rigid_skeleton_is_refused_and_nothing_is_written(tmp_path):
    motion, _ = random_smooth_motion(seed=2)
    pos = motion.joint_pos_world_m.copy()
    ankle, knee = SKEL.index("Left_Ankle"), SKEL.index("Left_Knee")
    stretch = 1.0 + 0.15 * np.sin(np.linspace(0, 6, motion.num_frames))[:, None]  # shin length varies +-15 %
    pos[:, ankle] = pos[:, knee] + stretch * (pos[:, ankle] - pos[:, knee])
    pos[:, SKEL.index("Left_Foot")] += pos[:, ankle] - motion.joint_pos_world_m[:, ankle]
    stretched = motion.replace(joint_pos_world_m=pos)
    with pytest.raises(MotionValidationError, match=r"not a rigid skeleton.*Left_(Ankle|Foot).*Left_Knee->Left_Ankle"):
        export_smpl_sequence(stretched, tmp_path / "seq.npz")
    assert list(tmp_path.iterdir()) == []


def test_invalid_frames_do_not_count_against_rigidity_and_round_trip(tmp_path):
    motion, _ = random_smooth_motion(seed=3)
    pos = motion.joint_pos_world_m.copy()
    pos[10:15, SKEL.index("Head")] += 0.3  # garbage while tracking was lost
    valid = np.ones(motion.num_frames, bool)
    valid[10:15] = False
    back = (
        AmassReader()
        .read(
            export_smpl_sequence(motion.replace(joint_pos_world_m=pos, frame_valid=valid), tmp_path / "s.npz"), CONFIG
        )
        .segments[0]
    )
    np.testing.assert_array_equal(back.frame_valid, valid)
    assert np.abs(back.joint_pos_world_m[valid] - pos[valid]).max() < 1e-3


def test_zero_motion_round_trip(tmp_path):
    rng = np.random.default_rng(4)
    rest = random_rest_skeleton(rng)
    local = np.broadcast_to(np.eye(3), (20, 24, 3, 3)).copy()  # SMPL zero pose: model frame = world frame
    motion = motion_from_chain(local, rest, np.zeros((20, 3)))
    path = export_smpl_sequence(motion, tmp_path / "zero.npz")
    with np.load(path) as npz:
        np.testing.assert_allclose(npz["poses"], 0.0, atol=1e-12)
        np.testing.assert_allclose(npz["trans"], np.broadcast_to(rest[0], (20, 3)), atol=1e-12)
    back = AmassReader().read(path, CONFIG).segments[0]
    np.testing.assert_allclose(back.joint_pos_world_m, motion.joint_pos_world_m, atol=1e-12)
    assert rotation_error(back.joint_quat_world_wxyz, motion.joint_quat_world_wxyz) < 1e-12


def test_t_pose_facing_world_x_exports_only_the_root_turn(tmp_path):
    rest = random_rest_skeleton(np.random.default_rng(5))
    canonical_identity = CONV.canonical_to_joint_rest.T  # G with R_canonical = G C = I
    local = np.broadcast_to(np.eye(3), (10, 24, 3, 3)).copy()
    local[:, 0] = canonical_identity
    motion = motion_from_chain(local, rest, np.zeros((10, 3)) + [1.0, 2.0, 0.9])
    np.testing.assert_allclose(np.abs(motion.joint_quat_world_wxyz[..., 0]), 1.0, atol=1e-12)
    with np.load(export_smpl_sequence(motion, tmp_path / "t.npz")) as npz:
        poses = npz["poses"]
    np.testing.assert_allclose(poses[:, 3:], 0.0, atol=1e-12)
    np.testing.assert_allclose(
        axis_angle_to_matrix(poses[:, :3]), np.broadcast_to(canonical_identity, (10, 3, 3)), atol=1e-12
    )


def test_body_model_capture_exports_and_reads_back_without_the_model(tmp_path):
    write_model(tmp_path / "models", "smplh", "male")
    rng = np.random.default_rng(6)
    poses = rng.normal(0.0, 0.3, (45, 156))
    poses[:, :3] += [np.pi / 2, 0.0, 0.0]
    np.savez(
        tmp_path / "amass.npz",
        poses=poses,
        trans=rng.normal(0, 0.2, (45, 3)),
        betas=rng.normal(0, 1, 16),
        gender="male",
        mocap_framerate=np.array(60.0),
    )
    reader = AmassReader()
    original = reader.read(
        tmp_path / "amass.npz",
        IngestConfig.defaults().with_overrides(smpl_model_dir=str(tmp_path / "models"), min_segment_s=0.0),
    ).segments[0]
    back = reader.read(export_smpl_sequence(original, tmp_path / "out.npz"), CONFIG).segments[0]
    assert np.abs(back.joint_pos_world_m - original.joint_pos_world_m).max() < 1e-6
    assert rotation_error(back.joint_quat_world_wxyz, original.joint_quat_world_wxyz) < 1e-9
