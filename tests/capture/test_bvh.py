"""Tests of wbdata/capture/bvh.py: parser, FK, skeleton maps, the real CMU clip, bad input."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.shared_data import CMU_BVH_PARTS, cmu_bvh, shared_dir
from wbdata.capture.bvh import (
    BvhReader,
    _axes_matrix,
    bvh_skeleton,
    bvh_skeletons,
    forward_kinematics,
    fps_from_frame_time,
    local_transforms,
    parse_bvh,
)
from wbdata.capture.config import IngestConfig
from wbdata.capture.frames import frame_convention
from wbdata.errors import CaptureError, SchemaError
from wbdata.rotations import quat_wxyz_to_matrix
from wbdata.skeleton import smpl24

CMU_PATH = shared_dir().joinpath(*CMU_BVH_PARTS)
CMU_UNIT_M = 0.056444
# Synthetic clips are shorter than the default min_segment_s, and some turn 90 deg between two frames on purpose
# (known-answer FK), which the teleport check (wbdata/capture/discontinuity.py, tested there) would flag.
SHORT = IngestConfig(min_segment_s=0.0, max_joint_speed_m_s=1e9)
J = {name: i for i, name in enumerate(smpl24().joint_names)}


# ---- fixtures ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cmu_text() -> str:
    return cmu_bvh().read_text()


@pytest.fixture(scope="module")
def cmu_motion(cmu_text):
    result = BvhReader().read(CMU_PATH, IngestConfig.defaults())
    assert len(result.segments) == 1
    return result.segments[0]


def split_cmu(text: str) -> tuple[str, list[str]]:
    """(HIERARCHY text up to and including the MOTION line, frame lines)."""
    head, motion = text.split("MOTION\n", 1)
    lines = motion.split("\n")
    return head + "MOTION\n", [line for line in lines[2:] if line.strip()]


def bvh_text(hierarchy: str, frames: list[str], frame_time: str = ".0083333", declared: int | None = None) -> str:
    count = len(frames) if declared is None else declared
    return f"{hierarchy}Frames: {count}\nFrame Time: {frame_time}\n" + "\n".join(frames) + "\n"


def cmu_subset(text: str, num_frames: int = 20) -> str:
    hierarchy, frames = split_cmu(text)
    return bvh_text(hierarchy, frames[:num_frames])


def write(tmp_path: Path, text: str, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def read_error(path: Path, config: IngestConfig = SHORT) -> CaptureError:
    with pytest.raises(CaptureError) as info:
        BvhReader().read(path, config)
    assert str(path) in str(info.value)
    return info.value


def angle_deg(r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) between (..., 3, 3) rotations."""
    rel = np.swapaxes(r_a, -1, -2) @ r_b
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.rad2deg(np.arccos(cos))


# ---- sniff, frame time, schemas -----------------------------------------------------------------------------
def test_sniff_accepts_hierarchy_after_bom_and_whitespace():
    reader = BvhReader()
    assert reader.name == "bvh" and reader.version == 1 and reader.suffixes == (".bvh",)
    assert reader.sniff(Path("a.bvh"), b"HIERARCHY\nROOT Hips\n")
    assert reader.sniff(Path("a.bvh"), b"\xef\xbb\xbf  \r\nHIERARCHY\r\n")
    assert not reader.sniff(Path("a.bvh"), b"ROOT Hips\n{")
    assert not reader.sniff(Path("a.txt"), b'{"Body": []}')
    assert not reader.sniff(Path("a.bvh"), b"")


def test_fps_from_frame_time_snaps_to_the_printed_precision_only():
    assert fps_from_frame_time(".0083333") == 120.0
    assert fps_from_frame_time("0.033333") == 30.0
    assert fps_from_frame_time("0.04") == 25.0
    # 59.94 Hz video rate: 1/60 is 1.7e-5 away, far outside the printed precision -> not snapped.
    assert fps_from_frame_time("0.0166833") == pytest.approx(59.94, abs=1e-3)
    assert fps_from_frame_time("1e-2") == pytest.approx(100.0)


def test_skeleton_schemas_map_all_24_joints_with_proper_rest_rotations():
    names = {s.name for s in bvh_skeletons()}
    assert {"cmu_cgspeed", "lafan1"} <= names
    cmu, lafan = bvh_skeleton("cmu_cgspeed"), bvh_skeleton("lafan1")
    assert cmu.unit_scale_m == CMU_UNIT_M and lafan.unit_scale_m == 0.01
    assert cmu.convention.name == "yup_face_z" and cmu.rest == "world_aligned" and lafan.rest == "per_joint"
    for skeleton in (cmu, lafan):
        assert len(skeleton.smpl24_joints) == 24
        for joint in skeleton.smpl24_joints:
            c = skeleton.canonical_to_rest(joint)
            np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(c) == pytest.approx(1.0)
    # LAFAN1 Hips: canonical forward/left/up are local +Y/+Z/+X, i.e. the quaternion (0.5, 0.5, 0.5, 0.5).
    np.testing.assert_allclose(lafan.canonical_to_rest("Hips"), [[0, 0, 1], [1, 0, 0], [0, 1, 0]])


def test_joint_axes_errors_name_the_key():
    with pytest.raises(SchemaError, match=r"joint_axes\.Hips\.up"):
        _axes_matrix({"forward": "+Y", "left": "+Z", "up": "X"}, "joint_axes.Hips", Path("s.yaml"))
    with pytest.raises(SchemaError, match="right-handed"):
        _axes_matrix({"forward": "+Y", "left": "+Z", "up": "-X"}, "joint_axes.Hips", Path("s.yaml"))
    with pytest.raises(SchemaError, match="forward, left, up"):
        _axes_matrix({"forward": "+Y", "left": "+Z"}, "joint_axes.Hips", Path("s.yaml"))


# ---- parser and FK on synthetic hierarchies with hand-computed answers ------------------------------------------
CHAIN = """HIERARCHY
ROOT Root
{
  OFFSET 5 5 5
  CHANNELS 6 Zposition Xposition Yposition Xrotation Yrotation Zrotation
  JOINT A
  {
    OFFSET 1 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT B
    {
      OFFSET 0 2 0
      CHANNELS 3 Yrotation Xrotation Zrotation
      End Site
      {
        OFFSET 0 0 3
      }
    }
  }
}
MOTION
Frames: 4
Frame Time: 0.1
3 1 2  0 0 0   0 0 0    0 0 0
3 1 2  0 0 90  0 90 0   0 0 0
3 1 2  0 0 0   90 0 90  0 0 0
3 1 2  0 0 0   0 0 0    90 90 0
"""


def test_chain_fk_matches_hand_computed_positions():
    clip = parse_bvh(CHAIN, "chain.bvh")
    assert clip.joint_names == ("Root", "A", "B", "B/End Site")
    assert clip.num_frames == 4 and clip.fps == 10.0
    pos, _ = forward_kinematics(clip)
    expected = np.array(
        [
            # rest: position channels replace the root OFFSET (Z=3, X=1, Y=2 -> (1, 2, 3)).
            [[1, 2, 3], [2, 2, 3], [2, 4, 3], [2, 4, 6]],
            # root Rz(90): A -> root + (0,1,0); A Ry(90): B -> A + Rz Ry (0,2,0) = A + (-2,0,0); end -> B + (0,3,0).
            [[1, 2, 3], [1, 3, 3], [-1, 3, 3], [-1, 6, 3]],
            # A "Zrotation Yrotation Xrotation" = (90, 0, 90): R = Rz(90) Rx(90); B = A + (0,0,2), end = B + (3,0,0).
            [[1, 2, 3], [2, 2, 3], [2, 2, 5], [5, 2, 5]],
            # B "Yrotation Xrotation Zrotation" = (90, 90, 0): R = Ry(90) Rx(90); end = B + (0,-3,0).
            [[1, 2, 3], [2, 2, 3], [2, 4, 3], [2, 1, 3]],
        ],
        dtype=float,
    )
    np.testing.assert_allclose(pos, expected, atol=1e-12)


def test_channel_rotation_is_the_intrinsic_product_in_file_order():
    rng = np.random.default_rng(0)
    angles = rng.uniform(-180, 180, size=(6, 9))
    frames = [" ".join(f"{v:.6f}" for v in np.concatenate([[3, 1, 2], row])) for row in angles]
    clip = parse_bvh(bvh_text(CHAIN.split("MOTION")[0] + "MOTION\n", frames, "0.1"), "chain.bvh")
    rot, _ = local_transforms(clip)
    for joint, cols, order in ((0, slice(0, 3), "XYZ"), (1, slice(3, 6), "ZYX"), (2, slice(6, 9), "YXZ")):
        want = Rotation.from_euler(order, np.round(angles[:, cols], 6), degrees=True).as_matrix()
        np.testing.assert_allclose(rot[:, joint], want, atol=1e-9)


def test_parse_tolerates_crlf_tabs_and_lowercase_channel_names(tmp_path):
    text = CHAIN.replace("Zposition Xposition", "zPosition XPOSITION").replace("\n", "\r\n").replace("  ", "\t")
    clip = parse_bvh(text, "chain.bvh")
    np.testing.assert_allclose(forward_kinematics(clip)[0][0, 3], [2, 4, 6])


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("Zrotation Yrotation Xrotation", "Zrotation Yrotation Wrotation", "'Wrotation' is not a channel name"),
        ("OFFSET 1 0 0", "OFFSET 1 0", "'CHANNELS' is not a number"),
        ("JOINT B", "JOINT A", "duplicate joint name 'A'"),
        ("CHANNELS 3 Yrotation", "CHANNELS three Yrotation", "'three' is not a count"),
        ("Frames: 4", "Frames: four", "'Frames: four' is not a frame count"),
        ("Frame Time: 0.1", "Frame Time: -0.1", "'Frame Time: -0.1' is not a positive number"),
        ("Frame Time: 0.1", "Frame Rate: 10", "expected 'Frame Time: <value>'"),
        ("}\nMOTION", "}\nROOT Other\n{\n}\nMOTION", "more than one ROOT"),
    ],
)
def test_hierarchy_and_header_errors_name_the_problem(old, new, message):
    assert old in CHAIN
    with pytest.raises(CaptureError, match=re.escape(message)) as info:
        parse_bvh(CHAIN.replace(old, new, 1), "chain.bvh")
    assert str(info.value).startswith("chain.bvh")


def test_every_truncation_is_a_capture_error_or_a_valid_parse():
    """No prefix of a valid file escapes as IndexError / ValueError / KeyError."""
    for cut in range(len(CHAIN)):
        try:
            clip = parse_bvh(CHAIN[:cut], "chain.bvh")
        except CaptureError:
            continue
        assert clip.motion.shape == (4, 12)  # only the whole data block (maybe minus its last newline) parses


# ---- the real CMU clip ------------------------------------------------------------------------------------------
def test_cmu_clip_frames_rate_and_source(cmu_motion):
    m = cmu_motion
    assert m.num_frames == 2752
    assert m.fps == 120.0
    np.testing.assert_allclose(m.timestamps_s, np.arange(2752) / 120.0)
    assert m.duration_s == pytest.approx(2751 / 120.0)
    assert not m.frame_valid[0] and m.frame_valid[1:].all()  # frame 0 is the cgspeed rest pose (a teleport)
    assert np.isfinite(m.joint_pos_world_m).all() and np.isfinite(m.joint_quat_world_wxyz).all()
    src = m.source
    assert src["format"] == "bvh" and src["skeleton"] == "cmu_cgspeed"
    assert src["unit_scale_m"] == CMU_UNIT_M and src["frames"] == 2752 and src["fps"] == 120.0
    assert src["path"] == str(CMU_PATH.resolve()) and len(src["sha256"]) == 64


def test_cmu_clip_is_in_metres_with_plausible_height(cmu_motion):
    pos = cmu_motion.joint_pos_world_m
    assert 1.5 <= cmu_motion.subject_height_m <= 1.9
    thigh = np.linalg.norm(pos[:, J["Left_Knee"]] - pos[:, J["Left_Hip"]], axis=-1)
    shin = np.linalg.norm(pos[:, J["Right_Ankle"]] - pos[:, J["Right_Knee"]], axis=-1)
    assert np.all((0.3 < thigh) & (thigh < 0.6)) and np.all((0.3 < shin) & (shin < 0.6))
    # Hand-computed from the file: LeftLeg OFFSET (2.44811, -6.72613, 0) units.
    assert thigh[0] == pytest.approx(np.hypot(2.44811, 6.72613) * CMU_UNIT_M, rel=1e-6)


def test_cmu_clip_pelvis_above_ankles_and_upright(cmu_motion):
    pos = cmu_motion.joint_pos_world_m
    rot = quat_wxyz_to_matrix(cmu_motion.joint_quat_world_wxyz)
    ankles_z = np.maximum(pos[:, J["Left_Ankle"], 2], pos[:, J["Right_Ankle"], 2])
    assert np.all(pos[:, J["Pelvis"], 2] > ankles_z + 0.3)
    # Canonical pelvis frame: its z axis is the subject's up, near world up while walking.
    pelvis_up_z = rot[:, J["Pelvis"], 2, 2]
    assert np.mean(pelvis_up_z > np.cos(np.deg2rad(30))) > 0.95
    assert np.median(pelvis_up_z) > 0.98


def test_cmu_clip_left_is_left_and_forward_is_forward(cmu_motion):
    pos = cmu_motion.joint_pos_world_m
    rot = quat_wxyz_to_matrix(cmu_motion.joint_quat_world_wxyz)
    pelvis_fwd, pelvis_left = rot[:, J["Pelvis"], :, 0], rot[:, J["Pelvis"], :, 1]
    hips = pos[:, J["Left_Hip"]] - pos[:, J["Right_Hip"]]
    assert np.mean(np.einsum("ti,ti->t", hips, pelvis_left) > 0) > 0.99
    # left x up = forward: the hip line and world up give the pelvis forward axis.
    fwd_from_hips = np.cross(hips, [0.0, 0.0, 1.0])
    assert np.mean(np.einsum("ti,ti->t", fwd_from_hips, pelvis_fwd) > 0) > 0.99
    # Toes point forward, and while moving the subject mostly travels forward.
    toes = pos[:, J["Left_Foot"]] - pos[:, J["Left_Ankle"]]
    assert np.mean(np.einsum("ti,ti->t", toes, pelvis_fwd) > 0) > 0.95
    vel = np.gradient(pos[:, J["Pelvis"]], axis=0) * cmu_motion.fps
    moving = np.linalg.norm(vel[:, :2], axis=-1) > 0.3
    assert moving.sum() > 100
    assert np.mean(np.einsum("ti,ti->t", vel[moving], pelvis_fwd[moving]) > 0) > 0.8


def test_cmu_target_fps_resamples_duration_and_samples(cmu_motion):
    result = BvhReader().read(CMU_PATH, IngestConfig(target_fps=50.0))
    m = result.segments[0]
    assert m.fps == 50.0
    assert m.num_frames == int(np.floor(2751 / 120 * 50)) + 1 == 1147
    np.testing.assert_allclose(m.timestamps_s, np.arange(1147) / 50.0)
    assert abs(m.duration_s - cmu_motion.duration_s) < 1 / 50
    assert any("resampled" in r for r in result.repairs)
    # Output frames on a source sample (50 fps frame 5 = t 0.1 s = 120 fps frame 12) equal it exactly.
    for k_new, k_src in ((0, 0), (5, 12), (1145, 2748)):
        np.testing.assert_allclose(m.joint_pos_world_m[k_new], cmu_motion.joint_pos_world_m[k_src], atol=1e-9)
        dots = np.abs(np.sum(m.joint_quat_world_wxyz[k_new] * cmu_motion.joint_quat_world_wxyz[k_src], axis=-1))
        np.testing.assert_allclose(dots, 1.0, atol=1e-9)


def test_cmu_hierarchy_with_known_pose_gives_hand_computed_world_pose(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    values = np.zeros((3, 96))
    values[:, 0:3] = [10.0, 20.0, 30.0]  # root position channels (BVH world, units)
    values[1:, 4] = 90.0  # Hips "Zrotation Yrotation Xrotation": Yrotation 90 = turn left about up
    path = write(tmp_path, bvh_text(hierarchy, [" ".join(f"{v:g}" for v in row) for row in values]))
    m = BvhReader().read(path, SHORT).segments[0]
    s = CMU_UNIT_M
    root = s * np.array([30.0, 10.0, 20.0])  # M maps BVH (x, y, z) to wbdata (z, x, y)
    np.testing.assert_allclose(m.joint_pos_world_m[:, J["Pelvis"]], np.tile(root, (3, 1)), atol=1e-12)
    # Left_Hip = LeftUpLeg: OFFSET (1.36306, -1.79463, 0.83929) (LHipJoint has a zero offset).
    rest = root + s * np.array([0.83929, 1.36306, -1.79463])
    turned = root + s * np.array([-1.36306, 0.83929, -1.79463])  # Ry(90) (x, y, z) = (z, y, -x), then M
    np.testing.assert_allclose(m.joint_pos_world_m[0, J["Left_Hip"]], rest, atol=1e-12)
    np.testing.assert_allclose(m.joint_pos_world_m[1, J["Left_Hip"]], turned, atol=1e-12)
    # All channels zero: every canonical frame is identity (facing +x); turned 90 deg left: Rz(+90) everywhere.
    rot = quat_wxyz_to_matrix(m.joint_quat_world_wxyz)
    np.testing.assert_allclose(rot[0], np.tile(np.eye(3), (24, 1, 1)), atol=1e-12)
    rz90 = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    np.testing.assert_allclose(rot[1], np.tile(rz90, (24, 1, 1)), atol=1e-12)


# ---- LAFAN1 (no real clip in the repo: a synthetic T-pose on the LAFAN1 joint names) -----------------------------
LAFAN_BONES = {  # joint: (parent, offset in the parent's frame, cm); bones along +X as in LAFAN1
    "Hips": (None, (0, 0, 0)),
    "LeftUpLeg": ("Hips", (0, 2, 10)),
    "LeftLeg": ("LeftUpLeg", (43, 0, 0)),
    "LeftFoot": ("LeftLeg", (42, 0, 0)),
    "LeftToe": ("LeftFoot", (17, 0, 0)),
    "RightUpLeg": ("Hips", (0, 2, -10)),
    "RightLeg": ("RightUpLeg", (43, 0, 0)),
    "RightFoot": ("RightLeg", (42, 0, 0)),
    "RightToe": ("RightFoot", (17, 0, 0)),
    "Spine": ("Hips", (7, -3, 0)),
    "Spine1": ("Spine", (12, 0, 0)),
    "Spine2": ("Spine1", (12, 0, 0)),
    "Neck": ("Spine2", (26, 0, 0)),
    "Head": ("Neck", (12, 0, 0)),
    "LeftShoulder": ("Spine2", (20, -1, 6)),
    "LeftArm": ("LeftShoulder", (11, 0, 0)),
    "LeftForeArm": ("LeftArm", (33, 0, 0)),
    "LeftHand": ("LeftForeArm", (25, 0, 0)),
    "RightShoulder": ("Spine2", (20, -1, -6)),
    "RightArm": ("RightShoulder", (11, 0, 0)),
    "RightForeArm": ("RightArm", (33, 0, 0)),
    "RightHand": ("RightForeArm", (25, 0, 0)),
}


def lafan_tpose_text(num_frames: int = 3) -> str:
    """LAFAN1-named BVH whose every joint is posed so that the schema's joint_axes describe a T-pose facing +x."""
    skel = bvh_skeleton("lafan1")
    m = frame_convention("yup_face_z").world_to_wbdata
    names = list(LAFAN_BONES)
    glob = {n: m.T @ skel.canonical_to_rest(n).T for n in names}  # M G C = I

    def block(name: str, depth: int) -> str:
        parent, offset = LAFAN_BONES[name]
        pad = "  " * depth
        kind = "ROOT" if parent is None else "JOINT"
        chans = "6 Xposition Yposition Zposition" if parent is None else "3"
        out = f"{pad}{kind} {name}\n{pad}{{\n{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}\n"
        out += f"{pad}  CHANNELS {chans} Zrotation Yrotation Xrotation\n"
        children = [c for c in names if LAFAN_BONES[c][0] == name]
        for child in children:
            out += block(child, depth + 1)
        if not children:
            out += f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 0 0\n{pad}  }}\n"
        return out + f"{pad}}}\n"

    row = [100.0, 95.0, -50.0]
    for n in names:
        parent = LAFAN_BONES[n][0]
        local = glob[n] if parent is None else glob[parent].T @ glob[n]
        with warnings.catch_warnings():  # 90 deg middle angles: scipy warns, the angles still reproduce `local`
            warnings.simplefilter("ignore", UserWarning)
            row += list(Rotation.from_matrix(local).as_euler("ZYX", degrees=True))
    line = " ".join(f"{v:.9f}" for v in row)
    return bvh_text("HIERARCHY\n" + block("Hips", 0) + "MOTION\n", [line] * num_frames, "0.033333")


def test_lafan1_tpose_reads_upright_facing_forward(tmp_path):
    path = write(tmp_path, lafan_tpose_text(), "walk1_subject1.bvh")
    m = BvhReader().read(path, SHORT).segments[0]
    assert m.source["skeleton"] == "lafan1" and m.fps == 30.0 and m.source["unit_scale_m"] == 0.01
    pos = m.joint_pos_world_m[0]
    rel = pos - pos[J["Pelvis"]]
    # Bones along +X with the schema's axes: legs hang down, spine goes up, arms stretch sideways, toes forward.
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        np.testing.assert_allclose(rel[J[f"{side}_Knee"]] - rel[J[f"{side}_Hip"]], [0, 0, -0.43], atol=1e-9)
        np.testing.assert_allclose(rel[J[f"{side}_Foot"]] - rel[J[f"{side}_Ankle"]], [0.17, 0, 0], atol=1e-9)
        np.testing.assert_allclose(rel[J[f"{side}_Elbow"]] - rel[J[f"{side}_Shoulder"]], [0, sign * 0.33, 0], atol=1e-9)
        np.testing.assert_allclose(rel[J[f"{side}_Hip"]], [0.02, sign * 0.10, 0], atol=1e-9)
        # LAFAN1 has nothing past the wrist: the hand End Site sits on the wrist.
        np.testing.assert_allclose(pos[J[f"{side}_Hand"]], pos[J[f"{side}_Wrist"]], atol=1e-12)
    np.testing.assert_allclose(rel[J["Head"]], [-0.03, 0, 0.69], atol=1e-9)
    rot = quat_wxyz_to_matrix(m.joint_quat_world_wxyz[0])
    assert np.max(angle_deg(rot, np.eye(3))) < 1e-5


# GMR (github.com/YanjieZe/GMR, general_motion_retargeting/ik_configs/bvh_lafan1_to_g1.json): the rotation (wxyz)
# GMR appends to each LAFAN1 joint's global rotation to get the G1 link's, and the canonical pose of that G1 link
# in the G1 zero configuration (legs straight, upper arms hanging, forearms pointing forward; G1 URDF).
_DOWN_L, _DOWN_R = Rotation.from_euler("x", -90, degrees=True), Rotation.from_euler("x", 90, degrees=True)
_FWD = Rotation.from_euler("y", -90, degrees=True)
GMR_LAFAN1_TO_G1 = {
    "Hips": ((0.5, 0.5, 0.5, 0.5), Rotation.identity()),
    "Spine2": ((0.5, 0.5, 0.5, 0.5), Rotation.identity()),
    "LeftUpLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "RightUpLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "LeftLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "RightLeg": ((-0.5, 0.5, 0.5, -0.5), Rotation.identity()),
    "LeftToe": ((-0.70710678, 0.70710678, 0, 0), Rotation.identity()),
    "RightToe": ((-0.70710678, 0.70710678, 0, 0), Rotation.identity()),
    "LeftArm": ((0.5, 0.5, -0.5, -0.5), _DOWN_L),
    "RightArm": ((0.5, 0.5, -0.5, -0.5), _DOWN_R),
    "LeftForeArm": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_L),
    "RightForeArm": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_R),
    "LeftHand": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_L),
    "RightHand": ((0.70710678, 0.70710678, 0, 0), _FWD * _DOWN_R),
}


@pytest.mark.parametrize("joint", sorted(GMR_LAFAN1_TO_G1))
def test_lafan1_joint_axes_agree_with_gmr_g1_offsets(joint):
    """Independent check of the schema's per-joint frames (roll included), from another project's numbers.

    GMR: R_link = M G_j Q_j. Ours: M G_j C_j = canonical pose A of that body part. So Q_j = C_j A^T.
    """
    quat, pose = GMR_LAFAN1_TO_G1[joint]
    ours = bvh_skeleton("lafan1").canonical_to_rest(joint) @ pose.as_matrix().T
    gmr = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    assert angle_deg(ours, gmr) < 1e-6


def test_lafan1_names_missing_an_end_site_is_reported(tmp_path):
    text = lafan_tpose_text()
    # Give LeftHand a child instead of its End Site: LAFAN1's Left_Hand maps to "LeftHand/End Site".
    text = re.sub(
        r"(JOINT LeftHand\n\s*\{\n\s*OFFSET 25 0 0\n\s*CHANNELS 3 Zrotation Yrotation Xrotation\n)"
        r"\s*End Site\n\s*\{\n\s*OFFSET 0 0 0\n\s*\}\n",
        r"\1JOINT LeftFinger\n{\nOFFSET 5 0 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 1 0 0\n}\n}\n",
        text,
    )
    assert "LeftFinger" in text
    err = read_error(write(tmp_path, text))
    assert "lafan1" in str(err) and "LeftHand/End Site" in str(err)


# ---- bad input -----------------------------------------------------------------------------------------------------
def test_missing_channel_values_name_the_frame_and_line(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    frames = frames[:20]
    frames[5] = frames[5].rsplit(" ", 1)[0]
    path = write(tmp_path, bvh_text(hierarchy, frames))
    err = read_error(path)
    assert err.frame == 5
    assert "frame 5" in str(err) and "95 values" in str(err) and "declare 96" in str(err)
    assert f"line {hierarchy.count(chr(10)) + 3 + 5}" in str(err)


def test_missing_channels_line_names_the_joint(tmp_path, cmu_text):
    text = cmu_subset(cmu_text)
    block = re.search(r"JOINT LeftLeg\n\s*\{\n\s*OFFSET[^\n]*\n(\s*CHANNELS[^\n]*\n)", text)
    text = text[: block.start(1)] + text[block.end(1) :]
    err = read_error(write(tmp_path, text))
    assert "LeftLeg" in str(err) and "no CHANNELS line" in str(err)


def test_truncated_motion_block_names_the_frame(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    full = bvh_text(hierarchy, frames[:20])
    start = full.index("\n" + frames[10] + "\n") + 1
    err = read_error(write(tmp_path, full[: start + len(frames[10]) // 2]))  # the file ends inside frame 10
    assert "truncated MOTION block" in str(err) and "frame 10" in str(err)
    assert err.frame == 10


def test_frames_count_mismatch(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames[:20], declared=25)))
    assert "Frames: 25" in str(err) and "only 20 frames" in str(err) and "truncated" in str(err)
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames[:20], declared=15)))
    assert "Frames: 15" in str(err) and "20 frames" in str(err)


def test_non_numeric_value_names_frame_line_and_column(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    frames = frames[:20]
    values = frames[3].split()
    values[7] = "abc"
    frames[3] = " ".join(values)
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames)))
    assert err.frame == 3
    assert "non-numeric value 'abc'" in str(err) and "frame 3" in str(err) and "column 7" in str(err)
    assert f"line {hierarchy.count(chr(10)) + 3 + 3}" in str(err)


def test_nan_frames_are_invalid_and_held_or_rejected(tmp_path, cmu_text):
    hierarchy, frames = split_cmu(cmu_text)
    frames = frames[:20]
    few = list(frames)
    for k in (4, 5):
        values = few[k].split()
        values[10] = "nan"
        few[k] = " ".join(values)
    result = BvhReader().read(write(tmp_path, bvh_text(hierarchy, few), "few.bvh"), SHORT)
    m = result.segments[0]
    np.testing.assert_array_equal(np.flatnonzero(~m.frame_valid), [4, 5])
    np.testing.assert_allclose(m.joint_pos_world_m[4], m.joint_pos_world_m[3])  # held
    assert any("NaN" in r and "frame 4" in r for r in result.repairs)
    many = [" ".join(["nan"] + f.split()[1:]) for f in frames[:15]] + frames[15:]
    err = read_error(write(tmp_path, bvh_text(hierarchy, many), "many.bvh"))
    assert "NaN" in str(err) and "15 of 20 frames" in str(err) and err.frame == 0


def test_unknown_skeleton_lists_the_supported_ones(tmp_path):
    err = read_error(write(tmp_path, CHAIN))
    text = str(err)
    assert "unknown BVH skeleton" in text and "Root, A, B" in text
    assert "cmu_cgspeed" in text and "lafan1" in text


@pytest.mark.parametrize("content", ["", "   \n\t\n"])
def test_empty_file(tmp_path, content):
    err = read_error(write(tmp_path, content))
    assert "empty file" in str(err)


def test_not_bvh_and_missing_motion_section(tmp_path):
    err = read_error(write(tmp_path, "ROOT Hips\n{\n}\n", "a.bvh"))
    assert "HIERARCHY" in str(err)
    err = read_error(write(tmp_path, CHAIN.split("MOTION")[0], "b.bvh"))
    assert "no MOTION section" in str(err)


def test_millimetre_copy_is_rejected_as_implausible_units(tmp_path, cmu_text):
    scale = CMU_UNIT_M * 1000.0  # the same clip with every length in millimetres
    hierarchy, frames = split_cmu(cmu_subset(cmu_text, 20))
    hierarchy = re.sub(
        r"OFFSET\s+(\S+)\s+(\S+)\s+(\S+)",
        lambda mt: "OFFSET " + " ".join(f"{float(v) * scale:.4f}" for v in mt.groups()),
        hierarchy,
    )
    frames = [" ".join([f"{float(v) * scale:.4f}" for v in f.split()[:3]] + f.split()[3:]) for f in frames]
    err = read_error(write(tmp_path, bvh_text(hierarchy, frames)))
    assert "units look wrong" in str(err) and "cmu_cgspeed" in str(err) and err.field == "units"


def test_path_with_spaces_and_unicode_reads(tmp_path, cmu_text):
    path = write(tmp_path, cmu_subset(cmu_text, 20), "my clips/tänzer 01.bvh")
    m = BvhReader().read(path, SHORT).segments[0]
    assert m.num_frames == 20 and m.source["path"] == str(path.resolve())


def test_short_clip_is_dropped_by_min_segment(tmp_path, cmu_text):
    result = BvhReader().read(write(tmp_path, cmu_subset(cmu_text, 20)), IngestConfig(min_segment_s=1.0))
    assert result.segments == [] and "min_segment_s" in result.repairs[-1]
