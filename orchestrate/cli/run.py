"""``orchestrate run SCENARIO [--out DIR] [--report] [--realtime [FACTOR]]``: run a scenario
(YAML or SSP package)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
from collections.abc import Iterator
from pathlib import Path

POLICIES = ("catch-up", "skip", "fail")     # orchestrate.run.pacing.POLICIES

DESCRIPTION = ("Run a scenario; results go to results/<scenario>/ unless output.dir or --out "
               "says otherwise.")
LEVELS = {"error": logging.ERROR, "warning": logging.WARNING, "info": logging.INFO,
          "debug": logging.DEBUG}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path,
                        help="scenario YAML file, or an SSP package (.ssp) from export-ssp")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="folder for the results (overrides output.dir)")
    parser.add_argument("--log-level", choices=list(LEVELS), default="warning",
                        help="console level of log messages, the FMUs' included (default: "
                             "warning; run.log always gets everything)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--loop", choices=("c", "python"), default="c",
                        help="the step loop: compiled C (default; Python when no C compiler "
                             "is found, said in the summary) or Python")
    parser.add_argument("--error-estimate", action="store_true",
                        help="run a second time at half the communication step and report "
                             "the estimated coupling error of every recorded signal "
                             "(Richardson, first order: 2 (y(h) - y(h/2)); docs/scenario.md)")
    parser.add_argument("--report", action="store_true",
                        help="also write report.html: one self-contained page with the "
                             "scenario, the system graph, provenance, plots, metrics, "
                             "warnings and the log's last lines")
    parser.add_argument("--realtime", type=_factor, nargs="?", const=1.0, metavar="FACTOR",
                        help="pace the run against the wall clock: FACTOR times real time "
                             "(default 1; 2 = twice as fast)")
    parser.add_argument("--overrun", choices=POLICIES, default="catch-up",
                        help="with --realtime, what a late communication point does: "
                             "catch-up (keep the schedule, run the next points without "
                             "waiting), skip (drop the lost time) or fail (stop the run, exit "
                             "1); default catch-up")


def _factor(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"the real-time factor must be > 0, not {text}")
    return value


@contextlib.contextmanager
def console(level: str) -> Iterator[None]:
    """Log messages (the FMUs' included) to stderr from the given level, for one command."""
    log = logging.getLogger("orchestrate")
    handler = logging.StreamHandler(sys.stderr)
    handler.setLevel(LEVELS[level])
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    saved = (log.level, log.propagate)
    log.addHandler(handler)
    log.setLevel(logging.DEBUG)
    log.propagate = False
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(saved[0])
        log.propagate = saved[1]


def command(args: argparse.Namespace) -> int:
    from orchestrate.results.files import run_scenario
    from orchestrate.run.pacing import Pacer

    pacer = None if args.realtime is None else Pacer(args.realtime, args.overrun)
    with console(args.log_level):
        result = run_scenario(args.scenario, args.out, plot=False if args.no_plot else None,
                              progress=not args.no_progress, report=args.report, pacer=pacer,
                              loop=args.loop, error_estimate=args.error_estimate)
    print(result.summary())
    if result.interrupted:
        return 130
    return 0 if result.ok else 1
