"""A camera rig as data (``schemas/render/rigs/*.yaml``): where each camera is mounted on the robot and its pinhole
intrinsics, and the intrinsics at any output size.

Camera frame (``Mount.quat_wxyz``, :func:`wbdata.render.poses.camera_pose_world`): MuJoCo's / OpenGL's, x right and
y up in the image, looking along -z. Intrinsics are OpenCV's: pixel centres at integer (u, v), u right, v down.
A render at another size than the sensor's scales the native image uniformly to cover the output and crops its
centre (:meth:`CameraIntrinsics.scaled`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import pydantic
from pydantic import Field, PositiveFloat, PositiveInt

from wbdata.errors import SchemaError
from wbdata.render.paths import contract_path
from wbdata.robot.description import RobotDescription
from wbdata.schema import Contract, load_contract

RIG_KIND = "wbdata.render_rig"
#: The packaged rigs' folder and default rig (relative to ``schemas/``).
RIGS_FOLDER = "render/rigs"
DEFAULT_RIG = "render/rigs/g1_d435i.yaml"

Name = Annotated[str, Field(min_length=1, pattern=r"^[a-z][a-z0-9_]*$")]
Size = Annotated[list[PositiveInt], Field(min_length=2, max_length=2)]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics at one image size (OpenCV convention: pixel centres at integers, v down).

    Attributes:
        width_px, height_px: image size.
        fx_px, fy_px: focal lengths, px.
        cx_px, cy_px: principal point, px.
    """

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float

    def scaled(self, width_px: int, height_px: int) -> CameraIntrinsics:
        """The intrinsics of this image scaled uniformly to cover ``width_px`` x ``height_px``, centre-cropped."""
        s = max(width_px / self.width_px, height_px / self.height_px)
        # Continuous coordinates (pixel edges at integers) scale; OpenCV's are those minus 0.5.
        cx = s * (self.cx_px + 0.5) - (s * self.width_px - width_px) / 2 - 0.5
        cy = s * (self.cy_px + 0.5) - (s * self.height_px - height_px) / 2 - 0.5
        return CameraIntrinsics(width_px, height_px, self.fx_px * s, self.fy_px * s, cx, cy)

    @property
    def fov_deg(self) -> tuple[float, float]:
        """(horizontal, vertical) full field of view through the principal point, deg (centred principal point)."""
        return (
            math.degrees(2 * math.atan(self.width_px / 2 / self.fx_px)),
            math.degrees(2 * math.atan(self.height_px / 2 / self.fy_px)),
        )

    def project(self, points_camera: np.ndarray) -> np.ndarray:
        """(N, 2) pixel (u, v) of (N, 3) points in the camera frame (x right, y up, looking along -z; m)."""
        p = np.atleast_2d(np.asarray(points_camera, dtype=np.float64))
        depth = -p[:, 2]
        return np.stack([self.cx_px + self.fx_px * p[:, 0] / depth, self.cy_px - self.fy_px * p[:, 1] / depth], axis=1)


class Sensor(Contract):
    """A camera sensor model: intrinsics at its native resolution and the datasheet's field of view."""

    native_size_px: Size
    fx_px: PositiveFloat
    fy_px: PositiveFloat
    cx_px: float
    cy_px: float
    fov_deg: Annotated[list[Annotated[float, Field(gt=0.0, lt=180.0)]], Field(min_length=2, max_length=2)]
    fov_tolerance_deg: Annotated[float, Field(ge=0.0)]

    @property
    def intrinsics(self) -> CameraIntrinsics:
        w, h = self.native_size_px
        return CameraIntrinsics(w, h, self.fx_px, self.fy_px, self.cx_px, self.cy_px)

    @pydantic.model_validator(mode="after")
    def _consistent(self) -> Sensor:
        w, h = self.native_size_px
        if not (0 <= self.cx_px <= w - 1 and 0 <= self.cy_px <= h - 1):
            raise ValueError(f"principal point ({self.cx_px}, {self.cy_px}) is outside the {w}x{h} image")
        for axis, stated, derived in zip(("horizontal", "vertical"), self.fov_deg, self.intrinsics.fov_deg):
            if abs(stated - derived) > self.fov_tolerance_deg:
                raise ValueError(
                    f"fov_deg {axis} {stated} deg disagrees with the focal length ({derived:.2f} deg) by more "
                    f"than fov_tolerance_deg {self.fov_tolerance_deg}"
                )
        return self


class Mount(Contract):
    """Where a camera sits: its frame (x right, y up, looking along -z) in the parent link's frame."""

    parent: Annotated[str, Field(min_length=1)]
    xyz_m: Annotated[list[float], Field(min_length=3, max_length=3)]
    quat_wxyz: Annotated[list[float], Field(min_length=4, max_length=4)]

    @pydantic.field_validator("quat_wxyz")
    @classmethod
    def _unit(cls, quat: list[float]) -> list[float]:
        norm = math.sqrt(sum(v * v for v in quat))
        if abs(norm - 1.0) > 1e-6:
            raise ValueError(f"not a unit quaternion (norm {norm:.8f})")
        return quat


class Camera(Contract):
    """One camera of the rig."""

    name: Name
    sensor: Annotated[str, Field(min_length=1)]
    mount: Mount
    meaning: Annotated[str, Field(min_length=1)]


class Rig(Contract):
    """A camera rig file (``schema: wbdata.render_rig``); see the packaged ``schemas/render/rigs/g1_d435i.yaml``."""

    name: Name
    robot: Annotated[str, Field(min_length=1)]
    default_size_px: Size
    sensors: dict[str, Sensor]
    cameras: Annotated[list[Camera], Field(min_length=1)]

    @pydantic.model_validator(mode="after")
    def _references(self) -> Rig:
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"camera names repeat: {names}")
        for camera in self.cameras:
            if camera.sensor not in self.sensors:
                raise ValueError(f"camera '{camera.name}': unknown sensor '{camera.sensor}'")
        return self

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cameras)

    def camera(self, name: str) -> Camera:
        for camera in self.cameras:
            if camera.name == name:
                return camera
        raise KeyError(f"rig '{self.name}' has no camera '{name}' (it has {', '.join(self.camera_names)})")

    def intrinsics(self, name: str, width_px: int, height_px: int) -> CameraIntrinsics:
        """Intrinsics of camera ``name`` rendered at ``width_px`` x ``height_px``."""
        return self.sensors[self.camera(name).sensor].intrinsics.scaled(width_px, height_px)


@dataclass(frozen=True)
class LoadedRig:
    """A rig and the file it came from (errors and provenance name it)."""

    rig: Rig
    path: Path


def load_rig(path: str | Path | None = None) -> LoadedRig:
    """The rig ``path`` names (a packaged name such as ``g1_d435i``, a path absolute or relative to ``schemas/``;
    None: the packaged D435i rig of the G1; see :func:`wbdata.render.paths.contract_path`).

    Raises:
        SchemaError: a missing or malformed file (names it and the key).
    """
    resolved = contract_path(path, RIGS_FOLDER, DEFAULT_RIG)
    return LoadedRig(load_contract(Rig, resolved, kind=RIG_KIND), resolved)


def check_rig_for(loaded: LoadedRig, description: RobotDescription) -> None:
    """Every camera's parent is a frame of ``description``.

    Raises:
        SchemaError: names the rig file and the camera whose parent is missing.
    """
    frames = set(description.frame_names)
    for camera in loaded.rig.cameras:
        if camera.mount.parent not in frames:
            raise SchemaError(
                loaded.path,
                f"cameras[{camera.name}].mount.parent",
                f"'{camera.mount.parent}' is not a link or frame of robot '{description.robot}'",
            )
