# The PICO / XRoboToolkit recorded-file contract (wbdata/capture/pico/format.py). Every value is checked at load; an
# error names this file and the key.
#
# File (XRoboToolkit Unity client, trackingData_YYYYMMDD_HHMMSS.txt): JSON lines. Line 1 is a header
# {notice, timeStampNs, cameraExtrinsics, cameraIntrinsics}; every later line is one frame
# {predictTime, appState, Head{pose,status}, Controller{left,right}, Hand{leftHand,rightHand}, Body{joints} |
#  Motion{joints,len}, timeStampNs, Input}. Poses are strings "x,y,z,qx,qy,qz,qw" (metres, scalar-last).
schema: wbdata.pico_format
version: 1
# World convention of every pose in the stream (schemas/capture/frames.yaml): right-handed, Y up, +Z back;
# body joint frames in T-pose +X right, +Y up, +Z back.
world_convention: openxr
# Body-mode joints, in this skeleton's order (schemas/skeletons/).
body_skeleton: smpl24
# Hand joints per hand (leftHand, rightHand), in this skeleton's order.
hand_skeleton: hand26
# Numbers in one pose string.
values_per_pose: 7
# Top-level timeStampNs: this many seconds per unit.
timestamp_unit_s: 1.0e-9
# Head.status bits that must all be set for a tracked headset (PxrSensorState2: 1 orientation, 2 position).
head_status_tracked_mask: 3
# Pose quaternions whose norm is within this of 1 are renormalised (the stream writes float32; files may be
# rounded); farther off is an error naming the line and field.
quat_norm_tolerance: 0.01
units:
  # Median over frames of the largest joint distance from the pelvis (an adult: ~0.8-1.0 m). Outside the metre
  # range the capture is rejected; the message names the unit the values look like.
  metres: [0.25, 2.5]
  centimetres: [25.0, 250.0]
  millimetres: [250.0, 2500.0]
handedness:
  # Fraction of usable frames whose Left_Hip lies on the subject's left (subject forward from the feet, up = world
  # z) below which the capture is rejected as mirrored.
  min_agreement: 0.5
  # Frames whose horizontal foot vector (ankle -> foot, both feet summed) is shorter than this are not used, m.
  min_foot_vector_m: 0.03
video:
  # Video beside "<stem>.txt", first match wins. {stem}: the txt stem. {stamp}: the YYYYMMDD_HHMMSS of a
  # trackingData_<stamp>.txt name (the Unity client writes its video as CameraRecord_<stamp>.mp4).
  candidates: ["{stem}.mp4", "{stem}.MP4", "CameraRecord_{stamp}.mp4"]
devices:
  head: head
  left_controller: left_controller
  right_controller: right_controller
  # Motion-mode trackers: this prefix + the tracker serial number ("sn").
  tracker_prefix: tracker_
