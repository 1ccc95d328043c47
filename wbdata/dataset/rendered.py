"""Rendered camera views of published episodes: what the G1's head and wrist cameras see along the motion.

``wbdata.api.publish(..., render_cameras=[...], render_size=(W, H))`` (``wbdata publish --render-cameras``) gives
every episode a video for each requested camera it has no recorded video of (:func:`with_rendered_views`): the
render stage's artifact of exactly that motion when a lookup finds one (workspace mode, pipelines/render.py), else a
fresh render (:func:`wbdata.api.render`) into a temporary directory under the registry's staging directory, removed
once the writer has consumed the episode. Frames stream from the renderer to
its encoder and from that file to the dataset's encoder, one frame at a time, so no episode's frames are held in
memory. Each rendered camera is named in the episode's lineage (``rendered_views``: rig, scene, size, with their
content hashes, and the motion's sha256), from which the writer records per camera whether a version's video is
``recorded`` or ``rendered`` (meta/info.json ``features[key].info.source``, meta/lineage.json ``dataset.cameras``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.errors import DatasetError
from wbdata.errors import WbdataError
from wbdata.motion import VideoRef

#: Episode lineage key naming the cameras whose video was rendered, and what rendered them.
RENDERED_VIEWS_KEY = "rendered_views"
#: Per-episode entries of a rendered view (the rest is the same for every episode of a request).
PER_EPISODE_KEYS = ("motion_sha256", "render_artifact")


def rendered_view(episode: EpisodeInput, camera: str) -> dict[str, Any] | None:
    """What rendered ``camera``'s video of ``episode`` (its lineage ``rendered_views`` entry), None if recorded."""
    views = episode.lineage.get(RENDERED_VIEWS_KEY) or {}
    view = views.get(camera)
    return dict(view) if view is not None else None


def content_of(view: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of a rendered view that decide its pixels (not where it was cached)."""
    return {k: v for k, v in view.items() if k != "render_artifact"}


class CameraSources:
    """Per video feature: how many episodes carry a recorded and how many a rendered video (and what rendered)."""

    def __init__(self) -> None:
        self._counts: dict[str, dict[str, int]] = {}
        self._render: dict[str, dict[str, Any]] = {}

    def add(self, key: str, rendered: Mapping[str, Any] | None) -> None:
        counts = self._counts.setdefault(key, {"recorded": 0, "rendered": 0})
        counts["rendered" if rendered is not None else "recorded"] += 1
        if rendered is not None and key not in self._render:
            self._render[key] = {k: v for k, v in rendered.items() if k not in PER_EPISODE_KEYS}

    def by_key(self) -> dict[str, dict[str, Any]]:
        """key -> {"source": recorded | rendered | recorded+rendered, "recorded_episodes", "rendered_episodes"[,
        "render": rig/scene/size with their hashes]}."""
        out: dict[str, dict[str, Any]] = {}
        for key, counts in self._counts.items():
            kinds = [k for k in ("recorded", "rendered") if counts[k]]
            entry: dict[str, Any] = {
                "source": "+".join(kinds),
                "recorded_episodes": counts["recorded"],
                "rendered_episodes": counts["rendered"],
            }
            if key in self._render:
                entry["render"] = self._render[key]
            out[key] = entry
        return out


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> (width, height) px (even, positive: h264 yuv420p needs even sizes).

    Raises:
        DatasetError: not ``WxH`` with even positive integers.
    """
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise DatasetError(f"render size {text!r}: expected WxH in pixels, e.g. 224x224") from None
    if width <= 0 or height <= 0 or width % 2 or height % 2:
        raise DatasetError(f"render size {text!r}: width and height must be even and positive (h264 yuv420p)")
    return width, height


@dataclass(frozen=True)
class RenderRequest:
    """Which cameras to render for episodes without a recorded video of them, and how.

    Attributes:
        cameras: camera names of the rig (``head``, ``left_wrist``, ``right_wrist``), each a feature spec
            ``videos[].camera``.
        width, height: frame size, px (None: the rig's default).
        rig, scene: a packaged name or a YAML path (None: the defaults of wbdata/render).
    """

    cameras: tuple[str, ...]
    width: int | None = None
    height: int | None = None
    rig: str | None = None
    scene: str | None = None

    def __post_init__(self) -> None:
        if not self.cameras:
            raise DatasetError("render: name at least one camera (e.g. head,left_wrist,right_wrist)")
        if len(set(self.cameras)) != len(self.cameras):
            raise DatasetError(f"render: a camera is named twice in {list(self.cameras)}")
        if (self.width is None) != (self.height is None):
            raise DatasetError("render: give both width and height, or neither")

    @property
    def size(self) -> tuple[int, int] | None:
        return None if self.width is None or self.height is None else (self.width, self.height)


def render_identity(request: RenderRequest) -> dict[str, Any]:
    """What makes a request's pixels, as JSON (part of the render stage's key and of each view's lineage): size,
    rig and scene by reference with their names and file sha256, the robot model hash and whether the official
    meshes are drawn.

    Raises:
        SchemaError: a malformed rig or scene. DatasetError: a camera the rig lacks.
    """
    from wbdata.io import sha256_file
    from wbdata.render.rig import load_rig
    from wbdata.render.scene import load_scene, scene_path
    from wbdata.robot.description import g1, model_hash
    from wbdata.robot.urdf import resolve_mesh_dir

    loaded = load_rig(request.rig)
    unknown = [c for c in request.cameras if c not in loaded.rig.camera_names]
    if unknown:
        raise DatasetError(
            f"render: camera {unknown[0]!r} is not in rig '{loaded.rig.name}' ({loaded.path}: "
            f"{', '.join(loaded.rig.camera_names)})"
        )
    scene = load_scene(request.scene)
    width, height = request.size or tuple(loaded.rig.default_size_px)
    return {
        "width": int(width),
        "height": int(height),
        "rig": None if request.rig is None else str(request.rig),
        "rig_name": loaded.rig.name,
        "rig_sha256": sha256_file(loaded.path),
        "scene": None if request.scene is None else str(request.scene),
        "scene_name": scene.name,
        "scene_sha256": sha256_file(scene_path(request.scene)),
        "robot_model_hash": model_hash(g1()),
        "robot_meshes": resolve_mesh_dir() is not None,
    }


def render_files(
    motion: Any, out_dir: Path, request: RenderRequest, *, fps: float | None = None
) -> tuple[dict[str, Path], dict[str, Any]]:
    """Render ``motion`` from each camera of ``request`` into ``out_dir/<camera>.mp4`` with :func:`wbdata.api.render`
    (frames streamed to the encoder). Returns ({camera: path}, {"frames", "fps", "backend", "seconds"})."""
    import time

    from wbdata import api

    start = time.perf_counter()
    result = api.render(
        motion,
        out_dir,
        cameras=request.cameras,
        size=request.size,
        fps=fps,
        rig=request.rig,
        scene=request.scene,
    )
    files = {camera: Path(path) for camera, path in result.files.items()}
    info = {
        "frames": int(result.frames),
        "fps": float(result.fps),
        "backend": result.backend,
        "seconds": time.perf_counter() - start,
    }
    return files, info


#: ``lookup(episode, cameras) -> {camera: (VideoRef, view)}`` for the cameras a cache already holds for exactly this
#: episode's motion (e.g. the workspace's render artifacts); ``view`` is its ``rendered_views`` entry.
ViewLookup = Callable[[EpisodeInput, tuple[str, ...]], Mapping[str, tuple[VideoRef, dict[str, Any]]]]


def motion_sha256(episode: EpisodeInput) -> str | None:
    """sha256 of the motion file an episode was read from (``lineage.files.robot_motion``; None when from memory)."""
    files = episode.lineage.get("files") or {}
    return (files.get("robot_motion") or {}).get("sha256")


def with_rendered_views(
    episodes: Iterable[EpisodeInput],
    request: RenderRequest,
    *,
    lookup: ViewLookup | None = None,
    temp_dir: str | Path | None = None,
) -> Iterator[EpisodeInput]:
    """The episodes, each with ``videos[camera]`` for every requested camera it has no recorded video of.

    A recorded video (``episode.videos[camera]``) is kept. The rest come from ``lookup`` (cached renders) or are
    rendered now by :func:`wbdata.api.render` into a temporary directory under ``temp_dir``, deleted when the next
    episode is asked for (the writer has encoded it by then) or when the iteration ends.

    Raises:
        DatasetError: a camera the rig does not have, or a render failure (naming the episode).
    """
    from wbdata.io import sha256_file

    identity = render_identity(request)  # a bad rig, scene or camera fails before the first episode
    for episode in episodes:
        missing = tuple(c for c in request.cameras if c not in episode.videos)
        if not missing:
            yield episode
            continue
        found = dict(lookup(episode, missing)) if lookup is not None else {}
        videos = dict(episode.videos)
        views: dict[str, Any] = dict(episode.lineage.get(RENDERED_VIEWS_KEY) or {})
        for camera, (ref, view) in found.items():
            videos[camera], views[camera] = ref, view
        todo = tuple(c for c in missing if c not in found)
        work = Path(tempfile.mkdtemp(prefix="wbdata-render-", dir=temp_dir)) if todo else None
        try:
            if work is not None:
                sub = dataclasses.replace(request, cameras=todo)
                try:
                    files, info = render_files(episode.motion, work, sub)
                except WbdataError as exc:
                    raise DatasetError(f"episode '{episode.episode_id}': rendering {', '.join(todo)}: {exc}") from None
                if info["frames"] != episode.num_frames:
                    raise DatasetError(
                        f"episode '{episode.episode_id}': the renderer made {info['frames']} frames of a "
                        f"{episode.num_frames}-frame motion"
                    )
                view = {**identity, "backend": info["backend"], "motion_sha256": motion_sha256(episode)}
                for camera, path in files.items():
                    videos[camera] = VideoRef(str(path), sha256_file(path), 0.0)
                    views[camera] = {**view, "render_artifact": None}
            lineage = {**dict(episode.lineage), RENDERED_VIEWS_KEY: views}
            yield dataclasses.replace(episode, videos=videos, lineage=lineage)
        finally:
            if work is not None:
                with contextlib.suppress(OSError):
                    shutil.rmtree(work)
