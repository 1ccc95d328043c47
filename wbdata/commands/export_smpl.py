"""``wbdata export-smpl``: a human capture as an AMASS-style SMPL sequence (registered in ``wbdata/cli.py``)."""

from __future__ import annotations

from pathlib import Path

import click

from wbdata.commands._errors import OutputPath, fail


@click.command("export-smpl")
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
def export_smpl(source: str, output: Path, ws_dir: Path | None, segment: int) -> None:
    """Export a human capture as an SMPL motion sequence (the step before retargeting).

    SOURCE is a capture file in any format ingest reads, or a capture id of the workspace given with --ws.
    The npz loads back with the AMASS reader (no SMPL model files needed: it carries the capture's skeleton).
    """
    from wbdata import api
    from wbdata.capture.smpl_export import export_smpl_sequence
    from wbdata.motion import HumanMotion

    if Path(source).is_file():
        segments = api.read_capture(Path(source)).segments
        if segment >= len(segments):
            fail(f"{source}: segment {segment} does not exist ({len(segments)} segment(s))")
        motion = segments[segment]
    elif ws_dir is not None:
        from wbdata.workspace import Workspace

        motion = Workspace.open(ws_dir).load_segment(source, segment)
    else:
        fail(f"{source}: no such file (pass --ws WS to look it up as a capture id)")
    if not isinstance(motion, HumanMotion):
        fail(f"{source}: is a robot motion; only human captures export to SMPL")
    export_smpl_sequence(motion, output)
    click.echo(f"wrote {output} ({motion.num_frames} frames at {motion.fps:g} fps)")
