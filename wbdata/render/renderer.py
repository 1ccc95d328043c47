"""Robot-view video: what a rig's cameras see along a RobotMotion, rendered offscreen with MuJoCo.

The MuJoCo model is the robot's (``wbdata.robot.mjcf.build_spec``: official meshes when ``official_dir`` or
``$WBDATA_ROBOTS`` is set, the embedded primitive geometry otherwise) plus the rig's cameras on their parent
bodies and the scene (``wbdata.render.scene``). The robot is posed, not simulated: per frame qpos = [root xyz, root
quat wxyz, actuated joints] (the mjcf layout), then ``mj_kinematics`` + ``mj_camlight``, then one render per camera.

Cameras use MuJoCo's intrinsic camera model (``sensorsize`` / ``focal`` / ``principal`` in pixel units), so the
image is the pinhole projection of :meth:`wbdata.render.rig.CameraIntrinsics.project` at the output size.

Streaming: :meth:`RobotViewRenderer.render` yields one frame's images at a time; nothing holds an episode.

We drive MuJoCo's ``mjv`` / ``mjr`` calls ourselves rather than through ``mujoco.Renderer``, because that class takes
its GL platform from ``MUJOCO_GL`` as it was when mujoco was first imported, and the platform here is chosen at run
time (``wbdata.render.backend``); it also renders one camera per scene update, which is all we need.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from wbdata.motion import RobotMotion
from wbdata.render import backend
from wbdata.render.errors import RenderError
from wbdata.render.poses import camera_pose_world as fk_camera_pose_world
from wbdata.render.poses import robot_for
from wbdata.render.rig import CameraIntrinsics, LoadedRig, Rig, check_rig_for, load_rig
from wbdata.render.scene import PREFIX, TRACKED_OBJECT, ObjectTrack, Scene, add_scene, load_scene, place_props
from wbdata.robot.description import Origin, RobotDescription
from wbdata.robot.mjcf import build_spec
from wbdata.robot.resample import resample_robot_motion
from wbdata.robot.urdf import resolve_mesh_dir
from wbdata.rotations import matrix_to_quat_wxyz, quat_multiply_wxyz

#: geom groups of the rendered model (set after compiling; rendering never simulates, so groups are free to use):
#: the robot geoms drawn, the scene's geoms, and the robot geoms not drawn (collision duplicates of visual meshes).
SHOWN_GROUP, SCENE_GROUP, HIDDEN_GROUP = 1, 2, 5
#: Near and far clipping planes, m (a wrist camera sees its own fingers a few cm away).
ZNEAR_M, ZFAR_M = 0.01, 60.0
#: Camera names in the MuJoCo model: ``cam_<rig camera name>``.
CAMERA_PREFIX = "cam_"


@dataclass(frozen=True)
class RenderInfo:
    """What a renderer runs on and with (JSON-able provenance via :meth:`as_dict`)."""

    gl: backend.GLInfo
    rig: str
    rig_path: str
    scene: str
    width_px: int
    height_px: int
    robot_meshes: bool

    def as_dict(self) -> dict[str, Any]:
        return {
            "gl_platform": self.gl.platform,
            "gl_renderer": self.gl.renderer,
            "software": self.gl.software,
            "rig": self.rig,
            "rig_path": self.rig_path,
            "scene": self.scene,
            "width_px": self.width_px,
            "height_px": self.height_px,
            "robot_meshes": self.robot_meshes,
        }


def _mount_body(spec: mujoco.MjSpec, description: RobotDescription, parent: str) -> tuple[Any, Origin | None]:
    """The spec body a camera on frame ``parent`` goes on, and the frame's pose in that body (None = identity)."""
    body = spec.body(parent)
    if body is not None:
        return body, None
    for frame in description.extra_frames:
        if frame.name == parent:
            return spec.body(frame.parent), frame.origin
    raise RenderError(f"frame '{parent}' is not a body or frame of robot '{description.robot}'")


def add_camera(
    spec: mujoco.MjSpec, description: RobotDescription, rig: Rig, name: str, intrinsics: CameraIntrinsics
) -> None:
    """Add rig camera ``name`` to ``spec`` as ``cam_<name>`` on its parent body, with ``intrinsics``."""
    mount = rig.camera(name).mount
    body, frame = _mount_body(spec, description, mount.parent)
    pos, quat = np.asarray(mount.xyz_m, dtype=np.float64), np.asarray(mount.quat_wxyz, dtype=np.float64)
    if frame is not None:
        rot = frame.rotation_matrix()
        pos = np.asarray(frame.xyz_m) + rot @ pos
        quat = quat_multiply_wxyz(matrix_to_quat_wxyz(rot), quat)
    w, h = intrinsics.width_px, intrinsics.height_px
    camera = body.add_camera(name=CAMERA_PREFIX + name, pos=list(pos), quat=list(quat))
    # MuJoCo's intrinsic model with lengths in pixels: u = W/2 + fx x/z - principal_x (continuous coordinates).
    camera.resolution = [w, h]
    camera.sensor_size = [float(w), float(h)]
    camera.focal_length = [intrinsics.fx_px, intrinsics.fy_px]
    camera.principal_length = [w / 2 - 0.5 - intrinsics.cx_px, h / 2 - 0.5 - intrinsics.cy_px]


class _View:
    """One compiled model (a robot description + rig + scene) with its data and GPU-side context."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        self.model = model
        self.data = mujoco.MjData(model)
        self.scene = mujoco.MjvScene(model, maxgeom=4000)
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = 0
        self.option.geomgroup[SHOWN_GROUP] = self.option.geomgroup[SCENE_GROUP] = 1
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.rect = mujoco.MjrRect(0, 0, width, height)

    def render(self, camera_id: int, out: np.ndarray) -> np.ndarray:
        self.camera.fixedcamid = camera_id
        mujoco.mjv_updateScene(
            self.model, self.data, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL, self.scene
        )
        mujoco.mjr_render(self.rect, self.scene, self.context)
        mujoco.mjr_readPixels(out, None, self.rect, self.context)
        return out

    def free(self) -> None:
        self.context.free()


class RobotViewRenderer:
    """Renders a rig's cameras along robot motions (one GL context; models built once per robot description; use
    it from one thread).

    Args:
        rig: a rig (:func:`wbdata.render.rig.load_rig` result, or a path; None: the packaged G1 D435i rig).
        scene: a scene (or a path; None: the packaged default scene).
        width, height: output image size, px (None: the rig's ``default_size_px``).
        official_dir: the official robot directory for meshes (None reads ``$WBDATA_ROBOTS``; without one, the
            embedded primitive geometry).

    Raises:
        RenderBackendError: no offscreen GL platform. SchemaError: a bad rig or scene file.
    """

    def __init__(
        self,
        rig: LoadedRig | str | Path | None = None,
        scene: Scene | str | Path | None = None,
        width: int | None = None,
        height: int | None = None,
        official_dir: str | Path | None = None,
    ):
        self._gl_context: Any = None
        self._views: dict[tuple[str, bool], _View] = {}
        self.loaded_rig = rig if isinstance(rig, LoadedRig) else load_rig(rig)
        self.rig = self.loaded_rig.rig
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        default_w, default_h = self.rig.default_size_px
        self.width, self.height = int(width or default_w), int(height or default_h)
        if self.width < 2 or self.height < 2 or self.width % 2 or self.height % 2:
            raise RenderError(f"image size {self.width}x{self.height}: width and height must be even and >= 2")
        self.official_dir = official_dir
        self.mesh_dir = resolve_mesh_dir(official_dir)
        self._gl_context, gl_info = backend.gl_context(self.width, self.height)
        self.info = RenderInfo(
            gl_info,
            self.rig.name,
            str(self.loaded_rig.path),
            self.scene.name,
            self.width,
            self.height,
            self.mesh_dir is not None,
        )

    @property
    def camera_names(self) -> tuple[str, ...]:
        return self.rig.camera_names

    def intrinsics(self, camera: str) -> CameraIntrinsics:
        """The pinhole intrinsics of ``camera`` at this renderer's output size."""
        return self.rig.intrinsics(camera, self.width, self.height)

    def build_spec(self, description: RobotDescription, *, tracked_object: bool = False) -> mujoco.MjSpec:
        """The robot's MjSpec with the rig's cameras and the scene added (what :meth:`render` compiles)."""
        check_rig_for(self.loaded_rig, description)
        spec = build_spec(description, official_dir=self.official_dir)
        if self.mesh_dir is not None:
            # The collision meshes duplicate the visual ones and are never drawn; without them MuJoCo computes no
            # convex hulls at compile time (1.1 s -> 0.13 s for the G1).
            for geom in list(spec.geoms):
                if geom.type == mujoco.mjtGeom.mjGEOM_MESH and geom.contype != 0:
                    spec.delete(geom)
        spec.visual.global_.offwidth, spec.visual.global_.offheight = self.width, self.height
        spec.stat.extent = 1.0  # so the clipping planes below are in metres
        spec.visual.map.znear, spec.visual.map.zfar = ZNEAR_M, ZFAR_M
        for name in self.rig.camera_names:
            add_camera(spec, description, self.rig, name, self.intrinsics(name))
        add_scene(spec, self.scene, tracked_object=tracked_object)
        return spec

    def _view(self, description: RobotDescription, tracked_object: bool) -> _View:
        key = (description.robot, tracked_object)
        if key not in self._views:
            model = self.build_spec(description, tracked_object=tracked_object).compile()
            scene_body = np.array([model.body(i).name.startswith(PREFIX) for i in range(model.nbody)])
            is_scene = scene_body[model.geom_bodyid] | (model.geom_bodyid == 0)
            # With the official meshes the robot is drawn by its visual meshes and its remaining collision
            # primitives (inside those meshes) are hidden; without them every robot geom is drawn.
            visual_meshes = (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH) & (model.geom_contype == 0)
            robot_shown = visual_meshes if visual_meshes[~is_scene].any() else np.ones(model.ngeom, dtype=bool)
            model.geom_group[:] = np.where(is_scene, SCENE_GROUP, np.where(robot_shown, SHOWN_GROUP, HIDDEN_GROUP))
            self._gl_context.make_current()
            self._views[key] = _View(model, self.width, self.height)
        return self._views[key]

    def check_cameras(self, cameras: Sequence[str] | None) -> tuple[str, ...]:
        """The camera names to render (None: all of the rig's); raises RenderError for a name the rig lacks."""
        names = tuple(cameras) if cameras is not None else self.rig.camera_names
        unknown = [c for c in names if c not in self.rig.camera_names]
        if unknown or not names:
            raise RenderError(
                f"unknown camera {unknown[0]!r} (rig '{self.rig.name}' has {', '.join(self.rig.camera_names)})"
                if unknown
                else "no camera to render"
            )
        return names

    def _frames(self, motion: RobotMotion, object_track: ObjectTrack | None, where: str) -> Iterator[tuple[_View, int]]:
        """Pose the model at every frame of ``motion``: yields (view, frame index) with the data posed."""
        description, q = robot_for(motion)
        view = self._view(description, object_track is not None)
        model, data = view.model, view.data
        place_props(model, data, self.scene, motion)
        track = None
        if object_track is not None:
            track = object_track.at_rate(motion.fps, motion.num_frames, where)
            mocap = model.body(TRACKED_OBJECT).mocapid[0]
        qpos = np.concatenate([motion.root_pos_world_m, motion.root_quat_world_wxyz, q], axis=1)
        for t in range(motion.num_frames):
            data.qpos[:] = qpos[t]
            if track is not None:
                data.mocap_pos[mocap], data.mocap_quat[mocap] = track[0][t], track[1][t]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            yield view, t

    def render(
        self,
        motion: RobotMotion,
        cameras: Sequence[str] | None = None,
        fps: float | None = None,
        *,
        object_track: ObjectTrack | None = None,
        where: str = "motion",
    ) -> Iterator[dict[str, np.ndarray]]:
        """Per frame, {camera name: (H, W, 3) uint8 RGB image}, one frame at a time.

        Args:
            motion: the robot motion (its frame t at t / fps).
            cameras: rig camera names (None: all of the rig's).
            fps: output rate, Hz (None: the motion's own); resampled with ``wbdata.robot.resample``.
            object_track: an object's pose track drawn with the scene's ``tracked_object`` shape.
            where: how errors name the motion (its file).

        Raises:
            RenderError: an unknown camera, an object track shorter than the motion.
        """
        names = self.check_cameras(cameras)
        if fps is not None:
            motion = resample_robot_motion(motion, fps)
        for view, _ in self._frames(motion, object_track, where):
            self._gl_context.make_current()  # per frame: another renderer may have drawn since the last one
            images = {}
            for name in names:
                rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
                view.render(view.model.camera(CAMERA_PREFIX + name).id, rgb)
                images[name] = np.ascontiguousarray(rgb[::-1])  # OpenGL's rows run bottom-up
            yield images

    def mujoco_camera_pose_world(self, motion: RobotMotion, camera: str) -> tuple[np.ndarray, np.ndarray]:
        """((T, 3) m, (T, 4) wxyz) the pose MuJoCo renders ``camera`` from at every frame of ``motion``."""
        (name,) = self.check_cameras([camera])
        pos, quat = [], []
        for view, _ in self._frames(motion, None, "motion"):
            cam = view.model.camera(CAMERA_PREFIX + name).id
            pos.append(view.data.cam_xpos[cam].copy())
            quat.append(matrix_to_quat_wxyz(view.data.cam_xmat[cam].reshape(3, 3)))
        return np.array(pos), np.array(quat)

    def camera_pose_world(self, motion: RobotMotion, camera: str) -> tuple[np.ndarray, np.ndarray]:
        """((T, 3) m, (T, 4) wxyz) the pose of ``camera`` from our forward kinematics (``wbdata.render.poses``)."""
        (name,) = self.check_cameras([camera])
        return fk_camera_pose_world(self.rig, motion, name)

    def close(self) -> None:
        """Free the GL resources (the renderer cannot render afterwards)."""
        if self._gl_context is None:
            return
        self._gl_context.make_current()
        for view in self._views.values():
            view.free()
        self._views.clear()
        self._gl_context.free()
        self._gl_context = None

    def __del__(self) -> None:
        # Free the MuJoCo contexts while our GL context is current, before it goes (a dropped renderer, e.g. the
        # process cache's previous one, would otherwise free them in any order).
        try:  # not contextlib.suppress: at interpreter exit module globals may already be gone
            self.close()
        except Exception:
            pass

    def __enter__(self) -> RobotViewRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["RenderInfo", "RobotViewRenderer", "add_camera"]
