"""``orchestrate estimate ESTIMATION.yaml [--out DIR] [--workers N | --scheduler ADDRESS]
[--report] [--no-plot]``."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = (
    "Fit parameters (and initial states) of one FMU instance to measured data: weighted "
    "nonlinear least squares with exact gradients from forward sensitivities (Model "
    "Exchange), bounds, 95 % intervals, correlations and identifiability warnings. Writes "
    "estimate.json, parameters.yaml (for a scenario's fmus.<name>.parameters_from) and plots "
    "into DIR (default results/<file name>). Exit 0 when the fit converged, 1 when it did "
    "not, 2 for a mistake in the input (docs/estimation.md).")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("estimation", type=Path, help="estimation YAML file")
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="finite differences of whole simulations (Co-Simulation FMUs) on "
                            "N local dask worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="... on the workers of a running dask scheduler")
    parser.add_argument("--report", action="store_true", help="also write report.html")
    parser.add_argument("--no-plot", action="store_true", help="write no plots")
    parser.add_argument("--design", action="store_true",
                        help="fit nothing: rank the file's candidates by the information "
                             "they would give at the start values (log det of the Fisher "
                             "information, predicted standard errors, worst correlation); "
                             "writes DIR/design.json")


def design(args: argparse.Namespace) -> int:
    from orchestrate.estimate import design as ranking
    from orchestrate.estimate.run import default_out
    from orchestrate.estimate.spec import load_estimation

    spec, src = load_estimation(args.estimation)
    results = ranking.rank(spec, src)
    print(f"design: {spec.description or args.estimation.name} — {len(results)} candidates, "
          "ranked by the log det of the free parameters' Fisher information at the starts")
    print(ranking.table(results, spec))
    path = ranking.write(results, args.out if args.out is not None
                         else default_out(args.estimation))
    print(f"wrote {path}")
    return 0 if all(not r.error for r in results) else 1


def command(args: argparse.Namespace) -> int:
    from orchestrate.estimate.run import run_estimation

    if args.design:
        return design(args)

    if args.workers is not None and args.workers < 1:
        from orchestrate.errors import UserError
        raise UserError(f"--workers {args.workers}: need at least one", None,
                        "give --workers N with N >= 1")
    outcome, files = run_estimation(args.estimation, args.out, plots=not args.no_plot,
                                    report=args.report, workers=args.workers,
                                    scheduler=args.scheduler)
    from orchestrate.estimate.output import summary
    print(summary(outcome))
    if files:
        print(f"wrote {files[0].parent}/: " + ", ".join(f.name for f in files))
    return 0 if outcome.converged else 1
