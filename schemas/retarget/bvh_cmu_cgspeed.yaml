# Retarget config: CMU Graphics Lab mocap as converted to BVH by cgspeed (skeleton schemas/skeletons/
# bvh_cmu_cgspeed.yaml, read into SMPL-24 canonical frames by wbdata/capture/bvh/) -> Unitree G1 (29 DoF).
# Keys: see the documentation at the top of smpl24_pico.yaml (same contract, kind wbdata.retarget_config).
#
# Differs from smpl24_pico in the leg rotation offsets only. The CMU rig's rest pose (all channels zero, where the
# canonical frames are identity) has the femur and tibia 20 deg out from vertical: their rest bone direction is
# (0, +-0.34202, -0.939693) in the canonical frame (the ASF "direction" of femur and tibia; measured on
# /work/shared/data/mocap/cmu_01_01.bvh: R_joint^T (p_child - p_joint) is constant at (0, +-0.342, -0.940)). So a
# canonical thigh/shank orientation q_human means the bone points along q_human * Rx(+-20 deg) * down, and the G1
# thigh (hip_yaw_link) and shank (knee_link) targets are q_human (x) Rx(+-20 deg) (x) (their T-pose orientation):
#   left  hip_yaw_link  Rx(+20 deg) * Ry(-10.0 deg) = [0.981044, 0.172985, -0.086012, -0.015166]
#   left  knee_link     Rx(+20 deg)                 = [0.984808, 0.173648, 0.0, 0.0]
# (right: the mirror, Rx(-20 deg)). Arms and spine rest along the canonical axes (measured the same way), and the
# rest foot bone slopes 10.6 deg down, as the G1's ankle -> toe (11.3 deg), so those offsets are smpl24_pico's.
schema: wbdata.retarget_config
version: 1
name: bvh_cmu_cgspeed
description: CMU mocap (cgspeed BVH) in SMPL-24 canonical frames to the Unitree G1 29-DoF
applies_to:
  - {format: bvh, skeleton: cmu_cgspeed}
robot: g1_29dof_rev_1_0

scaling:
  method: segment_lengths
  nominal_height_m: 1.8
  scale_at_nominal_height: {legs: 0.745, torso: 0.600, arms: 0.615}
  reference_chains:
    legs:
      - {human: [Left_Hip, Left_Knee, Left_Ankle], robot: [left_hip_pitch_link, left_knee_link, left_ankle_roll_link]}
      - {human: [Right_Hip, Right_Knee, Right_Ankle], robot: [right_hip_pitch_link, right_knee_link, right_ankle_roll_link]}
    torso:
      - {human: [Pelvis, Left_Shoulder], robot: [pelvis, left_shoulder_roll_link]}
      - {human: [Pelvis, Right_Shoulder], robot: [pelvis, right_shoulder_roll_link]}
    arms:
      - {human: [Left_Shoulder, Left_Elbow, Left_Wrist], robot: [left_shoulder_roll_link, left_elbow_link, left_wrist_yaw_link]}
      - {human: [Right_Shoulder, Right_Elbow, Right_Wrist], robot: [right_shoulder_roll_link, right_elbow_link, right_wrist_yaw_link]}
  robot_reference_pose_rad:   # the G1 T-pose: arms straight out to the sides, palms down
    left_shoulder_roll_joint: 1.5707963
    right_shoulder_roll_joint: -1.5707963
    left_elbow_joint: 1.5707963
    right_elbow_joint: 1.5707963
  root_group: legs
  joint_groups:
    legs: [Left_Hip, Right_Hip, Left_Knee, Right_Knee, Left_Ankle, Right_Ankle, Left_Foot, Right_Foot]
    torso: [Spine1, Spine2, Spine3, Neck, Head, Left_Collar, Right_Collar, Left_Shoulder, Right_Shoulder]
    arms: [Left_Elbow, Right_Elbow, Left_Wrist, Right_Wrist, Left_Hand, Right_Hand]

targets:
  # Stage 1 gets the posture (segment orientations, pelvis and feet placed); stage 2 adds the limb positions and
  # tightens the feet (GMR smplx_to_g1 pattern). Stage 1 runs on the first frame only (max_iterations_per_frame):
  # on the CMU clip, running it every frame as GMR does gave no lower error and more jitter.
  - {frame: pelvis, human: Pelvis, position_cost: [100, 100], orientation_cost: [10, 5]}
  - {frame: torso_link, human: Spine3, position_cost: [0, 0], orientation_cost: [10, 5]}
  - frame: left_hip_yaw_link
    human: Left_Hip
    position_cost: [0, 0]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.981044, 0.172985, -0.086012, -0.015166]}
  - frame: right_hip_yaw_link
    human: Right_Hip
    position_cost: [0, 0]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.981044, -0.172985, -0.086012, 0.015166]}
  - frame: left_knee_link
    human: Left_Knee
    position_cost: [0, 10]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.984808, 0.173648, 0.0, 0.0]}
  - frame: right_knee_link
    human: Right_Knee
    position_cost: [0, 10]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.984808, -0.173648, 0.0, 0.0]}
  - {frame: left_ankle_roll_link, human: Left_Ankle, position_cost: [100, 100], orientation_cost: [10, 50]}
  - {frame: right_ankle_roll_link, human: Right_Ankle, position_cost: [100, 100], orientation_cost: [10, 50]}
  - frame: left_shoulder_yaw_link
    human: Left_Shoulder
    position_cost: [0, 0]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.707086, 0.707128, -0.000048, -0.000087]}
  - frame: right_shoulder_yaw_link
    human: Right_Shoulder
    position_cost: [0, 0]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.707086, -0.707128, -0.000048, 0.000087]}
  - frame: left_elbow_link
    human: Left_Elbow
    position_cost: [0, 10]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.500019, 0.500077, 0.499951, 0.499953]}
  - frame: right_elbow_link
    human: Right_Elbow
    position_cost: [0, 10]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.500019, -0.500077, 0.499951, -0.499953]}
  - frame: left_wrist_yaw_link
    human: Left_Wrist
    position_cost: [0, 10]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.500019, 0.500077, 0.499951, 0.499953]}
  - frame: right_wrist_yaw_link
    human: Right_Wrist
    position_cost: [0, 10]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.500019, -0.500077, 0.499951, -0.499953]}

target_filter:
  cutoff_hz: 8.0
  order: 4

feet:
  left: left_ankle_roll_link
  right: right_ankle_roll_link
  flatten_in_contact: true
  flatten_blend_s: 0.1

initial_pose:
  # A relaxed stance (knees slightly bent, away from the straight-knee singularity and the knee limit).
  joint_pos_rad:
    left_hip_pitch_joint: -0.1
    right_hip_pitch_joint: -0.1
    left_knee_joint: 0.3
    right_knee_joint: 0.3
    left_ankle_pitch_joint: -0.2
    right_ankle_pitch_joint: -0.2

solver:
  damping: 0.5
  warm_start: constant_velocity  # (see the key list at the top of smpl24_pico.yaml)
  first_frame_lm_damping: 1.0
  posture_cost: 0.0
  velocity_limit_scale: 1.0
  convergence_tol: 1.0e-3
  first_frame_max_iterations: 200
  max_iterations_per_frame: [0, 16]
  adaptive_damping:          # on warm frames (see the key list at the top of smpl24_pico.yaml)
    enabled: true
    reversal_factor: 4.0
    recovery_factor: 2.0
    max_factor: 1.0e+4
  self_collision:            # avoidance on the embedded hulls (see the key list at the top of smpl24_pico.yaml)
    enabled: true
    margin_m: 0.005
    trigger_m: 0.02
    weight: 1.0e+4
    excluded_pairs: []
