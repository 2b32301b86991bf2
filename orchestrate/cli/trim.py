"""``orchestrate trim SCENARIO --instance heli --fix theta=0 --free u1 ... [--out POINT.json]``."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from orchestrate.errors import UserError

DESCRIPTION = (
    "Find an operating point of one instance of a scenario: the free unknowns (states or "
    "inputs) for which every state derivative is zero, by Newton iteration on the FMU's "
    "directional derivatives (finite differences when it provides none). Every state and "
    "input neither fixed nor free keeps the scenario's start value (an input: its stimulus at "
    "the start time). Prints the point with units and the residual; --out writes it as JSON, "
    "which 'orchestrate linearize --at' and a scenario's fmus.<name>.start_from read "
    "(docs/control_design.md).")


def _assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE (e.g. theta=0)")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"{text!r}: the value must be finite")
    return name.strip(), number


def _bound(text: str) -> tuple[str, tuple[float, float]]:
    name, sep, span = text.partition("=")
    lo_text, colon, hi_text = span.partition(":")
    if not sep or not colon or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=LO:HI (e.g. u1=0:10; leave "
                                         "a side empty for no bound)")
    try:
        lo = float(lo_text) if lo_text.strip() else -math.inf
        hi = float(hi_text) if hi_text.strip() else math.inf
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: LO and HI must be numbers") from None
    if not lo <= hi:
        raise argparse.ArgumentTypeError(f"{text!r}: LO must not exceed HI")
    return name.strip(), (lo, hi)


def add_instance_arguments(parser: argparse.ArgumentParser) -> None:
    """SCENARIO, --instance and --finite-differences (shared with linearize)."""
    parser.add_argument("scenario", type=Path, help="scenario YAML file (or .ssp package)")
    parser.add_argument("--instance", metavar="NAME",
                        help="the instance (default: the scenario's only one)")
    parser.add_argument("--finite-differences", action="store_true",
                        help="central differences even when the FMU provides directional "
                             "derivatives")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_instance_arguments(parser)
    parser.add_argument("--fix", type=_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="hold a state or input at VALUE (repeat)")
    parser.add_argument("--free", action="append", default=[], metavar="NAME",
                        help="a state or input to solve for (repeat)")
    parser.add_argument("--bound", type=_bound, action="append", default=[],
                        metavar="NAME=LO:HI",
                        help="allowed range of a free unknown besides the FMU's min/max "
                             "(e.g. u1=0:10); a solution outside it is an error")
    parser.add_argument("--tolerance", type=float, default=1e-9, metavar="TOL",
                        help="largest |dx/dt| accepted at the solution (default 1e-9)")
    parser.add_argument("--out", type=Path, metavar="POINT.json",
                        help="write the operating point as JSON")


def command(args: argparse.Namespace) -> int:
    from orchestrate.control.target import target
    from orchestrate.control.trim import trim
    from orchestrate.results import atomic
    from orchestrate.scenario.point import write_point

    tgt = target(args.scenario, args.instance, args.finite_differences)
    fixed = dict(args.fix)
    if len(fixed) != len(args.fix):
        raise UserError("a variable is fixed twice", None, "give each --fix once")
    result = trim(tgt, fixed, list(args.free), dict(args.bound), args.tolerance)
    print(result.summary())
    if args.out is not None:
        atomic.write_with(args.out, lambda tmp: write_point(result.point, tmp))
        print(f"wrote {args.out}")
    return 0
