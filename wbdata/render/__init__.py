"""Robot-view video: what the G1's head and wrist cameras would see along a robot motion, rendered with MuJoCo.

- ``rig``: camera rigs as data (mounts and D435i intrinsics, ``schemas/render/rigs/``).
- ``scene``: the scene as data (ground, lights, props, an object track; ``schemas/render/scenes/``).
- ``backend``: the offscreen GL platform (EGL on a GPU or EGL-Mesa in software, OSMesa), chosen before MuJoCo's GL.
- ``poses``: camera world poses from our forward kinematics.
- ``renderer``: :class:`~wbdata.render.renderer.RobotViewRenderer`, frames streamed per camera.
- ``video``: the frames encoded to mp4 per camera, as the recorded PICO video is.

Import the modules explicitly; this package imports nothing (``backend.configure`` must run before MuJoCo's GL).
"""
