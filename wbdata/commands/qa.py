"""``wbdata qa``: a Rerun QA recording of a capture file (registered on the ``wbdata`` group in ``wbdata/cli.py``).

``wbdata qa FILE -o OUT.rrd [--spawn] [--robots DIR] [--profiles LIST] [--no-gate] [--hand-model NAME]
[--retarget-config NAME|PATH] [--json]`` (file mode: ``wbdata.qa.for_file.qa_for_file``, the API stages on FILE)
and ``wbdata qa CAPTURE_ID --ws WS [--segment N] -o OUT.rrd`` (workspace mode: ``pipelines.qa.qa_for_segment``, the
recorded artifacts).

FILE is a human capture (retargeted, then labelled) or a robot-motion file (labelled). The recording holds the G1
from its URDF driven by the motion, the human skeleton, per-keypoint errors, the UWBC fields, masks and gate, the
quality report, and a blueprint that lays them out (``wbdata.qa``). Exit status: 0 success; 1 bad input (one line
naming file, frame, field; no traceback); 2 usage error.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from wbdata.commands._errors import OutputPath, fail
from wbdata.commands._options import gate_options, hand_model_option, profiles_option


@click.command("qa")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Treat FILE as a capture id of this workspace (its current retarget, labels, quality report).",
)
@click.option(
    "--segment",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Segment of the workspace capture (with --ws).",
)
@click.option(
    "-o",
    "--output",
    type=OutputPath(),
    required=True,
    help="Output recording (.rrd); several segments write OUT.segNNN.rrd.",
)
@click.option("--spawn", is_flag=True, help="Open the recording in a Rerun viewer when written.")
@click.option(
    "--robots",
    "robots_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="Official robot description directory for meshes [default: $WBDATA_ROBOTS; else primitives].",
)
@profiles_option("Comma-separated controller profiles to label with (schemas/controllers/).")
@gate_options("Gate map cache directory [default: $WBDATA_CACHE or ~/.cache/wbdata].")
@hand_model_option("Hand model for fingers and manipulation (schemas/hands/).")
@click.option(
    "--retarget-config",
    "retarget_config",
    default=None,
    help="Retarget config name or path (FILE mode) [default: chosen by the capture format].",
)
@click.option("--trust-pickle", is_flag=True, help="Allow pickle-based inputs (GMR pkl). Only for files you trust.")
@click.option(
    "--csv-fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of robot-motion CSV files (Hz) [default: schemas/capture/ingest.yaml].",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON summary per recording.")
def qa(
    file: Path,
    ws_dir: Path | None,
    segment: int,
    output: Path,
    spawn: bool,
    robots_dir: Path | None,
    profiles_text: str,
    gate: bool,
    gate_cache: Path | None,
    hand_model: str | None,
    retarget_config: str | None,
    trust_pickle: bool,
    csv_fps: float | None,
    as_json: bool,
) -> None:
    """Write a Rerun QA recording of FILE: robot vs human, keypoint errors, UWBC labels, gate, quality report.

    FILE: a human capture (PICO, AMASS, BVH, ...: retargeted, then labelled) or a robot-motion file (labelled);
    with --ws, a capture id of the workspace (its current artifacts are recorded, nothing is recomputed).
    """
    if ws_dir is not None:
        from pipelines.qa import qa_for_segment
        from wbdata.workspace import Workspace

        path = qa_for_segment(Workspace.open(ws_dir), str(file), segment, output, official_dir=robots_dir, spawn=spawn)
        click.echo(json.dumps({"output": str(path)}) if as_json else f"wrote      {path}")
        return
    if not file.is_file():  # a missing input is bad input (exit 1), as in every other command
        fail(f"{file}: no such file (pass --ws WS to use it as a capture id)")
    from wbdata.qa.for_file import qa_for_file

    summaries = qa_for_file(
        file,
        output,
        profiles=profiles_text,
        gate=gate,
        gate_cache=gate_cache,
        hand_model=hand_model,
        retarget_config=retarget_config,
        official_dir=robots_dir,
        trust_pickle=trust_pickle,
        csv_fps=csv_fps,
        spawn=spawn,
    )
    for s in summaries:
        if as_json:
            click.echo(json.dumps(s))
            continue
        verdict = f", retarget {s['verdict']}" if s["verdict"] else ""
        click.echo(
            f"wrote      {s['output']} ({s['kind']} {s['format']} segment {s['segment_index']}, {s['frames']} "
            f"frames, {s['time_range_s'][0]:g}-{s['time_range_s'][1]:g} s, {s['entities']} entities, "
            f"gate {'on' if s['gate'] else 'off'}{verdict})"
        )
