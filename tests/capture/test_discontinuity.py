"""Teleporting frames (rest pose before the take, single-frame spikes) are found; normal motion is not."""

import numpy as np

from tests.shared_data import cmu_bvh
from wbdata.capture.config import IngestConfig
from wbdata.capture.discontinuity import joint_speed_m_s, teleport_frames
from wbdata.capture.registry import read_capture


def _walk(num_frames=100, fps=100.0):
    t = np.arange(num_frames) / fps
    pos = np.zeros((num_frames, 24, 3))
    pos[..., 0] = 1.2 * t[:, None]  # 1.2 m/s
    return pos


def test_smooth_motion_has_no_teleports():
    assert not teleport_frames(_walk(), 100.0, 25.0, 0.25).any()
    np.testing.assert_allclose(joint_speed_m_s(_walk(), 100.0), 1.2)


def test_leading_rest_pose_and_isolated_spike_are_flagged():
    pos = _walk()
    pos[:2] += [0.0, 0.0, 0.7]  # two lead-in frames 0.7 m away
    pos[50, 3] += [0.5, 0.0, 0.0]  # one joint spikes for one frame
    flagged = teleport_frames(pos, 100.0, 25.0, 0.25)
    assert np.flatnonzero(flagged).tolist() == [0, 1, 50]


def test_a_late_jump_is_not_a_lead_in():
    pos = _walk()
    pos[60:] += [0.0, 0.0, 0.7]  # a cut in the middle: not a spike, not a lead-in
    assert not teleport_frames(pos, 100.0, 25.0, 0.25).any()


def test_cmu_rest_pose_frame_is_marked_invalid_but_kept():
    result = read_capture(cmu_bvh(), IngestConfig.defaults())
    motion = result.segments[0]
    assert motion.num_frames == 2752
    assert not motion.frame_valid[0] and motion.frame_valid[1:].all()
    assert any("max_joint_speed_m_s" in r for r in result.repairs)
    np.testing.assert_array_equal(motion.joint_pos_world_m[0], motion.joint_pos_world_m[1])  # held
