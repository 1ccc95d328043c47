"""``wbdata retarget``: human captures -> G1 motions (registered on the ``wbdata`` group in ``wbdata/cli.py``).

Two modes:

- ``wbdata retarget FILE -o OUT.npz [--config NAME|PATH] [--hand-model NAME] [--no-self-collision]
  [--robots DIR] [--json]``: any capture file that
  ingest reads (format auto-detected). OUT.npz holds root_pos (T, 3) m, root_quat_wxyz (T, 4), q (T, 29) rad in SDK
  order, joint_names (29,), fps, frame_valid and, with a hand model, hand_q / hand_joint_names. A capture that
  splits into several segments writes ``OUT.seg000.npz``, ``OUT.seg001.npz``, ... instead
  (``wbdata.api.segment_output``).
- ``wbdata retarget --ws WS [--config NAME|PATH] [--hand-model NAME] [--jobs N] [--json]``: every segment of every
  ingested human capture, in parallel, with a progress bar on stderr; resumable and idempotent (content-addressed
  artifacts: a re-run only reports them as cached).

``--json`` prints one JSON object per segment on stdout: the quality report (frames, solve_seconds of the IK loop
alone, frames_per_second, verdict, reasons and every measured figure) plus where the output went.
Exit status: 0 success; 1 some input failed or a motion was rejected by the quality report (its file is still
written, for inspection); 2 usage error. Errors in input data are one line on stderr, never a traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from wbdata.commands._errors import OutputPath, fail
from wbdata.commands._options import command_executor, executor_options, hand_model_option


def _retarget_file(
    path: Path,
    output: Path,
    config_ref: str | None,
    hand_model: str | None,
    as_json: bool,
    self_collision: bool | None = None,
    robots_dir: Path | None = None,
) -> int:
    """``wbdata.api.retarget`` on every segment of one capture file; 1 when a motion was rejected, else 0."""
    from wbdata import api
    from wbdata.errors import CaptureError
    from wbdata.motion import HumanMotion
    from wbdata.retarget.config import resolve_config, with_self_collision

    capture = api.read_capture(path)
    humans = [s for s in capture.segments if isinstance(s, HumanMotion)]
    if len(humans) != len(capture.segments):
        raise CaptureError(path, f"already a robot motion ({capture.format}): nothing to retarget")
    status = 0
    for index, human in enumerate(humans):
        out_path = api.segment_output(output, index, len(capture.segments))
        config = resolve_config(config_ref, human.source)
        if self_collision is not None:
            config = with_self_collision(config, self_collision)
        result = api.retarget(human, config, hand_model=hand_model, robots_dir=robots_dir)
        robot, report = result.motion, result.report
        robot.save(out_path)
        status = max(status, 1 if report.verdict == "reject" else 0)
        if as_json:
            click.echo(
                json.dumps(
                    {
                        "path": str(path),
                        "segment_index": index,
                        "output": str(out_path),
                        "config": config.name,
                        **report.as_dict(),
                    }
                )
            )
        else:
            fps = report.frames_per_second
            click.echo(
                f"{report.verdict:<8} {path} -> {out_path} ({report.frames} frames, {robot.fps:g} fps, "
                f"config {config.name}, IK {fps:,.0f} frames/s)"
                if fps
                else f"{report.verdict:<8} {path} -> {out_path} ({report.frames} frames, config {config.name})"
            )
            for reason in report.reasons:
                click.echo(f"         {reason}")
    return status


def _report_line(report: Any) -> str:
    where = f"{report.capture_id} segment {report.segment_index}"
    if report.status == "failed":
        return f"failed   {where} ({report.path}): {report.reason}"
    line = f"{report.status:<8} {where} -> {report.robot_file} ({report.frames} frames, {report.verdict}"
    if report.frames_per_second:
        line += f", IK {report.frames_per_second:,.0f} frames/s"
    return line + ")" + "".join(f"\n         {r}" for r in report.reasons if r.startswith("reject"))


def _retarget_workspace(
    ws_dir: Path,
    config_ref: str | None,
    hand_model: str | None,
    jobs: int | None,
    as_json: bool,
    executor_kind: str | None = None,
    ray_address: str | None = None,
) -> int:
    from pipelines.progress import StageProgress
    from pipelines.retarget import retarget_workspace
    from wbdata.workspace import Workspace

    ws = Workspace.open(ws_dir)
    failed = rejected = 0
    with (
        command_executor(ws.root, executor_kind, ray_address, jobs) as executor,
        StageProgress("retarget", unit="segment") as bar,
    ):
        for report in retarget_workspace(
            ws,
            config_ref,
            hand_model=hand_model,
            jobs=jobs,
            progress=bar,
            on_total=bar.set_total,
            executor=executor,
        ):
            failed += report.status == "failed"
            rejected += report.verdict == "reject"
            if as_json:
                click.echo(json.dumps(report.as_json()))
            else:
                bar.write(_report_line(report), file=sys.stdout)
    if not as_json:
        click.echo(f"workspace: {ws.root}", err=True)
    return 1 if failed or rejected else 0


@click.command("retarget")
@click.argument("file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", type=OutputPath(), help="Output .npz (FILE mode).")
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Retarget every ingested human capture of this workspace instead of FILE.",
)
@click.option(
    "--config",
    "config_ref",
    default=None,
    help="Retarget config: a name in schemas/retarget/ or a YAML path [default: chosen by the capture format].",
)
@hand_model_option("Retarget the fingers to this hand model (schemas/hands/).")
@click.option(
    "--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes with --ws [default: cores]."
)
@executor_options
@click.option("--json", "as_json", is_flag=True, help="One JSON object (the quality report) per segment on stdout.")
@click.option(
    "--self-collision/--no-self-collision",
    "self_collision",
    default=None,
    help="Turn the IK's self-collision avoidance (embedded capsules; parameters: the config's "
    "solver.self_collision) on or off; FILE mode [default: the config's, on in the packaged configs].",
)
@click.option(
    "--robots",
    "robots_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="Official G1 description directory (collision meshes) for the quality report's self-collision check; "
    "FILE mode [default: $WBDATA_ROBOTS].",
)
def retarget(
    file: Path | None,
    output: Path | None,
    ws_dir: Path | None,
    config_ref: str | None,
    hand_model: str | None,
    jobs: int | None,
    executor_kind: str | None,
    ray_address: str | None,
    as_json: bool,
    self_collision: bool | None,
    robots_dir: Path | None,
) -> None:
    """Retarget human captures to the Unitree G1 (IK on placo, artifact-free, with a quality report).

    \b
      wbdata retarget capture.bvh -o robot.npz --json
      wbdata retarget --ws WS --jobs 4
    """
    if (file is None) == (ws_dir is None):
        fail("give either FILE (with -o OUT.npz) or --ws WS", 2)
    if file is not None and output is None:
        fail("FILE mode needs -o OUT.npz", 2)
    if ws_dir is not None and output is not None:
        fail("-o is for FILE mode; --ws writes into the workspace", 2)
    if ws_dir is not None and (self_collision is not None or robots_dir is not None):
        fail(
            "--self-collision/--no-self-collision/--robots are for FILE mode; with --ws use a config whose "
            "solver.self_collision.enabled says which (and $WBDATA_ROBOTS)",
            2,
        )
    if file is not None and output is not None:
        status = _retarget_file(file, output, config_ref, hand_model, as_json, self_collision, robots_dir)
    elif ws_dir is not None:
        status = _retarget_workspace(ws_dir, config_ref, hand_model, jobs, as_json, executor_kind, ray_address)
    sys.exit(status)
