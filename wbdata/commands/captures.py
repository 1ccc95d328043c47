"""``wbdata captures list|show``: the captures recorded in a workspace (registered in ``wbdata/cli.py``).

The catalog's rows come typed, JSON columns parsed (``wbdata.workspace.catalog``); these commands only print them.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from wbdata.commands._options import ws_option


@click.group("captures")
def captures() -> None:
    """Inspect the captures recorded in a workspace."""


@captures.command("list")
@ws_option
@click.option("--json", "as_json", is_flag=True, help="One JSON object per capture.")
@click.option("--rejected", is_flag=True, help="List rejected files (with reasons) instead.")
def captures_list(ws_dir: Path, as_json: bool, rejected: bool) -> None:
    """List accepted captures (or rejections)."""
    from wbdata.workspace import Workspace

    with Workspace.open(ws_dir).catalog() as catalog:
        if rejected:
            for rejection in catalog.rejections():
                if as_json:
                    click.echo(json.dumps(rejection.as_dict()))
                else:
                    where = "".join(
                        f", {k} {v}"
                        for k, v in (("frame", rejection.frame), ("field", rejection.field))
                        if v is not None
                    )
                    click.echo(f"{rejection.path}: {rejection.reason}{where}")
            return
        rows = catalog.captures()
    if as_json:
        for row in rows:
            click.echo(json.dumps(row.as_dict()))
        return
    if not rows:
        click.echo("no captures (add some with `wbdata ingest PATHS --ws WS`)")
        return
    click.echo(f"{'capture_id':<17} {'format':<11} {'kind':<5} {'frames':>7} {'fps':>6} {'dur_s':>7} {'seg':>3}  path")
    for r in rows:
        click.echo(
            f"{r.capture_id:<17} {r.format:<11} {r.kind:<5} {r.frames:>7} {r.fps:>6g} {r.duration_s:>7.2f} "
            f"{r.num_segments:>3}  {r.path}"
        )


@captures.command("show")
@click.argument("capture_id")
@ws_option
@click.option("--json", "as_json", is_flag=True, help="Print as JSON.")
def captures_show(capture_id: str, ws_dir: Path, as_json: bool) -> None:
    """Show one capture: source, artifact, segments, repairs (CAPTURE_ID may be a unique prefix)."""
    from wbdata.workspace import Workspace

    ws = Workspace.open(ws_dir)
    row = ws.capture(capture_id)  # a missing or ambiguous id: one line, exit 1
    with ws.catalog() as catalog:
        artifact = catalog.artifact(row.artifact_key)
        paths = catalog.paths_of(row.raw_sha256)
        segments = catalog.segments(row.capture_id)
    info = {
        **row.as_dict(),
        "paths": paths,
        "artifact_dir": str(ws.root / (artifact.relpath if artifact else "")),
        "config": artifact.config if artifact else {},
        "repairs": artifact.summary.get("repairs", []) if artifact else [],
        "segments": [s.as_dict() for s in segments],
    }
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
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
    for seg in segments:
        click.echo(
            f"      segment {seg.segment_index}: {seg.frames} frames, {seg.duration_s:.2f} s, "
            f"{100 * seg.valid_fraction:.1f}% valid -> {seg.relpath}"
        )
    for repair in info["repairs"]:
        click.echo(f"       repair: {repair}")
