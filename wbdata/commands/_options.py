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


def executor_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``--executor local|ray`` and ``--ray-address ADDR`` (where the stages run; pipelines/executor_config.py).

    Both default to their environment variable (``$WBDATA_EXECUTOR``, ``$WBDATA_RAY_ADDRESS``), then the workspace's
    ``executor.yaml``, then ``schemas/pipelines/executor.yaml`` (local). The command gets ``executor_kind`` and
    ``ray_address`` and builds the executor with :func:`command_executor`.
    """
    kind = click.option(
        "--executor",
        "executor_kind",
        type=click.Choice(["local", "ray"]),
        default=None,
        help="Where the stages run: local processes, or Ray tasks (a local Ray instance, or the cluster at "
        "--ray-address) [default: $WBDATA_EXECUTOR, else the workspace's executor.yaml, else local].",
    )
    address = click.option(
        "--ray-address",
        "ray_address",
        default=None,
        metavar="HOST:PORT",
        help="Join this Ray cluster (the head's `ray start --head` address) [default: $WBDATA_RAY_ADDRESS; none: "
        "start a local Ray instance]. Every node must see the workspace path and have wbdata installed. A cluster that "
        "cannot be reached, or is lost mid-run, exits 3 (what finished is recorded; run again to resume).",
    )
    return kind(address(fn))


def command_executor(ws_root: Path, executor_kind: str | None, ray_address: str | None, jobs: int | None) -> Any:
    """The executor of a batch command (a context manager: leave it to shut down what it started).

    Raises:
        SchemaError: a bad ``executor.yaml`` or ``$WBDATA_EXECUTOR``.
    """
    from pipelines.executor_config import executor_settings, make_executor

    if ray_address is not None and executor_kind is None:
        executor_kind = "ray"  # an address only means something to Ray
    settings = executor_settings(ws_root, executor=executor_kind, ray_address=ray_address)
    return make_executor(settings, jobs)
