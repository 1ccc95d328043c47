"""``wbdata render``: what the G1's cameras see along a robot motion, one mp4 per camera (registered in
``wbdata/cli.py``).

``wbdata render FILE -o OUT_DIR [--cameras head,left_wrist,right_wrist] [--size WxH] [--fps F] [--rig PATH]
[--scene PATH] [--robots DIR] [--object-track NPZ] [--json]``: FILE is a robot-motion file (what ``wbdata
retarget`` writes, or any robot format ingest reads); ``wbdata.api.render`` writes ``OUT_DIR/<camera>.mp4`` (a file
of several segments: ``OUT_DIR/seg000/``, ...). ``--help`` names the offscreen GL backend that will run; the output
names the one that ran.

``wbdata render --ws WS [--cameras ...] [--size WxH] [--fps F] [--rig PATH] [--scene PATH] [--jobs N] [--json]``: the
render stage (pipelines/render.py) on every robot-motion segment of the workspace (the motion publish publishes),
in parallel, content-addressed and resumable (a rerun reports its artifacts as cached); ``wbdata publish --ws WS
--render-cameras ...`` reuses those of the same cameras, size, rig and scene made at the motion's own rate (no
``--fps``). One line (or JSON object) per segment.

Exit status: 0 success; 1 bad input (one line naming file, frame, field) or a failed segment; 2 usage error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from wbdata.commands._errors import fail
from wbdata.commands._options import command_executor, executor_options


class SizeType(click.ParamType):
    """``WxH`` in pixels, both even (the h264 yuv420p encoding needs even sizes)."""

    name = "WxH"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> tuple[int, int]:
        if isinstance(value, tuple):
            return value
        try:
            width, height = (int(v) for v in str(value).lower().split("x"))
        except ValueError:
            self.fail(f"{value!r} is not WIDTHxHEIGHT (e.g. 320x176)", param, ctx)
        if width < 2 or height < 2 or width % 2 or height % 2:
            self.fail(f"{value!r}: width and height must be even and at least 2", param, ctx)
        return width, height


def _contract_ref(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    """A rig/scene option: an existing file becomes its absolute path (the renderer reads relative paths below
    ``schemas/``); anything else is a packaged name or a ``schemas/``-relative path, checked when loaded."""
    if value is None:
        return None
    path = Path(value)
    return str(path.resolve()) if path.is_file() else value


class RenderCommand(click.Command):
    """Appends the GL backend that would render to ``--help`` (computed only when help is shown)."""

    def format_help(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        super().format_help(ctx, formatter)
        from wbdata.render.backend import describe

        with formatter.section("Rendering backend"):
            formatter.write_text(
                f"{describe()}. Set MUJOCO_GL=egl or MUJOCO_GL=osmesa to choose; EGL uses the GPU driver where "
                "there is one and Mesa's llvmpipe (software) otherwise."
            )


def _motions(path: Path) -> list[Any]:
    """The robot-motion segments of ``path`` (a ``wbdata retarget`` npz, or any robot file ingest reads); a human
    capture is refused (retarget it first)."""
    from wbdata import api
    from wbdata.errors import CaptureError
    from wbdata.motion import RobotMotion

    capture = api.read_capture(path)
    if not all(isinstance(s, RobotMotion) for s in capture.segments):
        raise CaptureError(path, f"a human capture ({capture.format}): retarget it first (wbdata retarget)")
    return list(capture.segments)


def _report_line(report: Any) -> str:
    where = f"{report.capture_id} segment {report.segment_index}"
    if report.status in ("failed", "skipped"):
        return f"{report.status:<8} {where} ({report.path}): {report.reason}"
    rate = f", {report.frames_per_second:,.0f} frames/s" if report.frames_per_second else ""
    return (
        f"{report.status:<8} {where} -> {report.artifact_dir}/ ({', '.join(report.files)}; {report.frames} frames, "
        f"{report.width}x{report.height}{rate})"
    )


def _render_workspace(
    ws_dir: Path,
    cameras: list[str] | None,
    size: tuple[int, int] | None,
    fps: float | None,
    rig: str | None,
    scene: str | None,
    jobs: int | None,
    as_json: bool,
    executor_kind: str | None = None,
    ray_address: str | None = None,
) -> int:
    """The render stage on every robot-motion segment of ``ws_dir``; 1 when a segment failed, else 0."""
    from pipelines.progress import StageProgress
    from pipelines.render import render_workspace
    from wbdata.dataset.rendered import RenderRequest
    from wbdata.errors import WbdataError
    from wbdata.render.rig import load_rig
    from wbdata.workspace import Workspace

    try:
        ws = Workspace.open(ws_dir)
        names = tuple(cameras) if cameras else load_rig(rig).rig.camera_names
        width, height = size if size is not None else (None, None)
        request = RenderRequest(names, width, height, rig=rig, scene=scene)
        failed = 0
        backend = None
        with (
            command_executor(ws.root, executor_kind, ray_address, jobs) as executor,
            StageProgress("render", unit="segment") as bar,
        ):
            for report in render_workspace(
                ws, request, fps=fps, jobs=jobs, executor=executor, progress=bar, on_total=bar.set_total
            ):
                failed += report.status == "failed"
                backend = backend or report.backend
                if as_json:
                    click.echo(json.dumps(report.as_json()))
                else:
                    bar.write(_report_line(report), file=sys.stdout)
    except WbdataError as exc:
        fail(str(exc))
    if not as_json:
        click.echo(f"workspace: {ws.root}" + (f" (backend: {backend})" if backend else ""), err=True)
    return 1 if failed else 0


@click.command("render", cls=RenderCommand)
@click.argument("file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Output directory: one <camera>.mp4 per camera.",
)
@click.option(
    "--cameras",
    default=None,
    help="Comma-separated rig cameras [default: all of the rig's: head,left_wrist,right_wrist].",
)
@click.option("--size", type=SizeType(), default=None, help="Image size WxH, px [default: the rig's, 320x176].")
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Video frame rate, Hz [default: the motion's own; else resampled].",
)
@click.option(
    "--rig",
    default=None,
    callback=_contract_ref,
    help="Camera rig: a YAML file, or a packaged rig's name (schemas/render/rigs/) [default: g1_d435i].",
)
@click.option(
    "--scene",
    default=None,
    callback=_contract_ref,
    help="Scene: a YAML file, or a packaged scene's name (schemas/render/scenes/) [default: default].",
)
@click.option(
    "--robots",
    "robots_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="Official robot description directory for meshes [default: $WBDATA_ROBOTS; else embedded geometry].",
)
@click.option(
    "--object-track",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="Object pose track npz (pos_world_m, quat_world_wxyz, fps) drawn as the scene's tracked object.",
)
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Render every robot-motion segment of this workspace (the render stage: cached, resumable) instead of FILE.",
)
@click.option(
    "--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes with --ws [default: cores]."
)
@executor_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON summary per segment.")
def render(
    file: Path | None,
    out_dir: Path | None,
    cameras: str | None,
    size: tuple[int, int] | None,
    fps: float | None,
    rig: str | None,
    scene: str | None,
    robots_dir: Path | None,
    object_track: Path | None,
    ws_dir: Path | None,
    jobs: int | None,
    executor_kind: str | None,
    ray_address: str | None,
    as_json: bool,
) -> None:
    """Render what the robot's head and wrist cameras see along a robot motion (MuJoCo, offscreen), one mp4 per
    camera, encoded like the recorded PICO video.

    FILE: a robot-motion file (wbdata retarget's npz, BeyondMimic/holosoma npz, robot CSV, ...).
    """
    if ws_dir is not None:
        if file is not None or out_dir is not None or robots_dir is not None or object_track is not None:
            raise click.UsageError("--ws renders into the workspace: no FILE, -o, --robots or --object-track")
        names = None if cameras is None else [c.strip() for c in cameras.split(",") if c.strip()]
        sys.exit(_render_workspace(ws_dir, names, size, fps, rig, scene, jobs, as_json, executor_kind, ray_address))
    if file is None or out_dir is None:
        raise click.UsageError("give FILE and -o OUT_DIR (or --ws WS)")
    if out_dir.exists() and not out_dir.is_dir():
        raise click.UsageError(f"-o {out_dir}: not a directory")
    if not file.is_file():
        fail(f"{file}: no such file")
    from wbdata.render.backend import configure

    configure()  # before anything imports mujoco's GL modules
    from tqdm import tqdm

    from wbdata import api

    motions = _motions(file)
    names = None if cameras is None else [c.strip() for c in cameras.split(",") if c.strip()]
    for index, motion in enumerate(motions):
        target = out_dir if len(motions) == 1 else out_dir / f"seg{index:03d}"
        total = motion.num_frames if fps is None else int((motion.num_frames - 1) / motion.fps * fps + 1e-9) + 1
        with tqdm(total=total, desc="render", unit="frame", disable=None) as bar:
            result = api.render(
                motion,
                target,
                cameras=names,
                size=size,
                fps=fps,
                rig=rig,
                scene=scene,
                robots_dir=robots_dir,
                object_track=object_track,
                on_frame=lambda n: bar.update(n - bar.n),
            )
        summary = {
            "path": str(file),
            "segment_index": index,
            "files": {c: str(p) for c, p in result.files.items()},
            "frames": result.frames,
            "fps": result.fps,
            "backend": result.backend,
            **result.info,
        }
        if as_json:
            click.echo(json.dumps(summary))
        else:
            size_text = f"{result.info['width_px']}x{result.info['height_px']}"
            click.echo(
                f"rendered   {file} -> {target}/ ({', '.join(result.files)}; {result.frames} frames, "
                f"{result.fps:g} fps, {size_text}, {'official meshes' if result.info['robot_meshes'] else 'embedded geometry'})"
            )
            click.echo(f"  backend  {result.backend}")
