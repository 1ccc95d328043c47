"""``wbdata demo``: every stage on the bundled sample capture (registered in ``wbdata/cli.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

import click


@click.command("demo")
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Workspace to create [default: a fresh ./wbdata-demo-N].",
)
def demo(ws_dir: Path | None) -> None:
    """Run every stage on the bundled sample capture and print where the outputs are."""
    from pipelines.demo import run_demo

    summary = run_demo(ws_dir, echo=click.echo)
    sys.exit(0 if summary["ok"] else 1)
