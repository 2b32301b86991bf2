"""``orchestrate plot RESULT [--out PNG]``: plot an existing result (.csv, .parquet, .mat)."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """\
Plot a result file written by 'orchestrate run' (.csv, .parquet or .mat) by meaning: a
connected pair drawn once, each instance's outputs with the connections and stimuli that feed
or read them (from the run's <name>.json next to the file), or the scenario's stated panels.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("result", type=Path,
                        help="a result file written by 'orchestrate run' (.csv with its .json, "
                             ".parquet or .mat)")
    parser.add_argument("--out", type=Path, metavar="PNG",
                        help="PNG to write (default: next to the result)")


def command(args: argparse.Namespace) -> int:
    import json

    from orchestrate.errors import Location, UserError
    from orchestrate.results.formats import ResultError, read_result
    from orchestrate.results.panel_plot import plot_by_meaning
    from orchestrate.results.report.folder import specs_of, wiring_of

    try:
        data, signals = read_result(args.result)
    except ResultError as exc:
        raise UserError(str(exc), Location(args.result),
                        "give a .csv, .parquet or .mat file written by 'orchestrate run'") \
            from None
    try:
        meta = json.loads(args.result.with_suffix(".json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        meta = {}
    out = args.out or args.result.with_suffix(".png")
    plot_by_meaning(data, [s for s in signals if s.name != "time"], wiring_of(meta),
                    specs_of(meta), out, title=args.result.stem)
    print(f"wrote {out}")
    return 0
