# The scene robot views are rendered in (wbdata/render/scene.py): ground, sky, lights, props, and the shape of a
# capture's tracked object. Loaded and validated by wbdata/render/scene.py; an error names this file and the bad key
# (e.g. props[table].size_m). Swap scenes with `wbdata render --scene PATH`. Props are visual only (they never touch
# the motion: the robot is posed, not simulated).
#
# Keys
#   name               scene id.
#   quality            multisamples: MSAA samples of the offscreen buffer (0 = none; each sample costs software
#                      rendering time); shadow_map_px: shadow map size (0 = no shadows); shadow_extent_m: half-size
#                      of a directional light's shadow map around the light, m (larger: coarser shadows; beyond it
#                      nothing casts a shadow, so a light that casts shadows should follow the robot).
#   sky                skybox gradient, rgb_top -> rgb_bottom (0..1).
#   headlight          MuJoCo's light at the camera: ambient, diffuse, specular (0..1 RGB); lights the whole view
#                      evenly so nothing is black where the scene lights do not reach.
#   ground             the plane z = 0: size_m [x, y] full extents, a checker texture of square cells cell_m wide
#                      in rgb1 / rgb2 (0..1), and reflectance (0..1) of its material.
#   lights[]           name; type directional | spot; pos_m (world, m; a directional light's position only matters
#                      for its shadow map); dir (world direction it shines in, need not be unit); diffuse / specular
#                      (0..1 RGB); castshadow; follow: world (fixed) or robot (keeps its offset from the robot's
#                      centre of mass, so its shadows stay around the robot wherever the motion goes).
#   props[]            name; type box (size_m: full edge lengths x y z) | cylinder (size_m: [radius, full height]) |
#                      sphere (size_m: [radius]); frame: world (pos_m / quat_wxyz in the world) or motion_start (in
#                      the motion's start frame: the first frame's pelvis projected on the ground, x = its heading,
#                      z up; so a table "0.9 m ahead" is ahead of every capture's start); pos_m: the prop's centre,
#                      m; quat_wxyz; rgba (0..1).
#   tracked_object     the shape drawn for a capture's object pose track (a track file given to the renderer:
#                      wbdata render --object-track, see scene.load_object_track); type / size_m / rgba as props.
schema: wbdata.render_scene
version: 1
name: default
quality:
  multisamples: 4
  shadow_map_px: 1024
  shadow_extent_m: 4.0
sky:
  rgb_top: [0.55, 0.68, 0.85]
  rgb_bottom: [0.92, 0.94, 0.96]
headlight:
  ambient: [0.25, 0.25, 0.25]
  diffuse: [0.35, 0.35, 0.35]
  specular: [0.0, 0.0, 0.0]
ground:
  size_m: [40.0, 40.0]
  cell_m: 0.5
  rgb1: [0.78, 0.78, 0.76]
  rgb2: [0.42, 0.44, 0.46]
  reflectance: 0.05
lights:
  - name: sun
    type: directional
    pos_m: [0.0, 0.0, 6.0]
    dir: [-0.4, 0.25, -1.0]
    diffuse: [0.6, 0.6, 0.58]
    specular: [0.15, 0.15, 0.15]
    castshadow: false  # MuJoCo's shadow maps show acne on the hand meshes a wrist camera sees up close
    follow: robot
  - name: fill
    type: directional
    pos_m: [0.0, 0.0, 6.0]
    dir: [0.5, -0.6, -0.7]
    diffuse: [0.2, 0.2, 0.22]
    specular: [0.0, 0.0, 0.0]
    castshadow: false
    follow: world
props:
  - name: table
    type: box
    frame: motion_start
    size_m: [0.6, 1.2, 0.74]
    pos_m: [1.2, 0.0, 0.37]
    quat_wxyz: [1.0, 0.0, 0.0, 0.0]
    rgba: [0.55, 0.38, 0.24, 1.0]
  - name: box_red
    type: box
    frame: motion_start
    size_m: [0.12, 0.12, 0.12]
    pos_m: [1.05, 0.25, 0.80]
    quat_wxyz: [0.9659258262890683, 0.0, 0.0, 0.25881904510252074]
    rgba: [0.85, 0.2, 0.15, 1.0]
  - name: can_blue
    type: cylinder
    frame: motion_start
    size_m: [0.035, 0.12]
    pos_m: [1.0, -0.2, 0.80]
    quat_wxyz: [1.0, 0.0, 0.0, 0.0]
    rgba: [0.15, 0.35, 0.85, 1.0]
  - name: crate_left
    type: box
    frame: motion_start
    size_m: [0.4, 0.4, 0.4]
    pos_m: [0.3, 1.5, 0.2]
    quat_wxyz: [0.9238795325112867, 0.0, 0.0, 0.3826834323650898]
    rgba: [0.3, 0.6, 0.3, 1.0]
  - name: crate_right
    type: box
    frame: motion_start
    size_m: [0.5, 0.3, 0.3]
    pos_m: [-0.5, -1.6, 0.15]
    quat_wxyz: [1.0, 0.0, 0.0, 0.0]
    rgba: [0.9, 0.75, 0.2, 1.0]
tracked_object:
  type: box
  size_m: [0.08, 0.08, 0.16]
  rgba: [0.95, 0.5, 0.1, 1.0]
