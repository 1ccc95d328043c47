"""HumanMotion / RobotMotion: validation on construction and pickle-free storage."""

import numpy as np
import pytest

from wbdata.errors import MotionValidationError
from wbdata.motion import HumanMotion, PoseTrack, RobotMotion, VideoRef
from wbdata.skeleton import g1_joint_names


def _identity(shape):
    q = np.zeros(shape + (4,))
    q[..., 0] = 1.0
    return q


def _human(num_frames=4, **overrides):
    rng = np.random.default_rng(0)
    args = dict(
        joint_pos_world_m=rng.normal(size=(num_frames, 24, 3)),
        joint_quat_world_wxyz=_identity((num_frames, 24)),
        timestamps_s=np.arange(num_frames) / 30.0,
        fps=30.0,
        subject_height_m=1.7,
        frame_valid=np.ones(num_frames, bool),
    )
    args.update(overrides)
    return HumanMotion(**args)


def test_human_motion_round_trip_with_hands_devices_video(tmp_path):
    t = 5
    rng = np.random.default_rng(1)
    hand_quat = rng.normal(size=(t, 2, 26, 4))
    hand_quat /= np.linalg.norm(hand_quat, axis=-1, keepdims=True)
    motion = _human(
        t,
        hand_joint_pos_world_m=rng.normal(size=(t, 2, 26, 3)),
        hand_joint_quat_world_wxyz=hand_quat,
        hand_active=np.array([[True, False]] * t),
        devices={"head": PoseTrack(rng.normal(size=(t, 3)), _identity((t,)), np.ones(t, bool))},
        video=VideoRef("/data/x.mp4", "ab" * 32, 0.25),
        source={"format": "test"},
        instruction="pick up the box",
    )
    path = tmp_path / "dir with space" / "mötion.npz"
    motion.save(path)
    with np.load(path, allow_pickle=False) as data:  # must load without unpickling
        assert "joint_pos_world_m" in data.files
    back = HumanMotion.load(path)
    np.testing.assert_array_equal(back.joint_pos_world_m, motion.joint_pos_world_m)
    np.testing.assert_allclose(back.hand_joint_quat_world_wxyz, motion.hand_joint_quat_world_wxyz)
    np.testing.assert_array_equal(back.hand_active, motion.hand_active)
    assert back.devices["head"].pos_world_m.shape == (t, 3)
    assert back.video == motion.video
    assert back.instruction == "pick up the box" and back.source == {"format": "test"}
    assert not list(path.parent.glob(".*.tmp")), "no temporary file left behind"


@pytest.mark.parametrize(
    "override, message",
    [
        ({"joint_pos_world_m": np.zeros((4, 23, 3))}, "joint_pos_world_m: expected shape (T, 24, 3)"),
        ({"timestamps_s": np.array([0.0, 0.1, 0.1, 0.2])}, "not strictly increasing at frame 2"),
        ({"subject_height_m": 1700.0}, "wrong units"),
        ({"fps": 0.0}, "fps"),
        ({"frame_valid": np.zeros(4, bool)}, "no valid frame"),
    ],
)
def test_human_motion_rejects_bad_arrays(override, message):
    with pytest.raises(MotionValidationError, match=message.replace("(", r"\(").replace(")", r"\)")):
        _human(**override)


def test_human_motion_names_nan_frame():
    pos = np.zeros((4, 24, 3))
    pos[2, 5, 1] = np.nan
    with pytest.raises(MotionValidationError, match="joint_pos_world_m: non-finite value at frame 2"):
        _human(joint_pos_world_m=pos)


def test_human_motion_rejects_non_unit_quaternion_and_normalises_small_error():
    quat = _identity((4, 24))
    quat[1, 3] = [2.0, 0, 0, 0]
    with pytest.raises(MotionValidationError, match="quaternion norm 2.0000 at frame 1"):
        _human(joint_quat_world_wxyz=quat)
    quat[1, 3] = [1.0005, 0, 0, 0]
    motion = _human(joint_quat_world_wxyz=quat)
    assert np.isclose(np.linalg.norm(motion.joint_quat_world_wxyz[1, 3]), 1.0)


def test_human_motion_is_immutable():
    motion = _human()
    with pytest.raises(ValueError):
        motion.joint_pos_world_m[0, 0, 0] = 1.0


def test_robot_motion_round_trip_and_joint_order(tmp_path):
    t = 6
    q = np.linspace(-1, 1, t * 29).reshape(t, 29)
    motion = RobotMotion(
        np.zeros((t, 3)),
        _identity((t,)),
        q,
        fps=50.0,
        hand_joint_pos=np.zeros((t, 2)),
        hand_joint_names=("a", "b"),
        hand_joint_units=("rad", "normalized"),
        hand_model="dex3",
    )
    assert motion.joint_names == g1_joint_names()
    assert motion.joint_names[0] == "left_hip_pitch_joint" and motion.joint_names[14] == "waist_pitch_joint"
    np.testing.assert_allclose(motion.timestamps_s[-1], (t - 1) / 50.0)
    path = tmp_path / "r.npz"
    motion.save(path)
    with np.load(path, allow_pickle=False) as data:
        assert data["q"].shape == (t, 29) and data["root_quat_wxyz"].shape == (t, 4)
        assert [str(n) for n in data["joint_names"]] == list(g1_joint_names())
    back = RobotMotion.load(path)
    np.testing.assert_array_equal(back.joint_pos_rad, q)
    assert back.hand_joint_names == ("a", "b") and back.hand_model == "dex3"
    assert back.hand_joint_units == ("rad", "normalized")


def test_robot_motion_hand_joints_need_a_unit_each():
    with pytest.raises(MotionValidationError, match="hand_joint_units"):
        RobotMotion(
            np.zeros((3, 3)),
            _identity((3,)),
            np.zeros((3, 29)),
            fps=50.0,
            hand_joint_pos=np.zeros((3, 2)),
            hand_joint_names=("a", "b"),
            hand_joint_units=("rad", "deg"),
        )


def test_robot_motion_rejects_wrong_joint_count():
    with pytest.raises(MotionValidationError, match=r"joint_pos_rad: expected shape \(6, 29\)"):
        RobotMotion(np.zeros((6, 3)), _identity((6,)), np.zeros((6, 23)), fps=50.0)
