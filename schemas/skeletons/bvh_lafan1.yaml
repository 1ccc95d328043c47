# BVH skeleton map: Ubisoft La Forge Animation dataset (LAFAN1), 22 joints. Read by wbdata/capture/bvh/skeleton_map.py.
#
# Units centimetres, world Y up. The rest pose (all channels zero) is NOT a T-pose: every joint frame has its
# X axis along the bone to its child (the child OFFSETs are (L, ~0, ~0)), so the folded rest pose is meaningless
# and each joint needs its own rest-orientation correction (joint_axes below).
#
# How joint_axes were derived (facts checked, no tuned numbers):
# - Hierarchy (public LAFAN1 BVH headers): bones along local +X; Hips children LeftUpLeg / RightUpLeg at +Z / -Z
#   (mirror-symmetric), Spine at +X; Spine2 children LeftShoulder / RightShoulder at +Z / -Z, Neck at +X.
# - Two real LAFAN1 T-pose frames (first frames of published clips) put through this reader's FK: with these
#   entries every joint's canonical orientation comes out within 30 deg of the pelvis's (as a T-pose should),
#   except the ankles (26-39 deg: the ankle-to-toe bone points ~25-30 deg below horizontal); since distinct
#   signed-axis frames are 90 deg apart, every other choice is more than 50 deg off. The pelvis faces +Z of the
#   BVH world in both frames.
# - Independent check: GMR's LAFAN1 -> Unitree G1 config (ik_configs/bvh_lafan1_to_g1.json) rotates these BVH
#   joints onto the G1 pelvis, torso, hip, knee, foot (from LeftToe), shoulder, elbow and wrist links by exactly
#   these frames, once the G1 zero pose (legs straight, upper arms hanging, forearms pointing forward) is
#   accounted for (tests/capture/test_bvh.py). Spine, Spine1, Neck, Head and the shoulders rest on the T-pose
#   frames only.
# Consequence: joint frames are exact up to each joint's bone-aligned rig; in a perfect T-pose the canonical
# foot orientation is pitched toe-down by the foot bone's inclination (~25 deg), not identity.
schema: wbdata.bvh_skeleton
version: 1
name: lafan1
description: Ubisoft La Forge LAFAN1 (22 joints, Hips / Spine2 / LeftToe / LeftHand, bones along +X, cm, Y up)
identify_joints: [Hips, LeftUpLeg, LeftLeg, LeftFoot, LeftToe, RightUpLeg, RightLeg, RightFoot, RightToe,
                  Spine, Spine1, Spine2, Neck, Head, LeftShoulder, LeftArm, LeftForeArm, LeftHand,
                  RightShoulder, RightArm, RightForeArm, RightHand]
unit_name: centimetre
unit_scale_m: 0.01
# Source world: Y up (used for its world_to_wbdata M only; joint frames come from joint_axes). In the LAFAN1
# T-pose frames the subject faces +Z with its left at +X, as in this convention.
frame_convention: yup_face_z
orientation:
  # per_joint: for each BVH joint, which of its local axes (+X, -X, +Y, -Y, +Z, -Z) is the subject's forward,
  # left and up when the subject stands in the T-pose. End Sites use their joint's entry.
  rest: per_joint
  joint_axes:
    Hips:          {forward: +Y, left: +Z, up: +X}
    Spine:         {forward: +Y, left: +Z, up: +X}
    Spine1:        {forward: +Y, left: +Z, up: +X}
    Spine2:        {forward: +Y, left: +Z, up: +X}
    Neck:          {forward: +Y, left: +Z, up: +X}
    Head:          {forward: +Y, left: +Z, up: +X}
    LeftUpLeg:     {forward: +Y, left: -Z, up: -X}
    LeftLeg:       {forward: +Y, left: -Z, up: -X}
    RightUpLeg:    {forward: +Y, left: -Z, up: -X}
    RightLeg:      {forward: +Y, left: -Z, up: -X}
    LeftFoot:      {forward: +X, left: -Z, up: +Y}
    LeftToe:       {forward: +X, left: -Z, up: +Y}
    RightFoot:     {forward: +X, left: -Z, up: +Y}
    RightToe:      {forward: +X, left: -Z, up: +Y}
    LeftShoulder:  {forward: -Y, left: +X, up: +Z}
    LeftArm:       {forward: -Y, left: +X, up: +Z}
    LeftForeArm:   {forward: -Y, left: +X, up: +Z}
    LeftHand:      {forward: -Y, left: +X, up: +Z}
    RightShoulder: {forward: -Y, left: -X, up: -Z}
    RightArm:      {forward: -Y, left: -X, up: -Z}
    RightForeArm:  {forward: -Y, left: -X, up: -Z}
    RightHand:     {forward: -Y, left: -X, up: -Z}
# LAFAN1 has no joint beyond the wrist and its End Sites have zero offsets: Left_Hand / Right_Hand sit at the
# wrist (same position and orientation as Left_Wrist / Right_Wrist).
smpl24:
  Pelvis: Hips
  Left_Hip: LeftUpLeg
  Right_Hip: RightUpLeg
  Spine1: Spine
  Left_Knee: LeftLeg
  Right_Knee: RightLeg
  Spine2: Spine1
  Left_Ankle: LeftFoot
  Right_Ankle: RightFoot
  Spine3: Spine2
  Left_Foot: LeftToe
  Right_Foot: RightToe
  Neck: Neck
  Left_Collar: LeftShoulder
  Right_Collar: RightShoulder
  Head: Head
  Left_Shoulder: LeftArm
  Right_Shoulder: RightArm
  Left_Elbow: LeftForeArm
  Right_Elbow: RightForeArm
  Left_Wrist: LeftHand
  Right_Wrist: RightHand
  Left_Hand: LeftHand/End Site
  Right_Hand: RightHand/End Site
