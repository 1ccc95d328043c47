"""The ``wbdata`` command line.

Exit status: 0 success; 1 some input was rejected, or an operation failed on bad data or on the machine (a full disk:
reported as such, never recorded as the input's fault; the rest still went in);
2 usage error (bad option, missing argument). Errors in input data are printed as one line, never a traceback.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import click

from wbdata import __version__
from wbdata.commands._errors import OneLineUsageGroup, OutputPath, fail, handle_errors

DEFAULT_WS = "wbdata-ws"


ws_option = click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=lambda: os.environ.get("WBDATA_WS", DEFAULT_WS),
    show_default=f"$WBDATA_WS or ./{DEFAULT_WS}",
    help="Workspace directory.",
)


@click.group(cls=OneLineUsageGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 110})
@click.version_option(__version__, prog_name="wbdata")
def cli() -> None:
    """wbdata: human whole-body motion captures -> Unitree G1 training data.

    \b
    Typical flow:
      wbdata init --ws WS
      wbdata ingest captures/ --ws WS --jobs 4
      wbdata captures list --ws WS
    Try it on the bundled sample:  wbdata demo
    """


@cli.command()
@ws_option
@handle_errors
def init(ws_dir: Path) -> None:
    """Create a workspace (a directory with its SQLite catalog). Safe to repeat."""
    from wbdata.workspace import Workspace

    ws = Workspace.init(ws_dir)
    click.echo(f"workspace ready: {ws.root}")


def _ingest_config(config_file: Path | None, **overrides: Any) -> Any:
    from wbdata.capture.config import IngestConfig

    config = IngestConfig.defaults()
    if config_file is not None:
        config = config.with_user_file(config_file)
    return config.with_overrides(**overrides)


def _format_choice() -> click.Choice:
    return click.Choice(["pico", "bvh", "amass", "beyondmimic", "gmr_pkl", "robot_csv"])


@cli.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path(path_type=Path))
@ws_option
@click.option("--format", "format_name", type=_format_choice(), default=None, help="Skip auto-detection.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes [default: cores].")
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
@handle_errors
def ingest(
    paths: tuple[Path, ...],
    ws_dir: Path,
    format_name: str | None,
    jobs: int | None,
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
    from tqdm import tqdm

    from pipelines.ingest import ingest_paths
    from wbdata.workspace import Workspace

    from wbdata.capture.instructions import ManifestError, check_annotation, read_manifest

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
    with tqdm(desc="ingest", unit="file", file=sys.stderr, disable=None, leave=False) as bar:
        for report in ingest_paths(
            ws,
            paths,
            config,
            format_name=format_name,
            jobs=jobs,
            instruction=instruction,
            manifest=manifest,
            progress=bar.update,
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


@cli.group()
def captures() -> None:
    """Inspect the captures recorded in a workspace."""


@captures.command("list")
@ws_option
@click.option("--json", "as_json", is_flag=True, help="One JSON object per capture.")
@click.option("--rejected", is_flag=True, help="List rejected files (with reasons) instead.")
@handle_errors
def captures_list(ws_dir: Path, as_json: bool, rejected: bool) -> None:
    """List accepted captures (or rejections)."""
    from wbdata.workspace import Workspace

    with Workspace.open(ws_dir).catalog() as catalog:
        if rejected:
            for row in catalog.rejections():
                if as_json:
                    click.echo(json.dumps(row))
                else:
                    where = "".join(f", {k} {row[k]}" for k in ("frame", "field") if row[k] is not None)
                    click.echo(f"{row['path']}: {row['reason']}{where}")
            return
        rows = catalog.captures()
        if as_json:
            for row in rows:
                click.echo(json.dumps(row.as_dict()))
            return
        if not rows:
            click.echo("no captures (add some with `wbdata ingest PATHS --ws WS`)")
            return
        click.echo(
            f"{'capture_id':<17} {'format':<11} {'kind':<5} {'frames':>7} {'fps':>6} {'dur_s':>7} {'seg':>3}  path"
        )
        for r in rows:
            click.echo(
                f"{r.capture_id:<17} {r.format:<11} {r.kind:<5} {r.frames:>7} {r.fps:>6g} {r.duration_s:>7.2f} "
                f"{r.num_segments:>3}  {r.path}"
            )


@captures.command("show")
@click.argument("capture_id")
@ws_option
@click.option("--json", "as_json", is_flag=True, help="Print as JSON.")
@handle_errors
def captures_show(capture_id: str, ws_dir: Path, as_json: bool) -> None:
    """Show one capture: source, artifact, segments, repairs (CAPTURE_ID may be a unique prefix)."""
    from wbdata.workspace import Workspace

    ws = Workspace.open(ws_dir)
    with ws.catalog() as catalog:
        row = catalog.find_capture(capture_id)  # AmbiguousCaptureIdError -> one line, exit 1
        if row is None:
            fail(f"no capture '{capture_id}' in {ws.root}")
        artifact = catalog.artifact(row.artifact_key) or {}
        info = {
            **row.as_dict(),
            "paths": catalog.paths_of(row.raw_sha256),
            "artifact_dir": str(ws.root / artifact.get("relpath", "")),
            "config": json.loads(artifact.get("config_json", "{}")),
            "repairs": json.loads(artifact.get("summary_json", "{}")).get("repairs", []),
            "segments": catalog.segments(row.capture_id),
        }
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
    info["tags"] = list(row.tags)
    for key in (
        "capture_id",
        "path",
        "format",
        "kind",
        "frames",
        "fps",
        "duration_s",
        "raw_sha256",
        "artifact_dir",
        "instruction",
        "tags",
        "instruction_source",
    ):
        click.echo(f"{key:>13}: {info[key]}")
    for seg in info["segments"]:
        click.echo(
            f"      segment {seg['segment_index']}: {seg['frames']} frames, {seg['duration_s']:.2f} s, "
            f"{100 * seg['valid_fraction']:.1f}% valid -> {seg['relpath']}"
        )
    for repair in info["repairs"]:
        click.echo(f"       repair: {repair}")


@cli.command("export-smpl")
@click.argument("source")
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    required=True,
    help="Output AMASS-style npz (poses (T,72), trans, skeleton, joints).",
)
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Workspace to look SOURCE up in as a capture id (when SOURCE is not a file).",
)
@click.option("--segment", type=click.IntRange(min=0), default=0, show_default=True, help="Segment of the capture.")
@handle_errors
def export_smpl(source: str, output: Path, ws_dir: Path | None, segment: int) -> None:
    """Export a human capture as an SMPL motion sequence (the step before retargeting).

    SOURCE is a capture file in any format ingest reads, or a capture id of the workspace given with --ws.
    The npz loads back with the AMASS reader (no SMPL model files needed: it carries the capture's skeleton).
    """
    from wbdata.capture.registry import read_capture
    from wbdata.capture.smpl_export import export_smpl_sequence
    from wbdata.motion import HumanMotion

    if Path(source).is_file():
        segments = read_capture(Path(source)).segments
    elif ws_dir is not None:
        from wbdata.workspace import Workspace

        ws = Workspace.open(ws_dir)
        with ws.catalog() as catalog:
            row = catalog.find_capture(source)
            if row is None:
                fail(f"no capture '{source}' in {ws.root}")
            segments = [
                HumanMotion.load(ws.resolve(s["relpath"])) if row.kind == "human" else None
                for s in catalog.segments(row.capture_id)
            ]
    else:
        fail(f"{source}: no such file (pass --ws WS to look it up as a capture id)")
    if segment >= len(segments):
        fail(f"{source}: segment {segment} does not exist ({len(segments)} segment(s))")
    motion = segments[segment]
    if not isinstance(motion, HumanMotion):
        fail(f"{source}: is a robot motion; only human captures export to SMPL")
    export_smpl_sequence(motion, output)
    click.echo(f"wrote {output} ({motion.num_frames} frames at {motion.fps:g} fps)")


@cli.command()
def formats() -> None:
    """List the capture formats the readers understand."""
    from wbdata.capture.registry import readers

    for reader in readers():
        click.echo(
            f"{reader.name:<12} {' '.join(reader.suffixes):<14} {(reader.__doc__ or '').strip().splitlines()[0]}"
        )


@cli.command()
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Workspace to create [default: a fresh ./wbdata-demo-N].",
)
@handle_errors
def demo(ws_dir: Path | None) -> None:
    """Run every stage on the bundled sample capture and print where the outputs are."""
    from pipelines.demo import run_demo

    summary = run_demo(ws_dir, echo=click.echo)
    sys.exit(0 if summary["ok"] else 1)


def _register_commands() -> None:
    """Commands that live in their own modules (one concept each)."""
    from wbdata.commands.dataset import datasets, publish
    from wbdata.commands.gate import gate_map
    from wbdata.commands.qa import qa
    from wbdata.commands.retarget import retarget
    from wbdata.commands.uwbc import export_native, label_uwbc

    for command in (retarget, label_uwbc, export_native, gate_map, publish, datasets, qa):
        cli.add_command(command)


_register_commands()


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="wbdata")


if __name__ == "__main__":
    main()
