# Sanity bounds of the robot-motion readers (wbdata/capture/robot_files/: BeyondMimic/holosoma npz, GMR pkl,
# robot CSV). Every value is checked at load; an error names this file and the key.
schema: wbdata.robot_files
version: 1
root_body:
  # Root link of the G1. BeyondMimic npz files with (T, 29) joint_pos give the root pose as this body's row of
  # body_pos_w / body_quat_w (the first body when the file has no body_names).
  name: pelvis
  # holosoma npz files with (T, 36) joint_pos carry the root twice (joint_pos[:, 0:3] and the body's row of
  # body_pos_w); the two must agree within this, m, or the layout was misread.
  agreement_m: 1.0e-3
root_quaternion:
  # Root quaternions whose norm is within this of 1 are renormalised (float32 files, CSVs written with few
  # digits). Farther off (zero, unset, garbage) -> the capture is rejected, naming the frame.
  renormalise_within: 0.01
  # A renormalisation is recorded as a repair only when some |norm - 1| exceeds this (float32 noise is ~1e-7).
  report_above: 1.0e-4
joint_positions:
  # No G1 joint turns more than a full turn: |q| above this (rad) means the file is in degrees.
  # Values outside the G1 limits but below this are kept as they are (the labeller reports the ranges).
  max_abs_rad: 6.283185307179586
