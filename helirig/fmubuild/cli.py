"""Command line of build_fmu.py."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from helirig import ROOT
from helirig.fmubuild.compiler import BuildError
from helirig.fmubuild.docs import interface_markdown
from helirig.fmubuild.interface import InterfaceError, load_interface
from helirig.fmubuild.pipeline import (
    INTERFACE_DIR,
    available_models,
    build_fmu,
    build_test_fmus3,
    fmi3_test_fmu_names,
)

DOCS = ROOT / "docs" / "interfaces.md"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="build_fmu.py",
        description="Generate, compile and pack the project's FMUs (FMI 2.0 in DIR, FMI 3.0 "
                    "in DIR/fmi3; Model Exchange and Co-Simulation in one binary).")
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"FMUs to build (default: all of {', '.join(available_models())})")
    parser.add_argument("--out", type=Path, default=ROOT / "build",
                        help="folder for the .fmu files (default: build/)")
    parser.add_argument("--fmi", choices=("2", "3", "all"), default="all",
                        help="FMI version(s) to build (default: all: FMI 2.0 FMUs in DIR, "
                             "FMI 3.0 ones in DIR/fmi3)")
    parser.add_argument("--docs", action="store_true",
                        help="also write docs/interfaces.md from the interface tables")
    parser.add_argument("--test-fmus", type=Path, metavar="DIR",
                        help=f"only build the framework's FMI 3.0 test FMUs "
                             f"({', '.join(fmi3_test_fmu_names())}, tests/fmus/fmi3/) into "
                             f"DIR/fmi3; they are not product FMUs")
    parser.add_argument("--check-generated", action="store_true",
                        help="only check that the generated C under fmu_src/ is up to date "
                             "(exit 1 when stale); build nothing")
    return parser


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    from helirig import codegen

    try:
        if args.check_generated:
            stale = codegen.stale_generated()
            for path in stale:
                print(f"stale: {path.relative_to(ROOT)} (run python build_fmu.py)")
            return 1 if stale else 0
        if args.test_fmus is not None:
            unknown = sorted(set(args.names) - set(fmi3_test_fmu_names()))
            if unknown:
                print(f"build_fmu.py: unknown test FMU(s) {', '.join(unknown)}; known: "
                      f"{', '.join(fmi3_test_fmu_names())}", file=sys.stderr)
                return 2
            for name, fmu in build_test_fmus3(args.test_fmus.resolve(),
                                              args.names or None).items():
                print(f"built test FMU {name}: {fmu}")
            return 0
        names = args.names or available_models()
        unknown = sorted(set(names) - set(available_models()))
        if unknown:
            print(f"build_fmu.py: unknown FMU(s) {', '.join(unknown)}; known: "
                  f"{', '.join(available_models())}", file=sys.stderr)
            return 2
        for path in codegen.write_generated():
            print(f"regenerated {path.relative_to(ROOT)}")
        if args.docs:
            interfaces = [load_interface(INTERFACE_DIR / f"{n}.toml") for n in available_models()]
            DOCS.write_text(interface_markdown(interfaces), encoding="utf-8")
            print(f"wrote {DOCS.relative_to(ROOT)}")
        versions = (2, 3) if args.fmi == "all" else (int(args.fmi),)
        for version in versions:
            for name in names:
                result = build_fmu(name, args.out.resolve(), fmi_version=version)
                print(f"built {result.fmu} ({', '.join(result.platforms)} + sources)")
                for line in result.skipped:
                    print(f"  not built for {line}")
    except (BuildError, InterfaceError) as exc:
        print(f"build_fmu.py: {exc}", file=sys.stderr)
        return 2
    return 0
