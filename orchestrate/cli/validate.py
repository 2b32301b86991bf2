"""``orchestrate validate SCENARIO... | DIR [--junit FILE.xml]``: run scenarios and compare
them with their references."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """Run scenarios and compare their results with their reference trajectories.

``orchestrate validate A.yaml [B.yaml ...] | DIR [--out DIR] [--junit FILE.xml]`` runs each
scenario (a folder stands for the *.yaml files in it), then checks every reference signal
two ways: explicit tolerances (|y - ref| <= abs + rel*|ref| at every reference point) and the
FMI cross-check tube (fmpy's validate_signal). It prints a table per scenario and, for
several, one summary table; writes a plot of result, reference and tube; with --junit a JUnit
XML file (one test case per signal per scenario) for CI test reports. Exit status: 0 every
signal passed, 1 a signal failed or a run stopped early, 2 a mistake in a scenario (the
others still run).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenarios", type=Path, nargs="+", metavar="SCENARIO",
                        help="scenario YAML files with a validation section, or folders of "
                             "them")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="folder for the results (overrides output.dir); with several "
                             "scenarios DIR/<scenario>/")
    parser.add_argument("--junit", type=Path, metavar="FILE.xml",
                        help="write JUnit XML: one test case per signal per scenario")
    parser.add_argument("--report", action="store_true",
                        help="also write report.html per scenario, with the validation")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNGs")
    parser.add_argument("--loop", choices=("c", "python"), default="c",
                        help="the step loop: compiled C (default; Python when no C compiler "
                             "is found) or Python")


def command(args: argparse.Namespace) -> int:
    import sys

    from orchestrate.paths import display_path
    from orchestrate.validation.compare import table
    from orchestrate.validation.junit import write_junit
    from orchestrate.validation.suite import (
        Entry,
        exit_status,
        junit_suites,
        scenario_files,
        summary_table,
        validate_all,
    )

    files = scenario_files(args.scenarios)
    several = len(files) > 1

    def show(entry: Entry) -> None:
        if several:
            print(f"== {display_path(entry.file)}")
        if entry.error is not None:
            print(f"error: {entry.error}", file=sys.stderr, flush=True)
            return
        result = entry.result
        assert result is not None
        print(result.run.summary())
        if result.checks:
            print()
            print(table(result.checks))
        if result.note:
            print(f"  {result.note}")
        for path in result.files:
            print(f"  wrote {display_path(path)}")
        verdict = "passed" if result.passed else "FAILED"
        print(f"validation {verdict}: {sum(c.passed for c in result.checks)} of "
              f"{len(result.checks)} signals within tolerance")
        if several:
            print()

    entries = validate_all(files, args.out, plot=not args.no_plot,
                           keep_going=several or args.junit is not None,
                           report=args.report, each=show, loop=args.loop)
    if several:
        print(summary_table(entries))
        passed = sum(e.passed for e in entries)
        print(f"{passed} of {len(entries)} scenarios passed")
    if args.junit is not None:
        path = write_junit(args.junit, junit_suites(entries))
        print(f"wrote {display_path(path)}")
    return exit_status(entries)
