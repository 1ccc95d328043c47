"""``wbdata init``: create a workspace (registered on the ``wbdata`` group in ``wbdata/cli.py``)."""

from __future__ import annotations

from pathlib import Path

import click

from wbdata.commands._options import ws_option


@click.command("init")
@ws_option
def init(ws_dir: Path) -> None:
    """Create a workspace (a directory with its SQLite catalog). Safe to repeat."""
    from wbdata.workspace import Workspace

    ws = Workspace.init(ws_dir)
    click.echo(f"workspace ready: {ws.root}")
