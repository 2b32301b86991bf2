"""``orchestrate report RESULT_DIR [--out HTML]``: report.html for a result folder."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """\
Write report.html for a folder of results written by 'orchestrate run' (or 'validate'): one
self-contained page (no network; images and styles inline) with the scenario, the system
graph, the provenance (FMU names, GUIDs and SHA-256, tool versions, git commit, command
line), the plots, the metrics, the warnings and the last lines of run.log, and after
'orchestrate validate' its per-signal table and plot.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", type=Path, metavar="RESULT_DIR",
                        help="a folder written by 'orchestrate run'")
    parser.add_argument("--out", type=Path, metavar="HTML",
                        help="the page to write (default: RESULT_DIR/report.html)")


def command(args: argparse.Namespace) -> int:
    from orchestrate.errors import Location, UserError
    from orchestrate.paths import display_path
    from orchestrate.results.report.folder import ReportError, write_dir_report

    if not args.results.is_dir():
        raise UserError(f"{args.results} is not a folder", Location(args.results),
                        "give the folder 'orchestrate run' wrote (results/<scenario>/)")
    try:
        path = write_dir_report(args.results, args.out)
    except ReportError as exc:
        raise UserError(str(exc), Location(args.results),
                        "run the scenario first: orchestrate run SCENARIO --out "
                        f"{display_path(args.results)}") from None
    print(f"wrote {display_path(path)}")
    return 0
