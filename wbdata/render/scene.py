"""The scene robot views are rendered in, as data (``schemas/render/scenes/*.yaml``), added to a MuJoCo spec.

- :func:`load_scene`: the typed scene (sky, headlight, checker ground, lights, props, the tracked object's shape).
- :func:`add_scene`: those elements added to an ``MjSpec`` (the robot's, from ``wbdata.robot.mjcf.build_spec``).
  Props in the ``motion_start`` frame and the tracked object are mocap bodies, placed per motion or per frame
  without recompiling (:func:`start_frame`, :func:`place_props`).
- :func:`load_object_track`: an object's pose track from a file (our motion types carry no object), resampled to
  the render rate.

World: Z up, metres; quaternions wxyz; colours 0..1.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import mujoco
import numpy as np
import pydantic
from pydantic import Field, PositiveFloat

from wbdata.capture.resample import resample_uniform
from wbdata.io import load_npz_safe
from wbdata.motion import RobotMotion
from wbdata.render.errors import RenderError
from wbdata.render.paths import contract_path
from wbdata.rotations import (
    axis_rotation_matrix,
    heading_rad,
    matrix_to_quat_wxyz,
    quat_multiply_wxyz,
    quat_wxyz_to_matrix,
)
from wbdata.schema import Contract, load_contract

SCENE_KIND = "wbdata.render_scene"
#: The packaged scenes' folder and default scene (relative to ``schemas/``).
SCENES_FOLDER = "render/scenes"
DEFAULT_SCENE = "render/scenes/default.yaml"
#: Prefix of the MuJoCo names the scene adds (no clash with the robot's links).
PREFIX = "scene_"
#: Name of the tracked object's mocap body.
TRACKED_OBJECT = PREFIX + "tracked_object"

Unit = Annotated[float, Field(ge=0.0, le=1.0)]
RGB = Annotated[list[Unit], Field(min_length=3, max_length=3)]
RGBA = Annotated[list[Unit], Field(min_length=4, max_length=4)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z][A-Za-z0-9_]*$")]


class Sky(Contract):
    rgb_top: RGB
    rgb_bottom: RGB


class Quality(Contract):
    multisamples: Annotated[int, Field(ge=0, le=16)]
    shadow_map_px: Annotated[int, Field(ge=0, le=8192)]
    shadow_extent_m: PositiveFloat


class Headlight(Contract):
    ambient: RGB
    diffuse: RGB
    specular: RGB


class Ground(Contract):
    size_m: Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)]
    cell_m: PositiveFloat
    rgb1: RGB
    rgb2: RGB
    reflectance: Unit


class Light(Contract):
    name: Name
    type: Literal["directional", "spot"]
    pos_m: Vec3
    dir: Vec3
    diffuse: RGB
    specular: RGB
    castshadow: bool
    follow: Literal["world", "robot"]

    @pydantic.field_validator("dir")
    @classmethod
    def _nonzero(cls, d: list[float]) -> list[float]:
        if not any(d):
            raise ValueError("a light direction cannot be zero")
        return d


class Shape(Contract):
    """A primitive: box (size_m = full edges x y z), cylinder ([radius, full height]), sphere ([radius])."""

    type: Literal["box", "cylinder", "sphere"]
    size_m: Annotated[list[PositiveFloat], Field(min_length=1, max_length=3)]
    rgba: RGBA

    @pydantic.model_validator(mode="after")
    def _size(self) -> Shape:
        want = {"box": 3, "cylinder": 2, "sphere": 1}[self.type]
        if len(self.size_m) != want:
            raise ValueError(f"size_m of a {self.type} has {want} numbers, found {len(self.size_m)}")
        return self

    def mujoco_geom(self) -> tuple[mujoco.mjtGeom, list[float]]:
        """(geom type, MuJoCo size: half extents / radius, half height / radius)."""
        s = self.size_m
        if self.type == "box":
            return mujoco.mjtGeom.mjGEOM_BOX, [v / 2 for v in s]
        if self.type == "cylinder":
            return mujoco.mjtGeom.mjGEOM_CYLINDER, [s[0], s[1] / 2, 0.0]
        return mujoco.mjtGeom.mjGEOM_SPHERE, [s[0], 0.0, 0.0]


class Prop(Shape):
    name: Name
    frame: Literal["world", "motion_start"]
    pos_m: Vec3
    quat_wxyz: Annotated[list[float], Field(min_length=4, max_length=4)]

    @pydantic.field_validator("quat_wxyz")
    @classmethod
    def _unit(cls, quat: list[float]) -> list[float]:
        if abs(float(np.linalg.norm(quat)) - 1.0) > 1e-6:
            raise ValueError("not a unit quaternion")
        return quat


class Scene(Contract):
    """A scene file (``schema: wbdata.render_scene``); see the packaged ``schemas/render/scenes/default.yaml``."""

    name: Name
    quality: Quality
    sky: Sky
    headlight: Headlight
    ground: Ground
    lights: list[Light]
    props: list[Prop]
    tracked_object: Shape | None = None

    @pydantic.model_validator(mode="after")
    def _unique(self) -> Scene:
        names = [p.name for p in self.props] + [light.name for light in self.lights]
        if len(set(names)) != len(names):
            raise ValueError(f"prop and light names repeat: {names}")
        return self


def load_scene(path: str | Path | None = None) -> Scene:
    """The scene ``path`` names (a packaged name such as ``default``, a path absolute or relative to ``schemas/``;
    None: the packaged default scene; see :func:`wbdata.render.paths.contract_path`).

    Raises:
        SchemaError: a missing or malformed file (names it and the key).
    """
    return load_contract(Scene, scene_path(path), kind=SCENE_KIND)


def scene_path(path: str | Path | None) -> Path:
    """The file :func:`load_scene` reads for ``path``."""
    return contract_path(path, SCENES_FOLDER, DEFAULT_SCENE)


def _add_shape(body, shape: Shape, name: str) -> None:
    kind, size = shape.mujoco_geom()
    geom = body.add_geom(name=name, type=kind, size=size, rgba=list(shape.rgba))
    geom.contype = geom.conaffinity = 0  # visual only: the robot is posed, never simulated against props


def add_scene(spec: mujoco.MjSpec, scene: Scene, *, tracked_object: bool = False) -> None:
    """Add ``scene``'s sky, headlight, ground, lights and props (and the tracked object's body) to ``spec``."""
    spec.visual.quality.offsamples = scene.quality.multisamples
    spec.visual.quality.shadowsize = scene.quality.shadow_map_px
    # A directional light's shadow map covers +-shadowclip * stat.extent around the light; the renderer sets
    # stat.extent to 1 m (wbdata.render.renderer), so this is the half-size in metres.
    spec.visual.map.shadowclip = scene.quality.shadow_extent_m
    spec.visual.headlight.ambient = list(scene.headlight.ambient)
    spec.visual.headlight.diffuse = list(scene.headlight.diffuse)
    spec.visual.headlight.specular = list(scene.headlight.specular)
    spec.add_texture(
        name=PREFIX + "sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=list(scene.sky.rgb_top),
        rgb2=list(scene.sky.rgb_bottom),
        width=256,
        height=256,
    )
    g = scene.ground
    spec.add_texture(
        name=PREFIX + "checker",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=list(g.rgb1),
        rgb2=list(g.rgb2),
        width=256,
        height=256,
    )
    material = spec.add_material(name=PREFIX + "ground", reflectance=g.reflectance, texuniform=True)
    # texuniform: texrepeat counts texture repeats per metre; one texture = 2 x 2 checker cells.
    material.texrepeat = [1.0 / (2 * g.cell_m)] * 2
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = PREFIX + "checker"
    ground = spec.worldbody.add_geom(
        name=PREFIX + "ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[g.size_m[0] / 2, g.size_m[1] / 2, 0.1]
    )
    ground.material = PREFIX + "ground"
    ground.contype = ground.conaffinity = 0
    for light in scene.lights:
        added = spec.worldbody.add_light(
            name=PREFIX + light.name,
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
            if light.type == "directional"
            else mujoco.mjtLightType.mjLIGHT_SPOT,
            pos=list(light.pos_m),
            dir=list(np.asarray(light.dir) / np.linalg.norm(light.dir)),
            diffuse=list(light.diffuse),
            specular=list(light.specular),
            castshadow=light.castshadow,
        )
        if light.follow == "robot":  # keeps its offset from the robot's centre of mass (props are massless)
            added.mode = mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    for prop in scene.props:
        if prop.frame == "world":
            body = spec.worldbody.add_body(name=PREFIX + prop.name, pos=list(prop.pos_m), quat=list(prop.quat_wxyz))
        else:
            body = spec.worldbody.add_body(name=PREFIX + prop.name, mocap=True)
        _add_shape(body, prop, PREFIX + prop.name)
    if tracked_object:
        if scene.tracked_object is None:
            raise RenderError(f"scene '{scene.name}' has no tracked_object shape to draw an object track with")
        body = spec.worldbody.add_body(name=TRACKED_OBJECT, mocap=True)
        _add_shape(body, scene.tracked_object, TRACKED_OBJECT)


def start_frame(motion: RobotMotion) -> tuple[np.ndarray, np.ndarray]:
    """The motion's start frame: (3,) origin (first-frame pelvis on the ground, z = 0) and (4,) wxyz rotation
    (about z by the first frame's heading)."""
    origin = np.array([*motion.root_pos_world_m[0, :2], 0.0])
    yaw = heading_rad(quat_wxyz_to_matrix(motion.root_quat_world_wxyz[0]))
    return origin, matrix_to_quat_wxyz(axis_rotation_matrix("Z", np.asarray(yaw)))


def place_props(model: mujoco.MjModel, data: mujoco.MjData, scene: Scene, motion: RobotMotion) -> None:
    """Put the ``motion_start`` props of ``scene`` at their poses for ``motion`` (mocap bodies of ``data``)."""
    origin, quat = start_frame(motion)
    rot = quat_wxyz_to_matrix(quat)
    for prop in scene.props:
        if prop.frame != "motion_start":
            continue
        mocap = model.body(PREFIX + prop.name).mocapid[0]
        data.mocap_pos[mocap] = origin + rot @ np.asarray(prop.pos_m)
        data.mocap_quat[mocap] = quat_multiply_wxyz(quat, np.asarray(prop.quat_wxyz))


@dataclass(frozen=True)
class ObjectTrack:
    """An object's world pose over time, sampled on the motion's clock (sample i at ``i / fps`` s).

    Attributes:
        pos_world_m: (N, 3) the object's centre, m.
        quat_world_wxyz: (N, 4) its orientation.
        fps: sample rate, Hz.
    """

    pos_world_m: np.ndarray
    quat_world_wxyz: np.ndarray
    fps: float

    def at_rate(self, fps: float, num_frames: int, where: str) -> tuple[np.ndarray, np.ndarray]:
        """((num_frames, 3), (num_frames, 4)) poses at ``k / fps`` (linear / SLERP, the capture resampler).

        Raises:
            RenderError: the track ends before the motion's last frame (names ``where``).
        """
        n = len(self.pos_world_m)
        need_s = (num_frames - 1) / fps
        if (n - 1) / self.fps < need_s - 1e-9:
            raise RenderError(f"{where}: the object track covers {(n - 1) / self.fps:.3f} s, the motion {need_s:.3f} s")
        if n == 1:
            return np.repeat(self.pos_world_m, num_frames, 0), np.repeat(self.quat_world_wxyz, num_frames, 0)
        out = resample_uniform(
            np.arange(n) / self.fps,
            fps,
            positions={"pos": self.pos_world_m},
            quaternions_wxyz={"quat": self.quat_world_wxyz},
        )
        return out.positions["pos"][:num_frames], out.quaternions_wxyz["quat"][:num_frames]


def load_object_track(path: str | Path) -> ObjectTrack:
    """An object pose track from an npz (never unpickled): ``pos_world_m`` (N, 3) m, ``quat_world_wxyz`` (N, 4)
    unit wxyz, ``fps`` (a number), in the motion's Z-up world and on its clock (sample 0 at the motion's frame 0).

    Raises:
        RenderError: a missing key, a bad shape or value (names the file, the key and the sample).
    """
    path = Path(path)
    try:
        arrays, _ = load_npz_safe(path)
    except ValueError as exc:
        raise RenderError(f"{path}: not an object track npz: {exc}") from None
    for key in ("pos_world_m", "quat_world_wxyz", "fps"):
        if key not in arrays:
            raise RenderError(f"{path}: key '{key}': missing (an object track has pos_world_m, quat_world_wxyz, fps)")
    pos = np.asarray(arrays["pos_world_m"], dtype=np.float64)
    quat = np.asarray(arrays["quat_world_wxyz"], dtype=np.float64)
    fps = np.asarray(arrays["fps"], dtype=np.float64).reshape(-1)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) == 0:
        raise RenderError(f"{path}: key 'pos_world_m': expected shape (N, 3), got {pos.shape}")
    if quat.shape != (len(pos), 4):
        raise RenderError(f"{path}: key 'quat_world_wxyz': expected shape ({len(pos)}, 4), got {quat.shape}")
    if fps.size != 1 or not np.isfinite(fps[0]) or fps[0] <= 0:
        raise RenderError(f"{path}: key 'fps': expected one positive number, got {arrays['fps']!r}")
    for key, arr in (("pos_world_m", pos), ("quat_world_wxyz", quat)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise RenderError(f"{path}: key '{key}': non-finite value at sample {int(np.argmax(bad))}")
    off = np.abs(np.linalg.norm(quat, axis=1) - 1.0) > 1e-3
    if off.any():
        raise RenderError(f"{path}: key 'quat_world_wxyz': not a unit quaternion at sample {int(np.argmax(off))}")
    return ObjectTrack(pos, quat / np.linalg.norm(quat, axis=1, keepdims=True), float(fps[0]))
