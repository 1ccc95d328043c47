# Quality report of a retargeted clip (wbdata/retarget/quality.py): how the metrics are measured, and the thresholds
# that flag a clip ok / suspect / reject. Loaded and validated by quality.py: an error names this file and the bad key.
# A caller may override any key per call (params={"measure": {...}, "thresholds": {...}}).
# Units are in the key names: _m metres, _m_s metres per second, _rad radians, _rad_s3 rad/s^3.
schema: wbdata.retarget_quality
version: 1

measure:
  # A frame "hits" a joint limit when any joint is within this of its lower or upper position limit (URDF), rad.
  joint_limit_epsilon_rad: 0.01
  # A checked frame self-penetrates when two non-adjacent bodies overlap deeper than this, m. MuJoCo collides the
  # convex hulls of the collision meshes, which overstate concave parts by a few millimetres: 1 cm is a real overlap.
  # Without the official meshes the embedded convex hulls are checked: they enclose the official hulls (an overlap is
  # never missed) and read at most ~4 mm deeper (median 1 mm; schemas/robots/unitree_g1_collision_hulls.npz).
  self_penetration_depth_m: 0.01
  # Check every k-th frame for self-collision (1 = every frame; a G1 frame costs ~25-70 us).
  self_collision_stride: 1

# metric: {suspect: x, reject: y}: a clip whose metric is ABOVE x is suspect, above y rejected (x <= y). Metric names
# are the keys of QualityReport.metrics(); a metric that could not be measured (e.g. no contact frames) flags nothing.
# Metrics without an entry here are reported but never flag a clip.
# Reference figures (wbdata retarget of the two packaged/shared clips, placo IK, meshes on): CMU 01_01 (jumps, 120 fps):
# keypoint pos err mean 0.034 / max 0.059 m, ori mean 0.14 rad, skating p95 0.076 m/s, planted penetration max 7 mm,
# any-frame penetration 0.045 m (the BVH's first frame is a rest pose), self-penetration 4.8 % of frames (wrist into
# hip, 3.9 cm deep), limit hits 7.6 %, jerk 504 rad/s^3; PICO sample (walk, bend-pick, 50 fps): self-penetration 9.8 %
# (upper arm against hip, 1.6 cm), limit hits 15 % (waist pitch while bending), jerk 111 rad/s^3.
thresholds:
  # Scaled human keypoints vs the robot frames (per-frame mean over the position targets; statistics over frames).
  keypoint_pos_err_m.mean: {suspect: 0.06, reject: 0.12}
  keypoint_pos_err_m.max: {suspect: 0.20, reject: 0.40}
  # Orientation targets (per-frame mean over the orientation targets).
  keypoint_ori_err_rad.mean: {suspect: 0.35, reject: 0.70}
  # Horizontal speed of the robot's soles while the human foot is planted, m/s.
  foot_skating_m_s.p95: {suspect: 0.10, reject: 0.30}
  # Lowest sole point below z = 0 (any frame) and above z = 0 while planted, m.
  ground_penetration_any_frame_max_m: {suspect: 0.02, reject: 0.05}
  ground_float_m.p95: {suspect: 0.03, reject: 0.08}
  # Fraction of checked frames with a self-penetration deeper than measure.self_penetration_depth_m.
  # Any self-penetration makes a clip suspect; a quarter of the frames, or a deep one, rejects it.
  self_penetration_fraction: {suspect: 0.0, reject: 0.25}
  self_penetration_max_depth_m: {suspect: 0.02, reject: 0.06}
  # Fraction of frames with a joint within measure.joint_limit_epsilon_rad of a limit.
  joint_limit_hit_fraction: {suspect: 0.30, reject: 0.80}
  # Mean |d^3 q / dt^3| over frames and joints, rad/s^3. Retargeted human motion: ~100 (walking) to ~500 (jumps);
  # white jitter of sigma rad per frame adds ~3.6 sigma fps^3 (1 mrad at 120 fps: ~6000; at 30 fps: ~100).
  jitter_mean_abs_jerk_rad_s3: {suspect: 1000.0, reject: 5000.0}
  # Fraction of frames whose IK did not converge.
  ik_nonconverged_fraction: {suspect: 0.02, reject: 0.10}
