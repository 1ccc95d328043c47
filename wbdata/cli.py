"""The ``wbdata`` command line: the group and the registration of its commands (each in ``wbdata/commands/``).

Exit status: 0 success; 1 some input was rejected, or an operation failed on bad data or on the machine (a full disk:
reported as such, never recorded as the input's fault; the rest still went in);
2 usage error (bad option, missing argument); 3 the Ray cluster cannot be reached or was lost mid-run. Errors in
input data are printed as one line, never a traceback: the group applies that contract to every command
(``wbdata.commands._errors.OneLineUsageGroup``).
"""

from __future__ import annotations

import click

from wbdata import __version__
from wbdata.commands._errors import OneLineUsageGroup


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

    \b
    Exit status: 0 ok; 1 an input rejected or an operation failed; 2 usage error;
    3 the Ray cluster unreachable or lost mid-run (what finished is recorded: run again to resume).
    """


def _register_commands() -> None:
    """Every command, one module each (``wbdata/commands/``), in the order ``wbdata --help`` lists them."""
    from wbdata.commands.captures import captures
    from wbdata.commands.dataset import datasets, publish
    from wbdata.commands.demo import demo
    from wbdata.commands.export_smpl import export_smpl
    from wbdata.commands.formats import formats
    from wbdata.commands.gate import gate_map
    from wbdata.commands.ingest import ingest
    from wbdata.commands.init import init
    from wbdata.commands.model import evaluate, predict, train
    from wbdata.commands.qa import qa
    from wbdata.commands.render import render
    from wbdata.commands.retarget import retarget
    from wbdata.commands.uwbc import export_native, label_uwbc

    for command in (
        init,
        ingest,
        captures,
        export_smpl,
        formats,
        demo,
        retarget,
        label_uwbc,
        export_native,
        gate_map,
        publish,
        datasets,
        qa,
        render,
        train,
        predict,
        evaluate,
    ):
        cli.add_command(command)


_register_commands()


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="wbdata")


if __name__ == "__main__":
    main()
