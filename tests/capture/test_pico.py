"""The PICO / XRoboToolkit recording reader (wbdata/capture/pico.py) on the bundled sample and on bad input
generated from it."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from wbdata.capture.config import IngestConfig
from wbdata.capture.pico import PicoReader
from wbdata.capture.skeleton_fk import joint_positions, rest_offsets_from_motion, rest_positions_from_offsets
from wbdata.errors import CaptureError
from wbdata.motion import HumanMotion
from wbdata.rotations import quat_wxyz_to_matrix
from wbdata.sample_data import sample_capture_path
from wbdata.skeleton import hand26, smpl24

REPO = Path(__file__).resolve().parents[2]
SK = smpl24()
HAND = hand26()
CONFIG = IngestConfig.defaults()
READER = PicoReader()


def _load_generator():
    spec = importlib.util.spec_from_file_location("make_sample_capture", REPO / "tools" / "make_sample_capture.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


GEN = _load_generator()


@pytest.fixture(scope="module")
def sample_lines() -> list[str]:
    return sample_capture_path().read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def short_lines(sample_lines) -> list[str]:
    """The header and the first 259 frames (~3.6 s: standing, walking, the inactive left hand, the dropout)."""
    return sample_lines[:260]


@pytest.fixture(scope="module")
def short_motion(tmp_path_factory, short_lines) -> HumanMotion:
    return READER.read(write(tmp_path_factory.mktemp("short") / "short.txt", short_lines), CONFIG).segments[0]


@pytest.fixture(scope="module")
def sample():
    return READER.read(sample_capture_path(), CONFIG)


@pytest.fixture(scope="module")
def motion(sample) -> HumanMotion:
    return sample.segments[0]


def write(path: Path, lines: list[str], newline_at_end: bool = True) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + ("\n" if newline_at_end else ""), encoding="utf-8")
    return path


def shift_timestamps(line: str, ns: int) -> str:
    head, sep, tail = line.rpartition('"timeStampNs":')
    digits = len(tail) - len(tail.lstrip("0123456789"))
    return f"{head}{sep}{int(tail[:digits]) + ns}{tail[digits:]}"


def edit(lines: list[str], line_no: int, fn) -> list[str]:
    """Copy of ``lines`` with 1-based line ``line_no`` parsed, changed by fn(frame) in place, and re-serialised."""
    out = list(lines)
    frame = json.loads(out[line_no - 1])
    fn(frame)
    out[line_no - 1] = json.dumps(frame, separators=(",", ":"))
    return out


def read_error(path: Path, config: IngestConfig = CONFIG) -> CaptureError:
    with pytest.raises(CaptureError) as info:
        READER.read(path, config)
    return info.value


def heading_frame(m: HumanMotion, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Subject forward and left (horizontal unit vectors) from the pelvis canonical frame at sample k."""
    rot = quat_wxyz_to_matrix(m.joint_quat_world_wxyz[k, 0])
    fwd = rot[:, 0].copy()
    fwd[2] = 0.0
    fwd /= np.linalg.norm(fwd)
    return fwd, np.array([-fwd[1], fwd[0], 0.0])


def at(m: HumanMotion, t_s: float) -> int:
    return round(t_s * m.fps)


# ---- the bundled sample -------------------------------------------------------------------------------------------
def test_sample_is_regenerated_byte_identical(tmp_path):
    out = tmp_path / "regen.txt"
    assert GEN.main(["--out", str(out)]) == 0
    assert out.read_bytes() == sample_capture_path().read_bytes()


def test_sniff(tmp_path, sample_lines):
    head = sample_capture_path().read_bytes()[:4096]
    assert READER.sniff(sample_capture_path(), head)
    # no header: the first frame line is longer than the sniffed bytes
    no_header = write(tmp_path / "no_header.txt", sample_lines[1:5])
    assert READER.sniff(no_header, no_header.read_bytes()[:4096])
    assert not READER.sniff(tmp_path / "x.txt", b"HIERARCHY\nROOT Hips\n{\n")
    assert not READER.sniff(tmp_path / "x.txt", b'{"fps": 30, "frames": []}\n')
    assert not READER.sniff(tmp_path / "x.txt", b"1.0,2.0,3.0\n")


def test_sample_reads_at_the_default_rate(sample, motion):
    assert len(sample.segments) == 1 and sample.format == "pico"
    assert motion.fps == CONFIG.default_fps_unfixed_rate == 50.0
    assert motion.duration_s == pytest.approx(GEN.DURATION_S, abs=0.03)
    np.testing.assert_allclose(motion.timestamps_s, np.arange(motion.num_frames) / 50.0)
    assert motion.frame_valid.all()
    assert motion.subject_height_m == pytest.approx(1.70, abs=0.04)
    src = motion.source
    assert src["format"] == "pico" and src["reader_version"] == 1 and src["handedness"] == "right"
    assert src["frames_read"] == len(sample_capture_path().read_text().splitlines()) - 1
    assert src["duplicates_dropped"] == GEN.NUM_DUPLICATES
    assert src["gaps"] == []  # the 0.12 s dropout is shorter than max_gap_s
    assert 65.0 < src["original_mean_rate_hz"] < 73.0
    assert any("repeated sample" in r for r in sample.repairs)


def test_target_fps_is_honoured():
    m = READER.read(sample_capture_path(), CONFIG.with_overrides(target_fps=30.0)).segments[0]
    assert m.fps == 30.0
    np.testing.assert_allclose(np.diff(m.timestamps_s), 1 / 30.0)


def test_left_and_right_are_not_swapped(motion):
    pos = motion.joint_pos_world_m
    hips = pos[:, SK.index("Left_Hip")] - pos[:, SK.index("Right_Hip")]
    for k in range(0, motion.num_frames, 10):
        _, left = heading_frame(motion, k)
        assert hips[k] @ left > 0.15, k  # hips are 0.17 m apart
        for name in ("Shoulder", "Knee", "Hand"):
            d = pos[k, SK.index(f"Left_{name}")] - pos[k, SK.index(f"Right_{name}")]
            assert d @ left > 0.0, (k, name)


def test_joint_frames_are_canonical(motion):
    """Standing at the start: every canonical frame has z up; pelvis x points where the subject then walks."""
    k = at(motion, 0.3)
    rot = quat_wxyz_to_matrix(motion.joint_quat_world_wxyz[k])
    for j in (SK.index("Pelvis"), SK.index("Spine3"), SK.index("Left_Knee"), SK.index("Right_Ankle")):
        assert rot[j][:, 2] @ [0, 0, 1] > 0.95, SK.joint_names[j]
    walk = motion.joint_pos_world_m[at(motion, 3.6), 0] - motion.joint_pos_world_m[k, 0]
    walk[2] = 0.0
    assert np.linalg.norm(walk) == pytest.approx(GEN.WALK_M, abs=0.05)
    assert rot[0][:, 0] @ (walk / np.linalg.norm(walk)) > 0.98


def test_turn_is_ninety_degrees_to_the_left(motion):
    f0, _ = heading_frame(motion, at(motion, 3.6))
    f1, _ = heading_frame(motion, at(motion, 5.0))
    turn = np.arctan2(np.cross(f0, f1)[2], f0 @ f1)
    assert turn == pytest.approx(np.pi / 2, abs=0.05)


def test_orientations_are_the_segment_frames_of_the_positions(motion):
    """Rigid FK of the joint orientations with the bone offsets they imply reproduces every joint position."""
    glob = quat_wxyz_to_matrix(motion.joint_quat_world_wxyz)
    pos = motion.joint_pos_world_m
    offsets = rest_offsets_from_motion(glob, pos, SK.parents)
    rest = rest_positions_from_offsets(offsets, SK.parents)
    err = np.linalg.norm(joint_positions(glob, SK.parents, rest, pos[:, 0] - rest[0]) - pos, axis=-1)
    assert np.median(err) < 2e-4 and np.percentile(err, 99) < 5e-4  # 4-decimal file
    assert err.max() < 5e-3  # interpolating across the 0.12 s dropout cuts a swinging hand's arc
    assert offsets[SK.index("Left_Knee")] == pytest.approx([0.0, 0.0, -GEN.THIGH_M], abs=2e-3)


def test_pelvis_above_ankles_and_feet_on_the_ground_in_stance(motion):
    pos = motion.joint_pos_world_m
    for side in ("Left", "Right"):
        assert np.all(pos[:, 0, 2] > pos[:, SK.index(f"{side}_Ankle"), 2] + 0.3)
    t = motion.timestamps_s
    for side, name in (("L", "Left_Foot"), ("R", "Right_Foot")):
        for a, b in GEN.stance_intervals()[side]:
            sel = (t > a + 0.03) & (t < b - 0.03)
            foot = pos[sel, SK.index(name)]
            assert np.all((foot[:, 2] > 0.0) & (foot[:, 2] < 0.05)), (side, a)
            assert np.linalg.norm(foot[:, :2] - foot[0, :2], axis=-1).max() < 3e-3, (side, a)  # no sliding
    assert pos[..., 2].min() > -0.01


def test_hands_active_flags_match_the_generator(motion):
    t = motion.timestamps_s
    a, b = GEN.LEFT_HAND_INACTIVE_S
    active = motion.hand_active
    assert motion.has_hands and active[:, 1].all()
    inside = (t > a + 0.03) & (t < b - 0.03)
    outside = (t < a - 0.03) | (t > b + 0.03)
    assert not active[inside, 0].any() and active[outside, 0].all()
    # nothing is invented while inactive: the last active pose is held
    held = motion.hand_joint_pos_world_m[inside, 0]
    np.testing.assert_allclose(held, np.broadcast_to(held[0], held.shape))


def test_hand_joints_sit_on_the_wrists_and_follow_the_openxr_frames(motion):
    hp, hq = motion.hand_joint_pos_world_m, motion.hand_joint_quat_world_wxyz
    k = at(motion, 1.0)
    for h, wrist in enumerate(("Left_Wrist", "Right_Wrist")):
        assert np.linalg.norm(hp[k, h, HAND.index("Wrist")] - motion.joint_pos_world_m[k, SK.index(wrist)]) < 2e-3
        rot = quat_wxyz_to_matrix(hq[k, h, HAND.index("IndexProximal")])
        bone = hp[k, h, HAND.index("IndexIntermediate")] - hp[k, h, HAND.index("IndexProximal")]
        assert -rot[:, 2] @ (bone / np.linalg.norm(bone)) > 0.99  # OpenXR: -Z along the bone toward the tip


def test_right_hand_closes_around_the_object(motion):
    tips = motion.hand_joint_pos_world_m[:, 1]
    gap = np.linalg.norm(tips[:, HAND.index("ThumbTip")] - tips[:, HAND.index("IndexTip")], axis=-1)
    assert gap[at(motion, 5.85)] > 0.08 and gap[at(motion, 6.5)] < 0.06
    assert motion.joint_pos_world_m[at(motion, 6.2), SK.index("Right_Hand"), 2] < 0.3  # picked from low


def test_devices(motion):
    assert set(motion.devices) == {"head", "left_controller", "right_controller"}
    head = motion.devices["head"]
    assert head.valid.all()
    head_joint = motion.joint_pos_world_m[:, SK.index("Head")]
    assert np.linalg.norm(head.pos_world_m - head_joint, axis=-1).max() < 0.15
    look = -quat_wxyz_to_matrix(head.quat_world_wxyz)[:, :, 2]  # the headset looks along its -Z
    face = quat_wxyz_to_matrix(motion.joint_quat_world_wxyz[:, SK.index("Head")])[:, :, 0]
    assert np.all(np.sum(look * face, axis=-1) > 0.95)
    for name in ("left_controller", "right_controller"):  # hand tracking: controllers report a zero pose
        assert not motion.devices[name].valid.any()


def test_tracked_controller_is_converted_to_the_z_up_world(tmp_path, short_lines):
    untracked = '"menuButton":false,"pose":"0,0,0,0,0,0,1"}}'
    tracked = '"menuButton":false,"pose":"0.1,1.2,-0.3,0,0,0,1"}}'
    lines = [line.replace(untracked, tracked) for line in short_lines]
    m = READER.read(write(tmp_path / "ctrl.txt", lines), CONFIG).segments[0]
    right = m.devices["right_controller"]
    assert right.valid.all()
    np.testing.assert_allclose(right.pos_world_m, np.tile([0.3, -0.1, 1.2], (m.num_frames, 1)), atol=1e-12)
    # the controller frame (source axes = OpenXR world axes) re-expressed: +X right -> -y, +Y up -> +z, +Z back -> -x
    rot = quat_wxyz_to_matrix(right.quat_world_wxyz[0])
    np.testing.assert_allclose(rot, [[0, 0, -1], [-1, 0, 0], [0, 1, 0]], atol=1e-12)


def test_humanmotion_of_the_sample_round_trips(tmp_path, motion):
    motion.save(tmp_path / "m.npz")
    back = HumanMotion.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.joint_pos_world_m, motion.joint_pos_world_m)
    assert back.source == json.loads(json.dumps(motion.source))
    assert set(back.devices) == set(motion.devices)


# ---- video, paths ----------------------------------------------------------------------------------------------------
def test_video_beside_a_unicode_path_with_spaces(tmp_path, short_lines):
    folder = tmp_path / "my captures ü" / "日本 session"
    txt = write(folder / "trackingData_20260314_101107.txt", short_lines)
    video = folder / "CameraRecord_20260314_101107.mp4"  # the Unity client's name for the video
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42 not a real video")
    m = READER.read(txt, CONFIG).segments[0]
    assert m.video is not None
    assert Path(m.video.path) == video.resolve()
    assert m.video.sha256 == hashlib.sha256(video.read_bytes()).hexdigest()
    assert m.video.offset_s == pytest.approx(GEN.HEADER_LEAD_MS / 1000.0)  # header stamps the video's first frame
    same_stem = folder / "trackingData_20260314_101107.mp4"
    same_stem.write_bytes(b"another")
    assert Path(READER.read(txt, CONFIG).segments[0].video.path) == same_stem.resolve()
    err = read_error(write(folder / "leer ä.txt", []))
    assert "leer ä.txt" in str(err) and "empty" in str(err)


def test_no_video_when_none_is_beside(motion):
    assert motion.video is None


# ---- bad input -------------------------------------------------------------------------------------------------------
def test_truncated_last_line_is_dropped_with_a_note(tmp_path, short_lines):
    lines = list(short_lines)
    lines[-1] = lines[-1][: len(lines[-1]) // 2]
    result = READER.read(write(tmp_path / "cut.txt", lines, newline_at_end=False), CONFIG)
    assert result.segments[0].source["frames_read"] == len(short_lines) - 2
    assert any(f"dropped the last line ({len(lines)})" in r and "cut off" in r for r in result.repairs)


def test_malformed_line_in_the_middle_is_an_error_naming_it(tmp_path, short_lines):
    lines = list(short_lines)
    lines[99] = lines[99][:500]
    err = read_error(write(tmp_path / "bad.txt", lines))
    assert "line 100 is not valid JSON" in str(err) and "bad.txt" in str(err)


@pytest.mark.parametrize(
    ("where", "value", "field"),
    [
        (("Body", 5), "NaN", "Body.joints[5].p"),
        (("Body", 0), "Infinity", "Body.joints[0].p"),
        (("Hand", 3), "-Infinity", "Hand.rightHand.HandJointLocations[3].p"),
    ],
)
def test_non_finite_values_name_line_and_field(tmp_path, short_lines, where, value, field):
    def poison(frame):
        part, j = where
        entry = frame["Body"]["joints"][j] if part == "Body" else frame["Hand"]["rightHand"]["HandJointLocations"][j]
        vals = entry["p"].split(",")
        vals[1] = value
        entry["p"] = ",".join(vals)

    err = read_error(write(tmp_path / "nan.txt", edit(short_lines, 50, poison)))
    assert err.field == field and "line 50" in str(err) and "non-finite" in str(err)


def test_non_numeric_value_names_line_and_field(tmp_path, short_lines):
    def poison(frame):
        frame["Body"]["joints"][7]["p"] = frame["Body"]["joints"][7]["p"].replace(",", ",x", 1)

    err = read_error(write(tmp_path / "text.txt", edit(short_lines, 20, poison)))
    assert err.field == "Body.joints[7].p" and "line 20" in str(err) and "not a number" in str(err)


@pytest.mark.parametrize(("change", "count"), [(-1, 23), (+1, 25)])
def test_missing_or_extra_joints_name_line_and_count(tmp_path, short_lines, change, count):
    def fn(frame):
        joints = frame["Body"]["joints"]
        if change < 0:
            joints.pop()
        else:
            joints.append(dict(joints[-1]))

    err = read_error(write(tmp_path / "joints.txt", edit(short_lines, 77, fn)))
    assert err.field == "Body.joints" and "line 77" in str(err) and f"has {count} joints, expected 24" in str(err)


def test_wrong_number_of_values_in_a_pose(tmp_path, short_lines):
    def fn(frame):
        frame["Body"]["joints"][2]["p"] = "0.1,0.2,0.3"

    err = read_error(write(tmp_path / "short.txt", edit(short_lines, 30, fn)))
    assert err.field == "Body.joints[2].p" and "3 values, expected 7" in str(err)


def test_all_zero_joints_are_invalid_frames_filled_by_holding(tmp_path, short_lines):
    lines = list(short_lines)

    def zero(frame):
        for joint in frame["Body"]["joints"]:
            joint["p"] = "0,0,0,0,0,0,0"

    for n in range(200, 210):
        lines = edit(lines, n, zero)
    result = READER.read(write(tmp_path / "zeros.txt", lines), CONFIG)
    m = result.segments[0]
    t_bad = [
        (int(json.loads(lines[n - 1])["timeStampNs"]) - int(json.loads(lines[1])["timeStampNs"])) * 1e-9
        for n in (200, 209)
    ]
    inside = (m.timestamps_s > t_bad[0] + 0.02) & (m.timestamps_s < t_bad[1] - 0.02)
    assert inside.sum() >= 5 and not m.frame_valid[inside].any()
    assert m.frame_valid.sum() > 0.95 * m.num_frames
    held = m.joint_pos_world_m[inside]
    np.testing.assert_allclose(held, np.broadcast_to(held[0], held.shape))
    assert any("all-zero" in r and "lines 200-209" in r and "holding" in r for r in result.repairs)


def test_frozen_body_is_invalid_but_a_short_repeat_is_not(tmp_path, short_lines):
    def freeze(first: int, last: int) -> list[str]:
        body = json.loads(short_lines[first - 1])["Body"]
        lines = list(short_lines)
        for n in range(first + 1, last + 1):
            lines = edit(lines, n, lambda f: f.update(Body=body))
        return lines

    result = READER.read(write(tmp_path / "frozen.txt", freeze(200, 230)), CONFIG)
    m = result.segments[0]
    # lines 201-230 are invalid: a sample is invalid iff it lies strictly between lines 200 and 231
    t0 = json.loads(short_lines[1])["timeStampNs"]
    t200, t231 = ((json.loads(short_lines[n - 1])["timeStampNs"] - t0) * 1e-9 for n in (200, 231))
    expect = (m.timestamps_s > t200) & (m.timestamps_s < t231)
    assert expect.sum() > 20
    np.testing.assert_array_equal(m.frame_valid, ~expect)
    assert any("frozen" in r and "lines 201-230" in r for r in result.repairs)
    short = READER.read(write(tmp_path / "short_freeze.txt", freeze(200, 204)), CONFIG).segments[0]
    assert short.frame_valid.all()  # ~56 ms of repeats is below frozen_after_s


def test_too_many_invalid_frames_rejects_the_capture(tmp_path, short_lines):
    lines = list(short_lines)
    for n in range(2, int(0.6 * len(lines))):
        lines = edit(lines, n, lambda f: f.pop("Body"))
    err = read_error(write(tmp_path / "lost.txt", lines))
    assert "max_invalid_fraction" in str(err) and "lost.txt" in str(err)


def test_non_monotonic_timestamps_are_rejected_naming_the_line(tmp_path, short_lines):
    a, b = json.loads(short_lines[119]), json.loads(short_lines[120])
    lines = edit(short_lines, 120, lambda f: f.update(timeStampNs=b["timeStampNs"]))
    lines = edit(lines, 121, lambda f: f.update(timeStampNs=a["timeStampNs"]))
    err = read_error(write(tmp_path / "back.txt", lines))
    assert err.field == "timestamp" and "line 121" in str(err) and "backwards" in str(err)


def test_millimetre_positions_are_rejected(tmp_path, short_lines):
    def scale(frame):
        for joint in frame["Body"]["joints"]:
            v = joint["p"].split(",")
            joint["p"] = ",".join([f"{1000 * float(x):.1f}" for x in v[:3]] + v[3:])

    lines = list(short_lines)
    for n in range(2, len(lines) + 1):
        lines = edit(lines, n, scale)
    err = read_error(write(tmp_path / "mm.txt", lines))
    assert "positions look like millimetres" in str(err)


def test_empty_file_and_header_only(tmp_path, sample_lines):
    assert "empty file" in str(read_error(write(tmp_path / "empty.txt", [])))
    assert "no frame lines" in str(read_error(write(tmp_path / "header.txt", sample_lines[:1])))


def _negate(s: str) -> str:
    return s if s == "0" else s[1:] if s.startswith("-") else "-" + s


def _mirror_pose(p: str) -> str:
    v = p.split(",")
    for i in (2, 3, 4):  # z, qx, qy
        v[i] = _negate(v[i])
    return ",".join(v)


def test_mirrored_data_is_detected_and_pico_handedness_left_reads_it(tmp_path, short_lines, short_motion):
    def mirror(frame):
        for joint in frame["Body"]["joints"]:
            joint["p"] = _mirror_pose(joint["p"])
        for hand in frame["Hand"].values():
            for loc in hand["HandJointLocations"]:
                loc["p"] = _mirror_pose(loc["p"])
        frame["Head"]["pose"] = _mirror_pose(frame["Head"]["pose"])

    lines = [short_lines[0]]
    for line in short_lines[1:]:
        frame = json.loads(line)
        mirror(frame)
        lines.append(json.dumps(frame, separators=(",", ":")))
    path = write(tmp_path / "mirrored.txt", lines)
    err = read_error(path)
    assert "mirrored" in str(err) and "pico_handedness" in str(err) and "'left'" in str(err)
    fixed = READER.read(path, CONFIG.with_overrides(pico_handedness="left")).segments[0]
    np.testing.assert_allclose(fixed.joint_pos_world_m, short_motion.joint_pos_world_m, atol=1e-9)
    np.testing.assert_allclose(fixed.hand_joint_pos_world_m, short_motion.hand_joint_pos_world_m, atol=1e-9)
    np.testing.assert_allclose(fixed.devices["head"].pos_world_m, short_motion.devices["head"].pos_world_m, atol=1e-9)
    assert fixed.source["handedness"] == "left"


def test_motion_mode_recording_is_rejected_with_a_clear_reason(tmp_path, short_lines):
    lines = [short_lines[0]]
    for line in short_lines[1:120]:
        frame = json.loads(line)
        body = frame.pop("Body")["joints"]
        frame["Motion"] = {
            "joints": [
                {"p": body[j]["p"], "va": "0,0,0,0,0,0", "wva": "0,0,0,0,0,0", "sn": sn}
                for j, sn in ((7, "PC2310MLKC190058G"), (8, "PC2310MLKC190071G"), (0, "PC2310MLKC190102G"))
            ],
            "len": 3,
        }
        lines.append(json.dumps(frame, separators=(",", ":")))
    err = read_error(write(tmp_path / "motion.txt", lines))
    assert "Motion mode recording has no solved body; record in Body mode" in str(err)
    assert "3 raw tracker(s)" in str(err) and "PC2310MLKC190058G" in str(err)


def _shift_after(lines: list[str], first_line: int, seconds: float) -> list[str]:
    ns = round(seconds * 1e9)
    return lines[: first_line - 1] + [shift_timestamps(line, ns) for line in lines[first_line - 1 :]]


def test_long_gap_splits_the_capture_into_segments(tmp_path, short_lines, short_motion):
    path = write(tmp_path / "gap.txt", _shift_after(short_lines, 130, 0.5))
    result = READER.read(path, CONFIG)
    first, second = result.segments
    assert first.source["segment_lines"][1] == 129 and second.source["segment_lines"][0] == 130
    assert second.source["segment_start_s"] > first.source["segment_start_s"] + first.duration_s + 0.5
    assert first.duration_s + second.duration_s == pytest.approx(short_motion.duration_s, abs=0.05)
    assert second.timestamps_s[0] == 0.0 and first.subject_height_m == second.subject_height_m
    assert [m.source["segment_index"] for m in result.segments] == [0, 1]
    assert any("split at a 0.5" in r and "line 129" in r for r in result.repairs)
    err = read_error(path, CONFIG.with_overrides(gap_policy="reject"))
    assert "line 129" in str(err) and "line 130" in str(err) and "gap_policy" in str(err)


def test_short_segment_after_a_gap_is_dropped_with_a_note(tmp_path, short_lines):
    result = READER.read(write(tmp_path / "tail.txt", _shift_after(short_lines, len(short_lines) - 40, 0.5)), CONFIG)
    assert len(result.segments) == 1
    assert any("shorter than min_segment_s" in r for r in result.repairs)


def test_an_empty_body_list_is_a_tracking_loss_not_an_error(tmp_path, short_lines):
    lines = edit(short_lines, 2, lambda f: f["Body"].update(joints=[]))
    result = READER.read(write(tmp_path / "calib.txt", lines), CONFIG)
    assert not result.segments[0].frame_valid[0]
    assert any("line 2" in r and "tracking losses" in r for r in result.repairs)


def test_non_unit_quaternion_names_line_and_field(tmp_path, short_lines):
    def fn(frame):
        v = frame["Body"]["joints"][3]["p"].split(",")
        v[6] = "3.0"
        frame["Body"]["joints"][3]["p"] = ",".join(v)

    err = read_error(write(tmp_path / "qnorm.txt", edit(short_lines, 6, fn)))
    assert err.field == "Body.joints[3].p" and "line 6" in str(err) and "quaternion norm" in str(err)


def test_format_contract_errors_name_the_key(monkeypatch):
    import wbdata.capture.pico as pico
    from wbdata.errors import SchemaError
    from wbdata.schema import load_schema

    data = load_schema("capture/pico.yaml", "wbdata.pico_format")
    del data["units"]["metres"]
    monkeypatch.setattr(pico, "load_schema", lambda *args, **kwargs: data)
    pico.pico_format.cache_clear()
    try:
        with pytest.raises(SchemaError, match="units.metres"):
            pico.pico_format()
    finally:
        pico.pico_format.cache_clear()
