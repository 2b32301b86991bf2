"""``orchestrate export-ssp SCENARIO [-o OUT.ssp]``: write a scenario as an SSP package."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """Write a scenario as an SSP 1.0 package (SystemStructure.ssd, and every FMU once in
resources/) that orchestrate, libcosim and Ecos load: 'orchestrate export-ssp scenario.yaml
-o out.ssp' writes it (default: ./<scenario stem>.ssp), 'orchestrate run out.ssp' runs it
(results in results/<package stem>/). Components, connectors, connections, units, parameter
and start values (inline parameter sets named "initial"), start and stop time are stated in
SSP 1.0; the step also in the OSP annotation libcosim reads; the rest of the scenario (step,
tolerance, algorithm, order, step multiples, stimuli, output) in an annotation of type
org.helicopter-fmu.orchestrate, so that reading the package back restores the scenario.
docs/ssp.md describes the package.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario YAML file (or an .ssp package)")
    parser.add_argument("-o", "--out", type=Path, metavar="SSP",
                        help="the package to write (default: ./<scenario stem>.ssp in the "
                             "current directory)")


def command(args: argparse.Namespace) -> int:
    from orchestrate.paths import display_path
    from orchestrate.results.ssp_export import export
    from orchestrate.scenario.load import load_scenario

    scenario = load_scenario(args.scenario)
    out = args.out if args.out is not None else Path.cwd() / f"{args.scenario.stem}.ssp"
    summary = export(scenario, out)
    print(f"wrote {display_path(summary.path)}: {summary.components} components, "
          f"{summary.connections} connections, {summary.bound} bound values; "
          f"{', '.join(summary.resources)}")
    return 0
