# Camera rig of the Unitree G1 for robot-view rendering (wbdata/render/rig.py): one head and two wrist Intel
# RealSense D435i RGB cameras, as the robot of the paper carries them. Loaded and validated by wbdata/render/rig.py;
# an error names this file and the bad key (e.g. cameras[left_wrist].mount.quat_wxyz). Swap rigs with
# `wbdata render --rig PATH` (or RobotViewRenderer(rig=load_rig(PATH))).
#
# Keys
#   name / robot       rig id; the robot description it is for (schemas/robots/unitree_g1.yaml `robot`).
#   default_size_px    [width, height] of the rendered images when the caller gives no size.
#   sensors            sensor models by name. Intrinsics are pinhole, OpenCV convention (pixel centres at integer
#                      coordinates, u right, v down) at the sensor's native resolution: native_size_px [w, h],
#                      fx_px, fy_px, cx_px, cy_px; fov_deg [horizontal, vertical] as the datasheet states it (checked
#                      against fx/fy within fov_tolerance_deg). A render at another size scales the native image
#                      uniformly to cover it and crops the centre (square pixels stay square; 224x224 is the
#                      centre square of the 16:9 sensor), see rig.CameraIntrinsics.scaled.
#   cameras[]          name (the video's camera name: observation.images.<name>); sensor (a key of sensors);
#                      mount: parent (a link or frame of the robot description), xyz_m and quat_wxyz: the camera
#                      frame in the parent frame. Camera frame = MuJoCo's / OpenGL's: x right, y up in the image,
#                      the camera looks along -z. meaning: what the view shows.
#
# Sources
#   D435i RGB sensor: Intel RealSense D400 series product datasheet, RGB sensor 1920x1080, FOV (H x V) 69 x 42 deg
#   (+-1 deg). These are nominal intrinsics derived from that FOV
#   (fx = fy = 960 / tan(34.5 deg) = 1396.8 px, principal point at the image centre), not a particular unit's
#   calibration: for a real robot put its librealsense rs2_intrinsics (fx, fy, ppx, ppy) here.
#   Head mount: the official G1 URDF's `d435_link` (unitreerobotics/unitree_ros robots/g1_description,
#   g1_29dof_rev_1_0.urdf, joint d435_joint: parent torso_link, xyz 0.0576235 0.01753 0.42987, rpy 0 0.8307767 0,
#   i.e. pitched 47.6 deg down), present in our description as the frame d435_link. That frame follows the ROS camera
#   body convention (x forward along the optical axis, y left, z up), so the camera frame is the d435_link frame
#   rotated to x_cam = -y, y_cam = +z, z_cam = -x: quat_wxyz [0.5, 0.5, -0.5, -0.5], no offset (the URDF does not
#   say where on the D435i d435_link sits; the RGB imager is within ~2 cm of any choice).
#   Wrist mounts: the official description has no wrist camera frame, so the mount is ours. With every joint at
#   zero the wrist_yaw_link frames are world-aligned with the forearm along +x, the Dex3 index finger on the +z
#   side, the thumb and the palm facing the body's midline. The camera sits above the wrist on the index side
#   (+z, 0.06 m off the wrist axis, clear of the rubber hand and of the Dex3 index finger), at the wrist_yaw_link
#   origin (behind the palm), looking along the fingers (+x) pitched 20 deg down toward the hand, image up = away
#   from the hand: the fingertips sit at the bottom of the image and the workspace ahead of the hand fills the rest.
#   It is on wrist_yaw_link (not the hand's palm link) so one rig serves the rubber hands and the Dex3 hands; the
#   mount is symmetric about the wrist's x-z plane, so left and right use the same pose.
#   x_cam = [0, -1, 0], y_cam = [sin20, 0, cos20], z_cam = [-cos20, 0, sin20] -> quat_wxyz below.
schema: wbdata.render_rig
version: 1
name: g1_d435i
robot: g1_29dof_rev_1_0
default_size_px: [320, 176]
sensors:
  d435i_rgb:
    native_size_px: [1920, 1080]
    fx_px: 1396.8
    fy_px: 1396.8
    cx_px: 959.5
    cy_px: 539.5
    fov_deg: [69.0, 42.0]
    fov_tolerance_deg: 1.0
cameras:
  - name: head
    sensor: d435i_rgb
    mount:
      parent: d435_link
      xyz_m: [0.0, 0.0, 0.0]
      quat_wxyz: [0.5, 0.5, -0.5, -0.5]
    meaning: head D435i RGB (official G1 d435_link, 47.6 deg down from the torso's forward axis), rendered
  - name: left_wrist
    sensor: d435i_rgb
    mount:
      parent: left_wrist_yaw_link
      xyz_m: [0.0, 0.0, 0.06]
      quat_wxyz: [0.5792279653395691, 0.40557978767263886, -0.40557978767263886, -0.5792279653395692]
    meaning: left wrist D435i RGB above the wrist looking along the fingers, rendered
  - name: right_wrist
    sensor: d435i_rgb
    mount:
      parent: right_wrist_yaw_link
      xyz_m: [0.0, 0.0, 0.06]
      quat_wxyz: [0.5792279653395691, 0.40557978767263886, -0.40557978767263886, -0.5792279653395692]
    meaning: right wrist D435i RGB above the wrist looking along the fingers, rendered
