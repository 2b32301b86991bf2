"""Command line: ``orchestrate run scenario.yaml [--out DIR]``, ``info X.fmu``,
``plot RESULT``, ``report RESULT_DIR``, ``validate``, ``sweep``, ``export-ssp``, ``trim``,
``linearize``, ``estimate``. One module per command, each with add_arguments(parser) and
command(args) -> exit status; the parser is built from them without importing the library, and
a command imports its library module only when it runs (as fmpy's command line does).

Exit status: 0 success, 1 a run stopped by an FMU (partial results written) or results that
could not be kept (disk full, folder not writable: the file and the cause), 2 a mistake in
the input (one message naming the file, the place and the fix; no traceback), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from orchestrate.errors import OutputError, UserError

# name -> (module in orchestrate.cli, help)
COMMANDS = {
    "run": ("run", "run a scenario (see docs/scenario.md)"),
    "info": ("info", "list an FMU's variables"),
    "plot": ("plot", "plot an existing result (.csv, .parquet or .mat)"),
    "report": ("report", "write report.html for a result folder"),
    "validate": ("validate", "run scenarios and compare them with their references"),
    "sweep": ("sweep", "run a parameter or Monte-Carlo sweep on dask"),
    "export-ssp": ("export_ssp", "write a scenario as an SSP 1.0 package"),
    "trim": ("trim", "find an operating point (equilibrium) of an instance"),
    "linearize": ("linearize", "linearise an instance: A, B, C, D and its modes"),
    "estimate": ("estimate", "fit parameters of an instance to measured data"),
}


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="orchestrate", description="Co-simulation master for FMI 2.0 and 3.0 FMUs (fmpy).")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        module = importlib.import_module(f"orchestrate.cli.{module_name}")
        command = sub.add_parser(name, help=help_text, description=module.DESCRIPTION)
        module.add_arguments(command)
        command.set_defaults(handler=module.command)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
