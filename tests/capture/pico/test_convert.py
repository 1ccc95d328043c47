"""PICO -> wbdata world (wbdata/capture/pico/convert.py) on the bundled sample: left/right, canonical joint frames,
the turn, hand joints on the wrists in the OpenXR frames, devices in the Z-up world."""

from __future__ import annotations

import numpy as np
import pytest

from tests.capture.pico.helpers import (
    CONFIG,
    GEN,
    HAND,
    READER,
    SK,
    at,
    heading_frame,
    write,
)
from wbdata.capture.skeleton_fk import joint_positions, rest_offsets_from_motion, rest_positions_from_offsets
from wbdata.rotations import quat_wxyz_to_matrix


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
