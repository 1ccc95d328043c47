"""Robot-view video: what the G1's head and wrist cameras would see along a robot motion, rendered with MuJoCo.

- ``rig``: camera rigs as data (mounts and D435i intrinsics, ``schemas/render/rigs/``).
- ``scene``: the scene as data (ground, lights, props, an object track; ``schemas/render/scenes/``).
- ``paths``: which file a rig or scene reference (packaged name or path) names.
- ``backend``: the offscreen GL platform (EGL on a GPU or EGL-Mesa in software, OSMesa), chosen before MuJoCo's GL.
- ``poses``: camera world poses from our forward kinematics.
- ``renderer``: :class:`~wbdata.render.renderer.RobotViewRenderer`, frames streamed per camera.
- ``video``: the frames encoded to mp4 per camera, as the recorded PICO video is.
- ``episode``: one motion to ``OUT_DIR/<camera>.mp4`` (``wbdata.api.render``).
- ``errors``: RenderError, RenderBackendError.

Import the modules explicitly; this package imports nothing (``backend.configure`` must run before MuJoCo's GL).
"""
