"""Options shared by several commands, spelled once (one spelling per option across commands)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

DEFAULT_WS = "wbdata-ws"
#: What ``click.option(...)`` returns: a decorator of a command function.
Decorator = Callable[[Callable[..., Any]], Callable[..., Any]]

#: ``--ws WS`` where a workspace is required (default ``$WBDATA_WS`` or ``./wbdata-ws``).
ws_option = click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=lambda: os.environ.get("WBDATA_WS", DEFAULT_WS),
    show_default=f"$WBDATA_WS or ./{DEFAULT_WS}",
    help="Workspace directory.",
)


def hand_model_option(help_text: str = "Hand model of the fingers (schemas/hands/).") -> Decorator:
    """``--hand-model NAME`` (the one spelling in every command)."""
    return click.option("--hand-model", "hand_model", default=None, help=help_text)


def _default_profiles() -> str:
    from wbdata.uwbc.profiles import DEFAULT_PROFILES  # imported on use: it loads the UWBC spec (~0.4 s)

    return ",".join(DEFAULT_PROFILES)


def profiles_option(help_text: str = "Comma-separated controller profiles (schemas/controllers/).") -> Decorator:
    """``--profiles P,..`` defaulting to the one default list, ``wbdata.uwbc.profiles.DEFAULT_PROFILES``."""
    return click.option(
        "--profiles",
        "profiles_text",
        default=_default_profiles,
        show_default="wbdata.uwbc.profiles.DEFAULT_PROFILES",
        help=help_text,
    )


def gate_options(
    cache_help: str = "Gate map cache directory [default: $WBDATA_CACHE or ~/.cache/wbdata].",
) -> Decorator:
    """``--gate/--no-gate`` and ``--gate-cache DIR`` (the coordination gate of the labels and where its map is
    cached)."""
    gate = click.option(
        "--gate/--no-gate",
        default=True,
        show_default=True,
        help="Compute the coordination gate (builds/loads the cached manipulability map).",
    )
    cache = click.option(
        "--gate-cache", type=click.Path(file_okay=False, path_type=Path), default=None, help=cache_help
    )

    def apply(fn: Callable[..., Any]) -> Callable[..., Any]:
        return gate(cache(fn))

    return apply
