"""Running a scenario and comparing its result with the scenario's reference trajectories.
Every reference signal is checked two ways: explicit tolerances (|y - ref| <= abs +
rel*|ref| at every reference point) and the FMI cross-check tube (fmpy's validate_signal).
The report is a table, a JSON summary and a plot of result, reference and tube.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.util import validate_signal
from numpy.typing import NDArray

from orchestrate.errors import Location, UserError
from orchestrate.results import atomic
from orchestrate.results.files import RunResult, run_scenario
from orchestrate.run.recorder import CsvError, read_csv
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.schema import Scenario, Validation

FloatArray = NDArray[np.float64]
Reference = tuple[Validation, Path, NDArray[np.void]]   # settings, file, its columns


@dataclass(frozen=True)
class SignalCheck:
    """The comparison of one signal with its reference."""

    reference_column: str
    result_column: str
    max_abs_error: float
    at_time: float
    worst_margin: float        # max over points of |y - ref| / (abs + rel*|ref|)
    tolerance_abs: float
    tolerance_rel: float
    tube_outliers: int | None  # None: tube test off
    time: FloatArray
    reference: FloatArray
    result: FloatArray
    tube: tuple[FloatArray, FloatArray, FloatArray] | None

    @property
    def passed_tolerance(self) -> bool:
        return self.worst_margin <= 1.0

    @property
    def passed(self) -> bool:
        return self.passed_tolerance and not self.tube_outliers


@dataclass(frozen=True)
class ValidationResult:
    run: RunResult
    checks: list[SignalCheck]
    files: list[Path]
    note: str | None = None      # e.g. the run ended before the reference

    @property
    def passed(self) -> bool:
        return self.run.ok and bool(self.checks) and all(c.passed for c in self.checks)


def _early_end(scen: Scenario, run: RunResult, reference: NDArray[np.void]) -> str | None:
    """What a run that an FMU ended before the reference's end means for the comparison."""
    ended = run.termination
    if ended is None or not len(reference) or not len(run.data):
        return None
    end = float(run.data["time"][-1])
    rest = int(np.count_nonzero(reference["time"] > end + 1e-12))
    if not rest:
        return None
    assert scen.validation is not None
    if scen.validation.allow_early_termination:
        return (f"{ended.instance} ended the run at t = {end!r}: compared up to that time "
                f"({rest} reference rows after it not compared; allow_early_termination)")
    return (f"{ended.instance} ended the run at t = {end!r}; the reference's {rest} rows "
            f"after it have no result and fail (set validation.allow_early_termination: "
            f"true to compare up to that time)")


def _reference(scenario: Scenario) -> Reference:
    validation = scenario.validation
    if validation is None:
        raise UserError("the scenario has no 'validation' section",
                        Location(scenario.file),
                        "add validation: {reference: <name>_ref.csv, instance: <name>}")
    path = (scenario.source.base_dir / validation.reference).resolve()
    where = scenario.where("validation", "reference")
    if not path.is_file():
        raise UserError(f"the reference {path} does not exist", where,
                        "regenerate the references: python -m helirig.reference.make")
    try:
        return validation, path, read_csv(path)
    except CsvError as exc:
        raise UserError(str(exc), where, "give a CSV in the cross-check layout") from None


def _columns(scenario: Scenario, validation: Validation, reference: NDArray[np.void],
             recorded: tuple[str, ...], ref_path: Path) -> list[tuple[str, str]]:
    """(reference column, result column) pairs."""
    names = [n for n in (reference.dtype.names or ()) if n != "time"]
    wanted = validation.signals if validation.signals is not None else names
    pairs = []
    for i, column in enumerate(wanted):
        if column not in names:
            raise UserError(f"{ref_path.name} has no column {column!r} (it has "
                            f"{', '.join(names)})", scenario.where("validation", "signals", i),
                            "name a column of the reference")
        target = column if column in recorded else (
            f"{validation.instance}.{column}" if validation.instance else column)
        if target not in recorded:
            raise UserError(f"the reference column {column!r} has no recorded signal "
                            f"{target!r} to compare with",
                            scenario.where("validation"),
                            "set validation.instance, or record the signal (output.record)")
        pairs.append((column, target))
    return pairs


def compare(scenario: Scenario, run: RunResult,
            loaded: Reference | None = None) -> list[SignalCheck]:
    """Check every reference signal of the scenario against the run's result (loaded: the
    scenario's reference when it was read already)."""
    validation, ref_path, reference = loaded or _reference(scenario)
    data = run.data
    if run.termination is not None and validation.allow_early_termination and len(data):
        # an FMU ended the run: compare up to that time (the rows after it are not run)
        reference = reference[reference["time"] <= data["time"][-1] + 1e-12]
    recorded = tuple(data.dtype.names or ())
    t_ref = np.asarray(reference["time"], dtype=float)
    t_res = np.asarray(data["time"], dtype=float)
    checks = []
    for column, target in _columns(scenario, validation, reference, recorded, ref_path):
        tol = validation.tolerances.get(column, validation.tolerance)
        y_ref = np.asarray(reference[column], dtype=float)
        y_res = np.asarray(data[target], dtype=float)
        inside = (t_ref >= t_res[0] - 1e-12) & (t_ref <= t_res[-1] + 1e-12)
        y_at = np.interp(t_ref[inside], t_res, y_res)
        error = np.abs(y_at - y_ref[inside])
        allowed = tol.abs + tol.rel * np.abs(y_ref[inside])
        with np.errstate(divide="ignore", invalid="ignore"):
            margin = np.where(allowed > 0, error / allowed, np.where(error > 0, np.inf, 0.0))
        if not inside.all():
            margin = np.append(margin, np.inf)     # the run did not cover the reference
        worst = int(np.argmax(error)) if error.size else 0
        tube = None
        outliers = None
        if validation.tube is not None:
            band_t, band_lo, band_hi, out = validate_signal(
                t_res, y_res, t_ref.copy(), y_ref, num=validation.tube.num or len(t_ref),
                dx=validation.tube.dx, dy=validation.tube.dy)
            tube = (band_t, band_lo, band_hi)
            outliers = int(np.count_nonzero(out))
        checks.append(SignalCheck(
            reference_column=column, result_column=target,
            max_abs_error=float(error[worst]) if error.size else float("inf"),
            at_time=float(t_ref[inside][worst]) if error.size else float("nan"),
            worst_margin=float(np.max(margin)) if margin.size else float("inf"),
            tolerance_abs=tol.abs, tolerance_rel=tol.rel, tube_outliers=outliers,
            time=t_ref, reference=y_ref, result=np.interp(t_ref, t_res, y_res), tube=tube))
    return checks


def table(checks: list[SignalCheck]) -> str:
    rows = [("signal", "max |error|", "at t", "allowed (abs + rel*|ref|)", "of allowed",
             "tube outliers", "result")]
    for c in checks:
        rows.append((c.result_column, f"{c.max_abs_error:.3g}", f"{c.at_time:.4g}",
                     f"{c.tolerance_abs:.3g} + {c.tolerance_rel:.3g}*|ref|",
                     f"{c.worst_margin:.3g}",
                     "off" if c.tube_outliers is None else str(c.tube_outliers),
                     "pass" if c.passed else "FAIL"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def plot_checks(checks: list[SignalCheck], out: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(checks), 2, figsize=(12, 2.2 * len(checks) + 0.8),
                             squeeze=False, sharex=True,
                             gridspec_kw={"width_ratios": [3, 2]})
    for (left, right), c in zip(axes, checks, strict=True):
        if c.tube is not None:
            left.fill_between(c.tube[0], c.tube[1], c.tube[2], color="0.85", label="tube")
        left.plot(c.time, c.reference, color="k", lw=1.0, label="reference")
        left.plot(c.time, c.result, color="tab:orange", lw=0.8, ls="--", label="result")
        left.set_ylabel(c.result_column, fontsize=8)
        allowed = c.tolerance_abs + c.tolerance_rel * np.abs(c.reference)
        # errors below double precision of the signal are shown at that floor
        floor = 1e-16 * max(1.0, float(np.max(np.abs(c.reference))))
        right.semilogy(c.time, np.maximum(np.abs(c.result - c.reference), floor),
                       color="tab:blue", lw=0.8, label="|error|")
        right.semilogy(c.time, np.maximum(allowed, floor), color="tab:red", lw=0.8,
                       label="allowed")
        right.set_ylim(bottom=floor / 2)
        right.set_title("pass" if c.passed else "FAIL", fontsize=8, loc="right",
                        color="tab:green" if c.passed else "tab:red")
    axes[0][0].legend(fontsize=7, loc="upper right")
    axes[0][1].legend(fontsize=7, loc="upper right")
    axes[-1][0].set_xlabel("time [s]")
    axes[-1][1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    try:
        atomic.write_with(out, lambda tmp: fig.savefig(tmp, format="png", dpi=100,
                                                       metadata={"Software": None}))
    finally:
        plt.close(fig)


def validate_scenario(scenario: Scenario | str | Path, out_dir: str | Path | None = None,
                      plot: bool = True, report: bool = False, loop: str = "c"
                      ) -> ValidationResult:
    """Run the scenario, compare it with its reference, write the report files (and with
    report=True report.html, the validation's table and plot included). loop: the step
    loop, "c" or "python" (runner.simulate)."""
    scen = load_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    reference = _reference(scen)                       # user errors before running
    run = run_scenario(scen, out_dir, plot=False, loop=loop)
    checks = compare(scen, run, reference) if run.ok else []
    result = ValidationResult(run=run, checks=checks, files=[],
                              note=_early_end(scen, run, reference[2]))
    folder = run.out_dir
    stem = run.name or scen.source.name
    summary = folder / f"{stem}_validation.json"
    atomic.write_text(summary, json.dumps({
        "scenario": str(scen.file) if scen.file else stem,
        "passed": result.passed,
        "note": result.note,
        "signals": [{"signal": c.result_column, "max_abs_error": c.max_abs_error,
                     "at_time": c.at_time, "of_allowed": c.worst_margin,
                     "tube_outliers": c.tube_outliers, "passed": c.passed,
                     "reference_column": c.reference_column,
                     "tolerance_abs": c.tolerance_abs, "tolerance_rel": c.tolerance_rel}
                    for c in checks],
    }, indent=2) + "\n")
    result.files.append(summary)
    if plot and checks:
        png = folder / f"{stem}_validation.png"
        plot_checks(checks, png, f"{stem}: result vs reference")
        result.files.append(png)
    if report:
        from orchestrate.results.report.folder import write_dir_report  # matplotlib

        result.files.append(write_dir_report(folder))
    return result
