# The batch contract between the data side (model/data/) and the model (model/wam.py): which published features
# make each batch entry. Loaded with wbdata.schema.load_contract as model/data/samples.py BatchSpec.
#
# state_features   the observation at the conditioning frame t, concatenated in this order into `state`
#                  (normalised); the model pads/projects it to config.state_dim_max.
# manipulation     the manipulation stream (feature, its per-component validity feature): `manipulation`
#                  (H, D_m) over the horizon, `manipulation_mask` = valid AND NOT is_pad.
# uwbc             the UWBC stream: `uwbc` (H, 56) of the target profile (wbdata.dataset uwbc_for_profile),
#                  `uwbc_mask` = the profile's capability mask AND per-frame validity AND NOT is_pad.
# gate             g_t (feature, its validity feature): 0 where invalid, clipped into [0, 1].
# normalization    how a normalisable component is scaled from meta/stats.json:
#                  mean_std: (x - mean) / std;  min_max: 2 (x - min) / (max - min) - 1 (DreamZero's [-1, 1]).
#                  Components the statistics mark not normalisable (binary, categorical, unassigned, no valid
#                  frame) are passed through unchanged; a scale below min_scale (a constant component) is
#                  replaced by 1, so the component is only shifted.
# action_start_offset  frame offset of the first horizon step (0: the chunk starts at the conditioning frame t,
#                  LeRobot's usual delta_timestamps [0, 1/fps, ...]).
schema: wbdata.model.batch
version: 1
state_features:
  - observation.state
  - observation.joint_vel_rad_s
  - observation.imu_gravity_pelvis
  - observation.imu_ang_vel_pelvis_rad_s
  - observation.odometry_heading_episode
  - observation.odometry_pelvis_xy_episode_m
manipulation:
  feature: action.manipulation
  valid: label.manipulation_valid
uwbc:
  feature: action.uwbc
  valid: label.uwbc_valid
gate:
  feature: label.gate
  valid: label.gate_valid
normalization:
  mode: mean_std
  min_scale: 1.0e-6
action_start_offset: 0
