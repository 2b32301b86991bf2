"""Several validation scenarios in one call: the files (or folders of them) to run, one
validation each, one summary table and the JUnit XML test suites (orchestrate.validation.junit).

A mistake in one scenario (a user error) is reported and the others still run; the exit
status is then 2. Otherwise it is 1 when any signal failed or any run stopped early, else 0.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from orchestrate.errors import Location, UserError
from orchestrate.validation.compare import ValidationResult, validate_scenario
from orchestrate.validation.junit import Suite, check_case, error_case

SCENARIO_SUFFIXES = (".yaml", ".yml")


@dataclass
class Entry:
    file: Path
    result: ValidationResult | None = None
    error: UserError | None = None
    wall_time: float = 0.0

    @property
    def name(self) -> str:
        return self.file.stem

    @property
    def passed(self) -> bool:
        return self.error is None and self.result is not None and self.result.passed


def scenario_files(paths: Sequence[Path]) -> list[Path]:
    """The scenario files named, a folder standing for the *.yaml files in it (sorted)."""
    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.suffix in SCENARIO_SUFFIXES)
            if not found:
                raise UserError(f"the folder {path} holds no scenario (*.yaml)", Location(path),
                                "name a folder of validation scenarios, or the files")
            files.extend(found)
        elif path.exists():
            files.append(path)
        else:
            raise UserError(f"{path} does not exist", Location(path),
                            "name a scenario file or a folder of them")
    return list(dict.fromkeys(files))


def out_dir(root: Path | None, file: Path, several: bool) -> Path | None:
    """--out DIR: the one scenario's folder, or DIR/<scenario> for several."""
    if root is None:
        return None
    return root / file.stem if several else root


def validate_all(files: Sequence[Path], out: Path | None = None, plot: bool = True,
                 keep_going: bool = True, report: bool = False,
                 each: Callable[[Entry], object] = lambda entry: None, loop: str = "c"
                 ) -> list[Entry]:
    """Validate each file in turn (each(entry) after each one); with keep_going a user error
    is kept in its Entry (else it is raised)."""
    entries = []
    for file in files:
        entry = Entry(file)
        wall = time.perf_counter()
        try:
            entry.result = validate_scenario(file, out_dir(out, file, len(files) > 1), plot=plot,
                                             report=report, loop=loop)
        except UserError as exc:
            if not keep_going:
                raise
            entry.error = exc
        entry.wall_time = time.perf_counter() - wall
        entries.append(entry)
        each(entry)
    return entries


def exit_status(entries: Sequence[Entry]) -> int:
    if any(e.error is not None for e in entries):
        return 2
    return 0 if all(e.passed for e in entries) else 1


def summary_table(entries: Sequence[Entry]) -> str:
    rows = [("scenario", "signals", "passed", "worst of allowed", "wall [s]", "result")]
    for e in entries:
        if e.error is not None:
            rows.append((e.name, "-", "-", "-", f"{e.wall_time:.2f}", "ERROR"))
            continue
        assert e.result is not None
        checks = e.result.checks
        worst = max((c.worst_margin for c in checks), default=float("nan"))
        verdict = "pass" if e.passed else ("FAIL" if e.result.run.ok else "STOPPED")
        rows.append((e.name, str(len(checks)), str(sum(c.passed for c in checks)),
                     f"{worst:.3g}", f"{e.wall_time:.2f}", verdict))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def junit_suites(entries: Sequence[Entry]) -> list[Suite]:
    suites = []
    for e in entries:
        suite = Suite(e.name, time=e.wall_time, file=str(e.file))
        if e.error is not None:
            suite.cases.append(error_case(e.name, str(e.error), "scenario"))
        elif e.result is not None:
            if not e.result.run.ok:
                suite.cases.append(error_case(e.name, e.result.run.summary(), "run",
                                              e.result.run.wall_time))
            share = e.result.run.wall_time / max(1, len(e.result.checks))
            suite.cases.extend(check_case(e.name, c, share) for c in e.result.checks)
        suites.append(suite)
    return suites
