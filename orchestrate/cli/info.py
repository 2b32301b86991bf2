"""``orchestrate info X.fmu``: an FMU's interface as a table."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("fmu", type=Path, help="the .fmu file")


def command(args: argparse.Namespace) -> int:
    from orchestrate.fmi.info import describe

    print(describe(args.fmu))
    return 0
