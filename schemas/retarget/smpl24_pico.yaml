# Retarget config: SMPL-24 canonical joint frames -> Unitree G1 (29 DoF). Used for PICO / XRoboToolkit body
# tracking and AMASS (SMPL, SMPL+H, SMPL-X): their readers already express every joint in the canonical frames of
# wbdata/motion.py (x forward, y left, z up when the subject stands in a T-pose), so no per-source axis fix is needed.
# Loaded and validated by wbdata/retarget/config.py; an error names this file and the bad key.
#
# schema / version     wbdata.retarget_config / 1.
# name                 the config's id (= file stem); recorded with every retarget (with the content hash).
# applies_to[]         the HumanMotion sources this config is the default for: format (source["format"]) and
#                      optionally skeleton (source["skeleton"]); an entry naming the skeleton beats one that does not.
# robot                the robot model name the frames belong to (wbdata.robot.g1().robot).
# scaling              GMR-style scaling of the human targets, one scale per body group. Each bone (parent joint ->
#                      joint) is scaled by the group of its child joint (joint_groups) and the bones are chained from
#                      the root, so arm scaling moves the hands, not the shoulders. The root (pelvis) position is scaled
#                      about the world origin by root_group's scale (GMR: root' = s_root * root), so steps shrink with
#                      the legs. method chooses the scale of each group:
#                        subject_height (GMR): scale = scale_at_nominal_height[group] * nominal_height_m / subject
#                          height (a taller subject is shrunk more; GMR multiplies by subject / nominal instead).
#                          scale_at_nominal_height = G1 segment length / that segment of a 1.8 m human (Drillis &
#                          Contini proportions of height H: thigh 0.245 H, shank 0.246 H, upper arm 0.186 H, forearm
#                          0.146 H, pelvis joint to shoulder joint 0.298 H):
#                            legs  (0.341 m hip pitch -> knee + 0.318 m knee -> ankle roll) / (0.491 * 1.8 m) = 0.745
#                            arms  (0.184 m shoulder roll -> elbow + 0.184 m elbow -> wrist yaw) / (0.332 * 1.8 m) = 0.615
#                            torso (0.321 m pelvis -> shoulder roll link) / (0.298 * 1.8 m) = 0.600
#                        segment_lengths: scale = sum of the robot's reference_chains lengths (frames, measured in
#                          robot_reference_pose_rad) / sum of the subject's (joints, medians over valid frames): exact
#                          for the subject's own proportions and independent of any height estimate.
#                      robot_reference_pose_rad: the G1 T-pose (also the pose the rotation offsets below come from).
# targets[]            one IK task per G1 frame (a link or extra frame of the embedded model):
#                        frame: G1 frame; human: the SMPL-24 joint whose pose it tracks;
#                        position_cost / orientation_cost: one number per IK stage (all entries list the same number of
#                          stages). GMR / mink-style costs: the task error (m, rad) is multiplied by the cost, so the
#                          QP weight is cost^2. 0 = not tracked in that stage;
#                        rotation_offset (optional, identity if absent): {wxyz: [w, x, y, z]} or {rpy_rad: [r, p, y]}
#                          (URDF fixed-axis convention, R = Rz(y) Ry(p) Rx(r)), right-multiplied as in GMR:
#                          target = q_human (x) q_offset;
#                        position_offset_m (optional, zero if absent): added in the offset target frame, as in GMR:
#                          p_target = p_human_scaled + R(target) @ position_offset_m.
#                      Rotation offsets here are the G1 link orientations in the G1 T-pose (shoulder roll +-pi/2, elbows
#                      +pi/2, all else 0; FK of the embedded model, 6 decimals): a human in T-pose has identity canonical
#                      frames, so each G1 link is then asked for exactly its T-pose orientation
#                      (tests/retarget/test_config.py checks these numbers against the FK).
# target_filter        zero-phase Butterworth low-pass (cutoff_hz, one-way order) of the scaled target positions and
#                      orientations before contacts, foot locking and IK: mocap noise (cmu_01_01 joint positions have a
#                      mean |jerk| ~1000 m/s^3 at 120 fps) would otherwise be tracked as joint jitter. cutoff_hz 0 = off.
# feet                 the targets that carry the feet (left, right): contact detection, ground estimate and foot
#                      locking act on their positions. flatten_in_contact: while a foot is planted its orientation target
#                      keeps only its heading (sole parallel to the ground), blended in and out over flatten_blend_s.
# initial_pose         joint_pos_rad of the standing pose the first frame starts from (unlisted joints 0), placed under
#                      the first frame's pelvis target with its heading.
# solver               placo KinematicsSolver settings (wbdata/retarget/ik.py):
#                        damping: Tikhonov weight on every step (placo regularization task; GMR's solve_ik damping);
#                        first_frame_lm_damping: Levenberg-Marquardt factor of the first frame (mink FrameTask
#                          lm_damping; GMR uses 1 on every frame): the step weight grows by it * sum(cost^2 * error^2)
#                          over the stage's tasks, so the steps from the standing pose stay short while the targets are
#                          far or unreachable (straight-knee singularity) instead of oscillating. Warm frames use plain
#                          damping (an LM term would slow them: inconsistent targets leave a residual);
#                        posture_cost: cost pulling the joints towards initial_pose (0 = off);
#                        velocity_limit_scale: fraction (0, 1] of the model's joint speed limits the output may use;
#                        convergence_tol: a stage stops iterating when the largest step component, times the step's
#                          damping / damping (1 without adaptive_damping), is below this (rad for joints and base
#                          rotation, m for base translation): the step the configured damping would take is that small;
#                        first_frame_max_iterations: per stage, from the standing pose (iterated to convergence);
#                        max_iterations_per_frame: per stage, warm-started from the previous frame (0 = the stage runs
#                          only on the first frame; the last stage needs >= 1). A frame whose last step is still above
#                          convergence_tol counts as not converged in the quality report.
#                        warm_start (optional; absent = previous): where each warm frame's steps start: previous (the
#                          previous frame's solution) or constant_velocity (that solution moved on by the last
#                          frame-to-frame change, joints clipped to the frame's box). Measured on CMU 01_01
#                          (benchmarks/retarget.py): steps per frame 3.02 -> 1.96 (BVH 120 Hz), 3.55 -> 2.76 (as a
#                          50 Hz PICO recording, segment_lengths scaling), every quality figure unchanged or better.
#                        adaptive_damping (optional; absent = off): per-frame damping of the warm-started frames
#                          (wbdata/retarget/ik.py). A step that reverses the previous one (negative dot product: the
#                          iterate jumps across the minimum, as at a straight knee asked to stretch) is halved (the
#                          midpoint) and the damping multiplied by reversal_factor; any other step divides it by
#                          recovery_factor, never below damping nor above damping * max_factor. Measured on CMU 01_01
#                          delivered as a 50 Hz PICO recording (its height-scaled legs outgrow the G1's): non-converged
#                          frames 39 % -> 0 % and fewer steps per frame (6.15 -> 5.5 on average), with
#                          max_iterations_per_frame 16 instead of 8 (only a few frames use more than 8).
#                        self_collision (optional; absent = off): self-collision avoidance on the robot's embedded
#                          convex hulls (enclosing the official collision meshes, within ~3 mm;
#                          wbdata/retarget/avoidance.py), over the pairs that can touch
#                          (schemas/robots/unitree_g1_collision_pairs.yaml, from tools/collision_pairs.py): the
#                          trajectory is solved without it, then again with it from the first of the frames where a
#                          pair comes within margin_m (wbdata/retarget/ik.py). enabled: on/off (`wbdata retarget
#                          --no-self-collision` turns it off); margin_m: the hulls of a near pair are kept this far
#                          apart (m); trigger_m: a pair is checked in a frame when it is closer than twice this at
#                          the warm start, and gets a constraint row at a QP step while closer than this (m, >=
#                          margin_m); weight: 0 = hard rows, > 0 = soft rows of this QP weight (kept feasible where
#                          the targets, the limits and the collision bounds conflict); excluded_pairs: [[link_a,
#                          link_b], ...] pairs of the pair list never checked (none in the packaged configs). Off (or
#                          absent), the block leaves the config hash unchanged.
schema: wbdata.retarget_config
version: 1
name: smpl24_pico
description: SMPL-24 canonical frames (PICO body tracking, AMASS SMPL family) to the Unitree G1 29-DoF
applies_to:
  - {format: pico}
  - {format: amass}
robot: g1_29dof_rev_1_0

scaling:
  # segment_lengths (the subject's own joint-to-joint lengths; PICO and SMPL joints give them): with subject_height
  # the legs of CMU 01_01 delivered as a 50 Hz PICO recording were scaled 0.856 (segment lengths: 0.788), their
  # ankle targets beyond the G1's reach, the knee straight and the feet floating (planted float p95 10.6 mm -> 0.1 mm;
  # IK steps per frame 5.5 -> 3.55). scale_at_nominal_height is ignored by segment_lengths (kept to switch back).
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
    rotation_offset: {wxyz: [0.996179, 0.0, -0.087339, 0.0]}
  - frame: right_hip_yaw_link
    human: Right_Hip
    position_cost: [0, 0]
    orientation_cost: [10, 5]
    rotation_offset: {wxyz: [0.996179, 0.0, -0.087339, 0.0]}
  - {frame: left_knee_link, human: Left_Knee, position_cost: [0, 10], orientation_cost: [10, 5]}
  - {frame: right_knee_link, human: Right_Knee, position_cost: [0, 10], orientation_cost: [10, 5]}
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
  warm_start: constant_velocity  # (see the key list above)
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
