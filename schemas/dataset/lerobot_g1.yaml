# Feature spec of the wbdata G1 LeRobot datasets (format LeRobot v3.0, lerobot 0.6.1). Loaded and validated by
# wbdata/dataset/feature_spec.py: an error names this file and the bad key (e.g. features[label.gate].parts[0].source).
#
# Keys
#   codebase_version   LeRobot format written (info.json codebase_version). Only v3.0 is supported.
#   robot_type         info.json robot_type: `default` when the motions carry no hand; with a hand, the hand model's
#                      `lerobot_robot_type` (schemas/hands/<model>.yaml, e.g. Unitree_G1_Dex3, the unitree_IL_lerobot
#                      convention).
#   layout             LeRobot file layout (info.json): files per chunk directory, rollover size of data and
#                      episode-metadata parquet files (MB on disk, checked before each episode is appended, as lerobot
#                      does), rollover size of the video features' mp4 files (the same rule), and the most episodes
#                      per data / episode-metadata file (bounds the parquet footer held in memory while writing).
#   default_task       task string (language instruction) of an episode whose capture has none.
#   quantiles          the per-episode quantiles of stats.json (LeRobot's q01..q99 keys).
#   joint_sdk_names    the 29 G1 joints in Unitree SDK order: [URDF joint name, lerobot G1_29_JointIndex name].
#                      observation.state names a body joint "<G1_29_JointIndex name>.q" (lerobot robots/unitree_g1
#                      convention, e.g. kLeftHipPitch.q), so policies trained here read the same keys as lerobot's G1
#                      driver; the URDF names are kept in meta/modality.json.
#   features[]         per-frame columns besides LeRobot's own (timestamp, frame_index, episode_index, index,
#                      task_index, which the writer adds). Per feature:
#     key              column name: `action` (LeRobot's own action key: every stock policy trains on the feature
#                      named exactly `action`), or its first dot-separated word is its role: observation / action
#                      (inputs and targets of a policy, as LeRobot reads them), label or reference (everything else: validity,
#                      gate, reference pose; LeRobot treats any key starting with observation/action as model input).
#     dtype            float32 | bool.
#     parts            the column's components, concatenated in order. Per part:
#       source         a named per-frame array (wbdata/dataset/sources.py SOURCES).
#       names          a naming rule (sdk_joint_q, hand_joint_q, uwbc_slots, manipulation) or an explicit list.
#       optional       true: the part is left out when the first episode has no such array (e.g. no hands); every
#                      later episode must then agree with the first.
#     optional         true: the whole feature is left out when the first episode lacks a source (e.g. gate parts).
#     scalar           true: a one-component feature stored as a scalar column (LeRobot shape [1], names null).
#     fill_nonfinite   value written where the source is NaN/inf (its validity lives in the named `valid` feature);
#                      without it a non-finite value is an error naming the episode, feature and frame.
#     valid            the bool feature (one component per frame, or one per component) saying where the values
#                      are valid; the feature's statistics use only valid frames (schemas/dataset/normalization.yaml).
#     unit, frame, meaning   the physical meaning (copied into info.json features[key].info).
#   modality           meta/modality.json (GR00T style): index ranges [start, stop) of the state and action vectors.
#                      A block names its feature (original_key) and optionally one of its parts (part: ranges are
#                      relative to that part's first column; hand groups end where the part ends); uwbc_fields: a
#                      group per UWBC field / residual with the slots the part carries.
#   videos[]           camera video features (optional section), written as h264 mp4 under videos/<key>/ when the
#                      first episode carries that camera (every later episode must carry it too). Per video:
#     key              LeRobot camera key (observation.images.<name>); info.json dtype video, shape [H, W, 3].
#     camera           the EpisodeInput.videos entry it is made from (head = the PICO headset camera, the video beside
#                      a PICO capture: HumanMotion.video), or a camera of the render rig (schemas/render/rigs/) whose
#                      view publish renders when the episode has no recorded video of it (--render-cameras). Output
#                      frame t shows the source frame nearest in time to t / fps + offset_s.
#     encoder          FFmpeg encoder used through PyAV (libx264 = h264); pix_fmt: encoded pixel format.
#     gop              keyframe interval, frames (small: fast random access for lerobot's pyav decoder, which seeks
#                      to the previous keyframe); crf: constant rate factor (lower = better quality, larger files);
#                      preset: encoder speed preset.
#     meaning          what the camera shows (info.json features[key].info.meaning).
schema: wbdata.dataset_features
version: 2
name: lerobot_g1
codebase_version: v3.0
robot_type:
  default: unitree_g1
layout:
  chunks_size: 1000
  data_files_size_in_mb: 100
  video_files_size_in_mb: 200
  max_episodes_per_file: 1000
default_task: whole-body motion (no instruction recorded)
quantiles: [0.01, 0.10, 0.50, 0.90, 0.99]
joint_sdk_names:
  - [left_hip_pitch_joint, kLeftHipPitch]
  - [left_hip_roll_joint, kLeftHipRoll]
  - [left_hip_yaw_joint, kLeftHipYaw]
  - [left_knee_joint, kLeftKnee]
  - [left_ankle_pitch_joint, kLeftAnklePitch]
  - [left_ankle_roll_joint, kLeftAnkleRoll]
  - [right_hip_pitch_joint, kRightHipPitch]
  - [right_hip_roll_joint, kRightHipRoll]
  - [right_hip_yaw_joint, kRightHipYaw]
  - [right_knee_joint, kRightKnee]
  - [right_ankle_pitch_joint, kRightAnklePitch]
  - [right_ankle_roll_joint, kRightAnkleRoll]
  - [waist_yaw_joint, kWaistYaw]
  - [waist_roll_joint, kWaistRoll]
  - [waist_pitch_joint, kWaistPitch]
  - [left_shoulder_pitch_joint, kLeftShoulderPitch]
  - [left_shoulder_roll_joint, kLeftShoulderRoll]
  - [left_shoulder_yaw_joint, kLeftShoulderYaw]
  - [left_elbow_joint, kLeftElbow]
  - [left_wrist_roll_joint, kLeftWristRoll]
  - [left_wrist_pitch_joint, kLeftWristPitch]
  - [left_wrist_yaw_joint, kLeftWristYaw]
  - [right_shoulder_pitch_joint, kRightShoulderPitch]
  - [right_shoulder_roll_joint, kRightShoulderRoll]
  - [right_shoulder_yaw_joint, kRightShoulderYaw]
  - [right_elbow_joint, kRightElbow]
  - [right_wrist_roll_joint, kRightWristRoll]
  - [right_wrist_pitch_joint, kRightWristPitch]
  - [right_wrist_yaw_joint, kRightWristYaw]
features:
  - key: observation.state
    dtype: float32
    parts:
      - {source: robot.joint_pos_rad, names: sdk_joint_q}
      - {source: robot.hand_joint_pos, names: hand_joint_q, optional: true}
    unit: rad
    frame: joint
    meaning: >-
      reference joint positions: the 29 G1 joints in Unitree SDK order, then the hand model's joints (left hand,
      then right, each in the hand SDK's motor order; unit per the hand model, rad for Dex3/Inspire URDF angles)
  - key: observation.joint_vel_rad_s
    dtype: float32
    parts:
      - {source: robot.joint_vel_rad_s, names: sdk_joint_dq}
    valid: label.velocity_valid
    unit: rad/s
    frame: joint
    meaning: >-
      joint velocities of the 29 G1 joints in Unitree SDK order (central differences of the reference joint
      positions, one-sided at the episode ends)
  - key: observation.imu_gravity_pelvis
    dtype: float32
    parts:
      - {source: robot.imu_gravity_pelvis, names: [x, y, z]}
    unit: "1"
    frame: pelvis
    meaning: >-
      unit gravity direction expressed in the pelvis frame, R_pelvis^T (0, 0, -1) (the pelvis IMU's orientation
      without its yaw; (0, 0, -1) when upright)
  - key: observation.imu_ang_vel_pelvis_rad_s
    dtype: float32
    parts:
      - {source: robot.imu_ang_vel_pelvis_rad_s, names: [x, y, z]}
    valid: label.velocity_valid
    unit: rad/s
    frame: pelvis
    meaning: pelvis angular velocity expressed in the pelvis frame (the pelvis IMU's gyroscope)
  - key: observation.odometry_heading_episode
    dtype: float32
    parts:
      - {source: robot.odometry_heading_sin_cos_episode, names: [sin, cos]}
    unit: "1"
    frame: episode (E, the pelvis heading frame at the episode's first valid frame)
    meaning: (sin psi, cos psi) of the pelvis heading measured in E (odometry; UWBC slots 6-7 at this frame)
  - key: observation.odometry_pelvis_xy_episode_m
    dtype: float32
    parts:
      - {source: robot.odometry_pelvis_xy_episode_m, names: [x, y]}
    unit: m
    frame: episode (E, the pelvis heading frame at the episode's first valid frame)
    meaning: pelvis origin planar position in E (odometry; UWBC slots 8-9 at this frame)
  - key: action
    dtype: float32
    parts:
      - {source: labels.action_manipulation, names: manipulation}
      - {source: labels.action_uwbc, names: action_uwbc_slots}
    valid: label.action_valid
    unit: per column (action.manipulation's, then meta/uwbc.json slot_units of the named slots)
    frame: per column (joint for the manipulation stream; meta/uwbc.json fields for the UWBC slots)
    meaning: >-
      LeRobot's action (the one stock policies train on): the manipulation stream (action.manipulation's columns),
      then the UWBC slots (every slot, or with publish --action-profile only that controller's consumed slots;
      meta/uwbc.json action), columns named in info.json and sliced in meta/modality.json. 0 where a column is
      invalid (label.action_valid False: a masked or underivable slot, an untracked frame); the same values as
      action.manipulation / action.uwbc elsewhere
  # action.uwbc / action.manipulation stay for wbdata train (all 56 slots whatever --action-profile). LeRobot types
  # every key starting with `action` as an action, so a stock policy's checkpoint lists them among its output
  # features, but policies read only `action` (tests/dataset/test_lerobot_train.py trains ACT and Diffusion).
  - key: action.uwbc
    dtype: float32
    parts:
      - {source: labels.uwbc, names: uwbc_slots}
    valid: label.uwbc_valid
    unit: per slot (meta/uwbc.json slot_units)
    frame: per field (meta/uwbc.json fields)
    meaning: >-
      UWBC whole-body command (56 slots; the spec in meta/uwbc.json); residual slots [46, 56) carry the derivation of
      meta/uwbc.json target_profile, every profile's own in label.uwbc_residuals. Use a profile's mask (meta/uwbc.json
      profiles) to select the slots it consumes (wbdata.dataset.uwbc_view.uwbc_for_profile does both).
  - key: action.manipulation
    dtype: float32
    parts:
      - {source: labels.manipulation, names: manipulation}
    unit: rad (arm joints); per the hand model (hand joints)
    frame: joint
    meaning: manipulation stream m(t) = 14 arm joint targets (SDK order 15..28), then the hand model's joints
  - key: label.uwbc_valid
    dtype: bool
    parts:
      - {source: labels.uwbc_valid, names: uwbc_slots}
    unit: "1"
    frame: none
    meaning: per-slot validity of action.uwbc (False where a slot cannot be derived at that frame)
  - key: label.action_valid
    dtype: bool
    parts:
      - {source: labels.action_valid, names: action_columns}
    unit: "1"
    frame: none
    meaning: >-
      per-column validity of action (False where the column is 0 because it is masked or cannot be derived; a
      policy's loss can drop those entries)
  - key: label.uwbc_residuals
    dtype: float32
    parts:
      - {source: labels.profile_residuals, names: profile_residuals}
    optional: true
    valid: label.uwbc_residuals_valid
    unit: per slot (meta/uwbc.json residuals)
    frame: none
    meaning: >-
      every profile's own derivation of the residual slots [46, 56), profiles in name order, components named
      <profile>.<slot name> (with each profile's thresholds; action.uwbc holds meta/uwbc.json target_profile's)
  - key: label.uwbc_residuals_valid
    dtype: bool
    parts:
      - {source: labels.profile_residuals_valid, names: profile_residuals}
    optional: true
    unit: "1"
    frame: none
    meaning: per-component validity of label.uwbc_residuals
  - key: label.velocity_valid
    dtype: bool
    parts:
      - {source: robot.velocity_valid, names: [velocity_valid]}
    scalar: true
    unit: "1"
    frame: none
    meaning: >-
      where the velocity observations (joint velocities, pelvis angular velocity) are valid: the frame and its
      difference stencil were tracked
  - key: label.manipulation_valid
    dtype: bool
    parts:
      - {source: labels.manipulation_valid, names: manipulation}
    optional: true
    unit: "1"
    frame: none
    meaning: per-column validity of action.manipulation
  - key: label.gate
    dtype: float32
    parts:
      - {source: labels.gate, names: [gate]}
    scalar: true
    fill_nonfinite: 0.0
    valid: label.gate_valid
    unit: "1"
    frame: none
    meaning: coordination gate g(t) = max(g_L, g_R) in [0, 1] (0 where label.gate_valid is False)
  - key: label.gate_valid
    dtype: bool
    parts:
      - {source: labels.gate_valid, names: [gate_valid]}
    scalar: true
    unit: "1"
    frame: none
    meaning: where the coordination gate was computed and is defined
  - key: label.gate_g_arm
    dtype: float32
    parts:
      - {source: labels.gate_g_arm, names: [left, right]}
    optional: true
    fill_nonfinite: 0.0
    valid: label.gate_valid
    unit: "1"
    frame: none
    meaning: per-arm gate g_a = 1 - clip(c_a / (c_ref_a + eps), 0, 1)
  - key: label.gate_c_arm_m_s
    dtype: float32
    parts:
      - {source: labels.gate_c_arm, names: [left, right]}
    optional: true
    fill_nonfinite: 0.0
    valid: label.gate_valid
    unit: m/s
    frame: torso
    meaning: directional end-effector velocity capability c_a along the task direction
  - key: label.gate_c_ref_arm_m_s
    dtype: float32
    parts:
      - {source: labels.gate_c_ref_arm, names: [left, right]}
    optional: true
    fill_nonfinite: 0.0
    valid: label.gate_valid
    unit: m/s
    frame: torso
    meaning: reference capability c_ref_a from the voxelised manipulability map
  - key: label.frame_valid
    dtype: bool
    parts:
      - {source: robot.frame_valid, names: [frame_valid]}
    scalar: true
    unit: "1"
    frame: none
    meaning: the reference motion's frame validity (False where the capture was not tracked)
  - key: reference.root_pos_world_m
    dtype: float32
    parts:
      - {source: robot.root_pos_world_m, names: [x, y, z]}
    unit: m
    frame: world
    meaning: pelvis origin position in the capture's Z-up world (ground at z = 0)
  - key: reference.root_quat_world_wxyz
    dtype: float32
    parts:
      - {source: robot.root_quat_world_wxyz, names: [w, x, y, z]}
    unit: "1"
    frame: world
    meaning: pelvis orientation in the Z-up world, unit quaternion, scalar first
modality:
  state:
    original_key: observation.state
    groups:
      left_leg: [0, 6]
      right_leg: [6, 12]
      waist: [12, 15]
      left_arm: [15, 22]
      right_arm: [22, 29]
    hand_groups: {left: left_hand, right: right_hand}
  action:
    - original_key: action
      part: 0
      groups:
        left_arm: [0, 7]
        right_arm: [7, 14]
      hand_groups: {left: left_hand, right: right_hand}
    - original_key: action
      part: 1
      groups: uwbc_fields
videos:
  - key: observation.images.head
    camera: head
    encoder: libx264
    pix_fmt: yuv420p
    gop: 2
    crf: 23
    preset: veryfast
    meaning: >-
      the head camera, RGB: the PICO headset camera video recorded with the capture, resampled to the dataset's
      frames (nearest source frame to each frame's time), or, for an episode without one, the view rendered from
      the G1 head camera mount along the motion (wbdata publish --render-cameras; info.source says which)
  - key: observation.images.left_wrist
    camera: left_wrist
    encoder: libx264
    pix_fmt: yuv420p
    gop: 2
    crf: 23
    preset: veryfast
    meaning: >-
      the left wrist camera, RGB, rendered from the G1 left wrist camera mount along the motion (wbdata publish
      --render-cameras; no capture records it)
  - key: observation.images.right_wrist
    camera: right_wrist
    encoder: libx264
    pix_fmt: yuv420p
    gop: 2
    crf: 23
    preset: veryfast
    meaning: >-
      the right wrist camera, RGB, rendered from the G1 right wrist camera mount along the motion (wbdata publish
      --render-cameras; no capture records it)
