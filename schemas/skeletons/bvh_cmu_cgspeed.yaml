# BVH skeleton map: the CMU Graphics Lab Motion Capture Database as converted to BVH by cgspeed (B. Hahne),
# e.g. subject 01 trial 01. Read by wbdata/capture/bvh/skeleton_map.py.
#
# Rest pose (all channels zero): T-pose, Y up, the subject faces +Z, the subject's left is +X (LeftUpLeg and
# LeftArm offsets are +X, the toe offsets +Z). Every joint's rest axes are the BVH world axes, so the canonical
# orientation of joint j is M @ G_j @ C with G_j its BVH global rotation and M, C of the frame convention.
schema: wbdata.bvh_skeleton
version: 1
name: cmu_cgspeed
description: CMU mocap database, cgspeed BVH conversion (31 joints, Hips / LHipJoint / LowerBack / Neck1 / LFingers)
# A file is this skeleton when it has every one of these joints (other joints, e.g. the thumbs, are ignored).
identify_joints: [Hips, LHipJoint, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, RHipJoint, RightUpLeg, RightLeg,
                  RightFoot, RightToeBase, LowerBack, Spine, Spine1, Neck, Neck1, Head, LeftShoulder, LeftArm,
                  LeftForeArm, LeftHand, LFingers, RightShoulder, RightArm, RightForeArm, RightHand, RFingers]
# Metres per BVH length unit: one cgspeed unit is 1/0.45 inch (the CMU ASF length unit), 0.0254 / 0.45 =
# 0.056444 m. The reader never guesses units: a file in other units needs its own skeleton schema (the estimated
# subject height is checked and an implausible one is rejected).
unit_name: cgspeed unit (inch / 0.45)
unit_scale_m: 0.056444
# Source world of the file (schemas/capture/frames.yaml): Y up, subject faces +Z, left +X.
frame_convention: yup_face_z
orientation:
  # world_aligned: the rest pose is a T-pose whose joint axes are the world axes (C = the convention's
  # canonical_to_joint_rest for every joint).
  rest: world_aligned
# The BVH joint (or "<joint>/End Site") whose position and global rotation give each SMPL-24 joint. A BVH
# joint's rotation turns the segment to its child, as the SMPL joint's does. CMU LowerBack has a zero offset,
# so Spine1 coincides with the pelvis in position (its orientation is the lumbar segment's).
smpl24:
  Pelvis: Hips
  Left_Hip: LeftUpLeg
  Right_Hip: RightUpLeg
  Spine1: LowerBack
  Left_Knee: LeftLeg
  Right_Knee: RightLeg
  Spine2: Spine
  Left_Ankle: LeftFoot
  Right_Ankle: RightFoot
  Spine3: Spine1
  Left_Foot: LeftToeBase
  Right_Foot: RightToeBase
  Neck: Neck1
  Left_Collar: LeftShoulder
  Right_Collar: RightShoulder
  Head: Head
  Left_Shoulder: LeftArm
  Right_Shoulder: RightArm
  Left_Elbow: LeftForeArm
  Right_Elbow: RightForeArm
  Left_Wrist: LeftHand
  Right_Wrist: RightHand
  Left_Hand: LFingers
  Right_Hand: RFingers
