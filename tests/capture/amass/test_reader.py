"""The AMASS reader (wbdata/capture/amass/reader.py): sniffing, orientation in the Z-up world, resampling,
short sequences, detection by the registry."""

from __future__ import annotations

import numpy as np

from tests.capture.amass_helpers import (
    READER,
    capture,
    config,
    write_capture,
)
from wbdata.capture.config import IngestConfig
from wbdata.rotations import quat_wxyz_to_matrix
from wbdata.skeleton import smpl24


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
