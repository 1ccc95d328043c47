"""``wbdata formats``: the capture formats the readers understand (registered in ``wbdata/cli.py``)."""

from __future__ import annotations

import click


@click.command("formats")
def formats() -> None:
    """List the capture formats the readers understand."""
    from wbdata.capture.registry import readers

    for reader in readers():
        click.echo(
            f"{reader.name:<12} {' '.join(reader.suffixes):<14} {(reader.__doc__ or '').strip().splitlines()[0]}"
        )
