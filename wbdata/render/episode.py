"""One robot motion rendered to one mp4 per camera (``OUT_DIR/<camera>.mp4``): what ``wbdata.api.render`` does.

A process keeps its last renderer (GL context and compiled models) for the next motion with the same rig, scene,
size and robot directory, so a worker rendering many episodes builds them once.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from wbdata.motion import RobotMotion
from wbdata.render import backend


@dataclass(frozen=True)
class RenderResult:
    """The videos of one motion.

    Attributes:
        files: camera -> mp4 path (``<out_dir>/<camera>.mp4``).
        frames: frames per video.
        fps: frame rate of the videos, Hz.
        backend: what rendered, in words (e.g. ``EGL (software: llvmpipe (LLVM 15.0.6, 256 bits))``).
        info: JSON-able provenance: GL platform and renderer, rig, scene, size, robot meshes.
    """

    files: dict[str, Path]
    frames: int
    fps: float
    backend: str
    info: dict[str, Any]


@lru_cache(maxsize=1)
def shared_renderer(rig: str | None, scene: str | None, width: int | None, height: int | None, robots_dir: str | None):
    """The process's renderer for these settings (the previous one is dropped, its GL resources with it)."""
    from wbdata.render.renderer import RobotViewRenderer

    return RobotViewRenderer(rig, scene, width, height, official_dir=robots_dir)


def render_files(
    motion: RobotMotion,
    out_dir: str | Path,
    *,
    cameras: Sequence[str] | None = None,
    size: tuple[int, int] | None = None,
    fps: float | None = None,
    rig: str | Path | None = None,
    scene: str | Path | None = None,
    robots_dir: str | Path | None = None,
    object_track: str | Path | None = None,
    where: str = "motion",
    on_frame: Callable[[int], Any] | None = None,
) -> RenderResult:
    """Render ``motion`` from ``cameras`` (None: all of the rig's) into ``out_dir/<camera>.mp4``.

    Args:
        size: (width, height) px (None: the rig's default).
        fps: video rate, Hz (None: the motion's own; else resampled with ``wbdata.robot.resample``).
        rig, scene: YAML paths (absolute or relative to ``schemas/``; None: the packaged ones).
        robots_dir: official robot directory for meshes (None reads ``$WBDATA_ROBOTS``).
        object_track: an object pose track npz (``wbdata.render.scene.load_object_track``).
        where: how errors name the motion.
        on_frame: progress callback, called with the frames done so far.

    Raises:
        RenderError, RenderBackendError, SchemaError: bad request, no GL platform, bad rig or scene file.
    """
    backend.configure()
    from wbdata.render.scene import load_object_track
    from wbdata.render.video import encode_views
    from wbdata.robot.resample import resample_robot_motion
    from wbdata.robot.urdf import ROBOTS_ENV

    width, height = size if size is not None else (None, None)
    official = robots_dir if robots_dir is not None else os.environ.get(ROBOTS_ENV) or None  # part of the key
    renderer = shared_renderer(
        None if rig is None else str(rig),
        None if scene is None else str(scene),
        width,
        height,
        None if official is None else str(official),
    )
    names = renderer.check_cameras(cameras)
    track = load_object_track(object_track) if object_track is not None else None
    if fps is not None:
        motion = resample_robot_motion(motion, fps)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {name: out_dir / f"{name}.mp4" for name in names}
    frames = renderer.render(motion, names, object_track=track, where=where)
    encoded = encode_views(frames, paths, motion.fps, on_frame=on_frame)
    info = renderer.info
    return RenderResult(encoded.files, encoded.frames, encoded.fps, info.gl.summary(), info.as_dict())
