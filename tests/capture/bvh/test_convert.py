"""BVH -> SMPL-24 in the Z-up world (wbdata/capture/bvh/convert.py): hand-computed world poses, left is left,
upright, the LAFAN1 T-pose."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from tests.capture.bvh.helpers import (
    CMU_UNIT_M,
    SHORT,
    J,
    angle_deg,
    bvh_text,
    lafan_tpose_text,
    split_cmu,
    write,
)
from wbdata.capture.bvh.reader import BvhReader
from wbdata.rotations import quat_wxyz_to_matrix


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


def test_cmu_clip_pelvis_above_ankles_and_upright(cmu_motion):
    pos = cmu_motion.joint_pos_world_m
    rot = quat_wxyz_to_matrix(cmu_motion.joint_quat_world_wxyz)
    ankles_z = np.maximum(pos[:, J["Left_Ankle"], 2], pos[:, J["Right_Ankle"], 2])
    assert np.all(pos[:, J["Pelvis"], 2] > ankles_z + 0.3)
    # Canonical pelvis frame: its z axis is the subject's up, near world up while walking.
    pelvis_up_z = rot[:, J["Pelvis"], 2, 2]
    assert np.mean(pelvis_up_z > np.cos(np.deg2rad(30))) > 0.95
    assert np.median(pelvis_up_z) > 0.98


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
