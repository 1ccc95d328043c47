"""``wbdata ingest``: capture files (or directories of them) into the workspace (registered in ``wbdata/cli.py``).

Exit status: 0 success; 1 some file was rejected, or could not be ingested because of the machine (a full disk:
reported as such, never recorded as the input's fault; the rest still went in); 2 usage error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from wbdata.commands._errors import fail
from wbdata.commands._options import command_executor, executor_options, ws_option


def _ingest_config(config_file: Path | None, **overrides: Any) -> Any:
    from wbdata.capture.config import IngestConfig

    config = IngestConfig.defaults()
    if config_file is not None:
        config = config.with_user_file(config_file)
    return config.with_overrides(**overrides)


def _format_choice() -> click.Choice:
    return click.Choice(["wbdata_robot", "pico", "bvh", "amass", "beyondmimic", "gmr_pkl", "robot_csv"])


@click.command("ingest")
@click.argument("paths", nargs=-1, required=True, type=click.Path(path_type=Path))
@ws_option
@click.option("--format", "format_name", type=_format_choice(), default=None, help="Skip auto-detection.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes [default: cores].")
@executor_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per input file on stdout.")
@click.option(
    "--config",
    "config_file",
    type=click.Path(dir_okay=False, exists=True, path_type=Path),
    help="YAML file overriding schemas/capture/ingest.yaml.",
)
@click.option(
    "--target-fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Resample every capture to this rate (Hz).",
)
@click.option(
    "--max-gap-s",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Longest tracking gap (s) bridged by interpolation.",
)
@click.option(
    "--gap-policy", type=click.Choice(["split", "reject"]), default=None, help="What a longer gap does to the capture."
)
@click.option(
    "--trust-pickle",
    is_flag=True,
    default=None,
    help="Allow pickle-based inputs (GMR pkl, object arrays). Only for files you trust.",
)
@click.option(
    "--smpl-models",
    type=click.Path(file_okay=False, exists=True),
    default=None,
    help="Directory with licensed SMPL/SMPL-H/SMPL-X model files [$WBDATA_SMPL_MODELS].",
)
@click.option(
    "--csv-fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of robot-motion CSV files (Hz).",
)
@click.option(
    "--instruction",
    default="",
    help="Language instruction of captures without a sidecar <file>.json or manifest entry.",
)
@click.option(
    "--manifest",
    "manifest_file",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="CSV with columns path (relative to the CSV), instruction, tags (;-separated): per-file "
    "instructions (a sidecar <file>.json wins over it).",
)
def ingest(
    paths: tuple[Path, ...],
    ws_dir: Path,
    format_name: str | None,
    jobs: int | None,
    executor_kind: str | None,
    ray_address: str | None,
    as_json: bool,
    config_file: Path | None,
    target_fps: float | None,
    max_gap_s: float | None,
    gap_policy: str | None,
    trust_pickle: bool | None,
    smpl_models: str | None,
    csv_fps: float | None,
    instruction: str,
    manifest_file: Path | None,
) -> None:
    """Ingest capture files (or directories of them) into the workspace.

    Formats are auto-detected: PICO/XRoboToolkit .txt, AMASS .npz, BVH, BeyondMimic .npz, GMR .pkl, robot CSV.
    Re-ingesting the same content is a no-op; with a new instruction it only updates the catalog (status updated).
    Instruction precedence: sidecar <capture file>.json > --manifest > --instruction
    (schemas/capture/instructions.yaml). Exit status 1 if any file was rejected (the rest still go in).
    """
    from pipelines.ingest import ingest_paths
    from pipelines.progress import StageProgress
    from wbdata.capture.instructions import ManifestError, check_annotation, read_manifest
    from wbdata.workspace import Workspace

    config = _ingest_config(
        config_file,
        target_fps=target_fps,
        max_gap_s=max_gap_s,
        gap_policy=gap_policy,
        trust_pickle=trust_pickle or None,
        smpl_model_dir=smpl_models,
        robot_csv_fps=csv_fps,
    )
    if instruction.strip():
        check_annotation(instruction, None, "--instruction", lambda field, why: fail(f"--instruction: {why}", 2))
    try:
        manifest = read_manifest(manifest_file) if manifest_file is not None else None
    except ManifestError as exc:
        fail(str(exc), 2)
    ws = Workspace.init(ws_dir)
    rejected = errors = 0
    with (
        command_executor(ws.root, executor_kind, ray_address, jobs) as executor,
        StageProgress("ingest", unit="file") as bar,
    ):
        for report in ingest_paths(
            ws,
            paths,
            config,
            format_name=format_name,
            jobs=jobs,
            instruction=instruction,
            manifest=manifest,
            progress=bar,
            executor=executor,
        ):
            rejected += report.status == "rejected"
            errors += report.status == "error"
            if as_json:
                click.echo(json.dumps(report.as_json()))
            else:
                bar.write(_report_line(report), file=sys.stdout)
    if not as_json:
        click.echo(f"workspace: {ws.root}", err=True)
    if errors:
        click.echo(
            f"error: {errors} file(s) not ingested because of the machine, not the input (see 'error' lines);"
            " fix it and run again",
            err=True,
        )
    sys.exit(1 if rejected or errors else 0)


def _report_line(report: Any) -> str:
    if report.status in ("rejected", "error"):
        return f"{report.status:<10} {report.path}: {report.reason}"
    line = (
        f"{report.status:<10} {report.path} -> {report.capture_id} ({report.format}, {report.frames} frames, "
        f"{report.fps:g} fps, {report.duration_s:.2f} s"
    )
    if report.segments and report.segments > 1:
        line += f", {report.segments} segments"
    if report.status == "updated":
        line += f"; instruction {report.instruction!r}"
    return line + ")" + "".join(f"\n           repair: {r}" for r in report.repairs)
