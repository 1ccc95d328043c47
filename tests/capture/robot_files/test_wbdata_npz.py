"""wbdata's own robot motion npz: detected by its metadata, read back exactly, hands kept, bad files named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.capture.robot_files.helpers import _assert_motion_equals, _config, _Evil, _known, _only_motion
from wbdata.capture.registry import detect_format, read_capture
from wbdata.errors import CaptureError
from wbdata.io import META_KEY, save_npz_atomic
from wbdata.motion import ROBOT_MOTION_FORMAT, RobotMotion
from wbdata.skeleton import g1_joint_names


def _saved(tmp_path, **hands) -> tuple:
    known = _known()
    motion = RobotMotion(known.root_pos_m, known.root_quat_wxyz, known.joint_pos_rad, fps=50.0, **hands)
    path = tmp_path / "robot.npz"
    motion.save(path)
    return path, known


def test_a_saved_robot_motion_is_detected_and_read_back_exactly(tmp_path):
    path, known = _saved(tmp_path)
    assert detect_format(path).name == "wbdata_robot"
    result = read_capture(path, _config())
    assert result.format == "wbdata_robot" and result.kind == "robot" and result.repairs == []
    _assert_motion_equals(_only_motion(result), known, 50.0)


def test_hands_are_kept(tmp_path):
    hand = np.linspace(0.0, 1.0, 60 * 2).reshape(60, 2)
    path, _ = _saved(
        tmp_path, hand_joint_pos=hand, hand_joint_names=("a", "b"), hand_joint_units=("rad", "rad"), hand_model="dex3"
    )
    motion = _only_motion(read_capture(path, _config()))
    np.testing.assert_array_equal(motion.hand_joint_pos, hand)
    assert motion.hand_model == "dex3" and motion.hand_joint_names == ("a", "b")


def test_target_fps_resamples_and_says_so(tmp_path):
    path, _ = _saved(tmp_path)
    result = read_capture(path, _config(target_fps=25.0))
    motion = _only_motion(result)
    assert motion.fps == 25.0 and motion.num_frames == 30
    assert result.repairs == ["resampled from 50 Hz to 25 Hz"]


def test_a_segment_of_ours_is_kept_whatever_min_segment_s_says(tmp_path):
    path, known = _saved(tmp_path)
    _assert_motion_equals(_only_motion(read_capture(path, _config(min_segment_s=5.0))), known, 50.0)


def test_another_wbdata_npz_is_not_taken_for_a_robot_motion(tmp_path):
    path = tmp_path / "labels.npz"
    save_npz_atomic(path, {"x": np.zeros(3)}, {"format": "wbdata.labels/1"})
    with pytest.raises(CaptureError, match="labels.npz"):
        detect_format(path)


def test_wrong_joint_order_is_refused_naming_the_file(tmp_path):
    known = _known()
    names = np.array(list(reversed(g1_joint_names())))
    arrays = {
        "root_pos": known.root_pos_m,
        "root_quat_wxyz": known.root_quat_wxyz,
        "q": known.joint_pos_rad,
        "fps": np.array(50.0),
        "frame_valid": np.ones(60, bool),
        "joint_names": names,
    }
    path = tmp_path / "reordered.npz"
    save_npz_atomic(path, arrays, {"format": ROBOT_MOTION_FORMAT})
    with pytest.raises(CaptureError, match="reordered.npz.*SDK order"):
        read_capture(path, _config())


def test_a_pickled_member_is_refused_and_never_run(tmp_path):
    known = _known()
    marker = tmp_path / "ran"
    arrays = {
        "root_pos": known.root_pos_m,
        "root_quat_wxyz": known.root_quat_wxyz,
        "q": np.array([_Evil(marker)], dtype=object),
        "fps": np.array(50.0),
        "frame_valid": np.ones(60, bool),
        "joint_names": np.array(g1_joint_names()),
    }
    arrays[META_KEY] = np.array(json.dumps({"format": ROBOT_MOTION_FORMAT}))
    path = tmp_path / "evil.npz"
    np.savez(path, **arrays)  # numpy pickles the object array: what a hostile file would hold
    with pytest.raises(CaptureError, match="evil.npz"):
        read_capture(path, _config())
    assert not marker.exists()
