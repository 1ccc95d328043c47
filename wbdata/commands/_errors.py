"""How every command reports failure: one ``error: ...`` line on stderr and an exit status scripts can trust
(1 bad input or a failed operation, 2 usage error, 3 the Ray cluster unreachable or lost: a WbdataError's own
``exit_code``); toolkit errors, file-system errors and usage errors never print a traceback or click's multi-line
usage block.

- :class:`OneLineUsageGroup` (the ``wbdata`` group) applies the contract to every command it runs, so that no
  command can forget it: click usage errors -> one line, exit 2; WbdataError (a missing or ambiguous capture id
  included: WorkspaceError / AmbiguousCaptureIdError), OSError, a damaged catalog (sqlite3.Error) or JSON record ->
  one line, exit 1 (a WbdataError's own ``exit_code``: 3 for a ClusterError) (:func:`one_line_errors`).
- :func:`handle_errors`: the same mapping as a decorator, for a command run outside the group (tests invoking one
  command object directly).
- :class:`OutputPath` (type of every ``-o``): an output that cannot be written is a usage error, found before any
  work is done (its parent is a file, not writable, or the output is a directory).
"""

from __future__ import annotations

import contextlib
import errno
import functools
import json
import os
import sqlite3
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

import click

from wbdata.errors import WbdataError


def fail(message: str, code: int = 1) -> NoReturn:
    """Print ``error: message`` on stderr and exit with ``code``."""
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


def os_error_message(exc: OSError) -> str:
    """One line for a file-system error: ``PATH: reason`` (``PATH -> PATH2: reason`` for a rename)."""
    reason = exc.strerror or str(exc)
    if exc.filename is None:
        return reason
    where = str(exc.filename) + (f" -> {exc.filename2}" if exc.filename2 is not None else "")
    return f"{where}: {reason}"


def usage_message(exc: click.ClickException) -> str:
    """One line for a click error: its message and, for a usage error, where the help is."""
    message = " ".join(exc.format_message().split()).rstrip(".")
    ctx = getattr(exc, "ctx", None)
    if isinstance(exc, click.UsageError) and ctx is not None:
        message += f" (see '{ctx.command_path} --help')"
    return message


@contextlib.contextmanager
def one_line_errors() -> Iterator[None]:
    """Turn toolkit errors (WbdataError), file-system errors (OSError: an unwritable output, a full disk), a damaged
    catalog and a damaged JSON record raised inside into one ``error:`` line and exit status 1."""
    try:
        yield
    except WbdataError as exc:
        fail(str(exc), exc.exit_code)
    except OSError as exc:
        if exc.errno == errno.EPIPE:  # stdout closed by the reader (`wbdata ... | head`): click's quiet exit
            raise
        fail(os_error_message(exc))
    except sqlite3.Error as exc:  # a catalog damaged after it was opened (a torn page, a locked file)
        fail(f"workspace catalog: {exc} (the catalog may be damaged)")
    except json.JSONDecodeError as exc:  # a damaged JSON record in the catalog or a metadata file
        fail(f"a damaged JSON record: {exc}")


def handle_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """:func:`one_line_errors` around ``fn`` (the group applies it to every command already)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with one_line_errors():
            return fn(*args, **kwargs)

    return wrapper


class OneLineUsageGroup(click.Group):
    """A click group whose subcommands report usage errors (bad option, missing argument, bad value) as one
    ``error: ...`` line with exit status 2 instead of click's usage block."""

    def make_context(
        self, info_name: str | None, args: list[str], parent: click.Context | None = None, **extra: Any
    ) -> click.Context:
        """The group's own options (``wbdata --bogus``)."""
        try:
            return super().make_context(info_name, args, parent, **extra)
        except _NO_ARGS_IS_HELP:  # a group called bare prints its help: that is not an error line
            raise
        except click.ClickException as exc:
            fail(usage_message(exc), exc.exit_code)

    def invoke(self, ctx: click.Context) -> Any:
        """Every subcommand's parsing and body (``wbdata qa -o DIR``, ``wbdata nosuch``), nested groups included:
        usage errors and the errors of :func:`one_line_errors` become one line."""
        try:
            with one_line_errors():
                return super().invoke(ctx)
        except _NO_ARGS_IS_HELP:
            raise
        except click.ClickException as exc:
            fail(usage_message(exc), exc.exit_code)


_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())  # click >= 8.2


def output_path_problem(path: Path, *, directory: bool = False) -> str | None:
    """Why ``path`` cannot be written as an output file (or, with ``directory``, an output directory); None when
    it can. Missing parent directories are fine (the writers create them); the nearest existing one must be a
    writable directory."""
    try:
        if path.exists() and path.is_dir() != directory:
            return "is a directory" if not directory else "exists and is not a directory"
        ancestor = path if directory else path.parent
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            return f"{ancestor} is not a directory"
        if not os.access(ancestor, os.W_OK | os.X_OK):
            return f"directory {ancestor} is not writable"
    except OSError as exc:
        return os_error_message(exc)
    return None


def check_output_path(path: Path, param_hint: str, *, directory: bool = False) -> Path:
    """``path`` when it can be written (see :func:`output_path_problem`); else a usage error naming it."""
    problem = output_path_problem(path, directory=directory)
    if problem is not None:
        raise click.BadParameter(f"cannot write {path}: {problem}", param_hint=param_hint)
    return path


class OutputPath(click.Path):
    """The type of an output file option (``-o``): a path that can be written, checked before the command runs."""

    def __init__(self, **kwargs: Any):
        super().__init__(dir_okay=False, path_type=Path, **kwargs)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        path = Path(os.fsdecode(super().convert(value, param, ctx)))  # path_type=Path: a Path already
        problem = output_path_problem(path)
        if problem is not None:
            self.fail(f"cannot write {path}: {problem}", param, ctx)
        return path
