"""What an estimation writes: the summary table, ``estimate.json``, ``parameters.yaml`` (a
scenario fragment that ``fmus.<name>.parameters_from`` reads) and, with --report,
``report.html`` (the run report's renderer). Plots are orchestrate.estimate.plots."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.estimate.fit import FitResult
from orchestrate.estimate.problem import ExperimentData, Free
from orchestrate.estimate.statistics import Estimate, Statistics
from orchestrate.results import atomic

FloatArray = NDArray[np.float64]


@dataclass
class Outcome:
    """A finished estimation: the fit, its statistics, the residual tables."""

    fit: FitResult
    stats: Statistics | None
    residuals: dict[str, dict[str, dict[str, float]]]
    validation: dict[str, dict[str, dict[str, float]]]
    status: str                      # converged | not converged | failed

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def free(self) -> list[Free]:
        """The reported quantities (multiple shooting's segment states are not)."""
        return [f for f in self.fit.problem.free if f.segment == 0]


def residual_table(e: ExperimentData, simulated: FloatArray) -> dict[str, dict[str, float]]:
    out = {}
    for j, signal in enumerate(e.signals):
        rms = float(np.sqrt(np.mean((e.measured[:, j] - simulated[:, j]) ** 2)))
        out[signal] = {"rms": rms, "rms_over_sigma": rms / float(e.sigma[j])}
    return out


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _estimate_json(e: Estimate) -> dict[str, Any]:
    return {"value": e.value, "std": _number(e.std),
            "ci95": [_number(e.ci95[0]), _number(e.ci95[1])], "start": e.start,
            "at_bound": e.at_bound}


def to_json(outcome: Outcome) -> dict[str, Any]:
    fit, stats = outcome.fit, outcome.stats
    problem = fit.problem
    parameters: dict[str, Any] = {}
    initial: dict[str, dict[str, Any]] = {}
    if stats is not None:
        for free, est in zip(outcome.free, stats.estimates, strict=True):
            if free.experiment is None:
                parameters[free.name] = _estimate_json(est)
            else:
                state = free.name.split(".", 1)[1]
                initial.setdefault(free.experiment, {})[state] = _estimate_json(est)
    corr = stats.correlation if stats is not None else np.zeros((0, 0))
    return {
        "status": outcome.status,
        "description": problem.spec.description,
        "instance": problem.spec.instance,
        "parameters": parameters,
        "initial_states": initial,
        "correlation": {"names": [f.name for f in outcome.free],
                        "matrix": [[_number(c) for c in row] for row in corr]},
        "identifiability": {
            "condition_number": _number(stats.condition_number) if stats else None,
            "singular_values": stats.singular_values if stats else [],
            "flat_directions": stats.flat_directions if stats else [],
            "warnings": stats.warnings if stats else []},
        "residuals": outcome.residuals,
        "validation": outcome.validation,
        "cost": _number(fit.best.cost),
        "iterations": fit.best.iterations,
        "simulations": fit.simulations,
        "jacobian": fit.method,
        "workers": fit.workers,
        "tolerance": problem.spec.method.tolerance,
        "shooting": problem.spec.method.shooting,
        "starts": [{"start": (s.start[:len(outcome.free)]
                              * np.array([f.scale for f in outcome.free])).tolist(),
                    "cost": _number(s.cost), "converged": s.converged, "message": s.message}
                   for s in fit.starts],
        "seconds": fit.seconds,
    }


def parameters_yaml(outcome: Outcome) -> str:
    """The fitted parameters as a scenario fragment (what parameters_from reads)."""
    problem = outcome.fit.problem
    lines = [f"# fitted by orchestrate estimate ({outcome.status}); "
             f"fmus.{problem.spec.instance}.parameters_from: parameters.yaml reads this",
             "parameters:"]
    assert outcome.stats is not None
    for free, est in zip(outcome.free, outcome.stats.estimates, strict=True):
        if free.experiment is None:
            lines.append(f"  {free.name}: {est.value!r}")
    return "\n".join(lines) + "\n"


def _g(x: float, digits: int = 6) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else "—"


def summary(outcome: Outcome) -> str:
    fit, stats = outcome.fit, outcome.stats
    problem = fit.problem
    lines = [f"estimate: {problem.spec.description or problem.spec.instance} — {outcome.status}",
             f"  {fit.simulations} simulations, {fit.best.iterations} iterations, cost "
             f"{_g(fit.best.cost)}, Jacobian by {fit.method}"
             + (" of whole simulations" if fit.method == "finite-differences" else "")
             + (f" on {fit.workers} dask workers" if fit.workers > 1 else "")
             + f", {fit.seconds:.2f} s"]
    if len(fit.starts) > 1:
        costs = ", ".join(_g(s.cost, 4) if s.theta is not None else "failed"
                          for s in fit.starts)
        lines.append(f"  starts' costs: {costs}")
    if stats is None:
        lines += [f"  {s.message}" for s in fit.starts]
        return "\n".join(lines)
    header = ("parameter", "value", "± std", "95 % interval", "start", "flags")
    rows = [header]
    for est in stats.estimates:
        flag = f"at {est.at_bound} bound (one-sided)" if est.at_bound else ""
        rows.append((est.name, _g(est.value, 7), _g(est.std, 3),
                     f"[{_g(est.ci95[0])}, {_g(est.ci95[1])}]", _g(est.start), flag))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines.append("")
    lines += ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
              for r in rows]
    for title, table in (("residual RMS", outcome.residuals),
                         ("validation (predicted, not fitted)", outcome.validation)):
        if table:
            lines += ["", f"  {title}:"]
            for exp, signals in table.items():
                for signal, v in signals.items():
                    lines.append(f"    {exp} {signal}: {_g(v['rms'], 4)} "
                                 f"({_g(v['rms_over_sigma'], 3)} sigma)")
    if stats.warnings:
        lines += ["", "  warnings:"] + [f"    {w}" for w in stats.warnings]
    return "\n".join(lines)


def write_outputs(outcome: Outcome, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "estimate.json"]
    atomic.write_text(files[0], json.dumps(to_json(outcome), indent=2) + "\n")
    if outcome.stats is not None:
        files.append(out / "parameters.yaml")
        atomic.write_text(files[-1], parameters_yaml(outcome))
    return files


def write_report(outcome: Outcome, out: Path, images: list[tuple[str, bytes]]) -> Path:
    from orchestrate.results.report.html import Image, Report, Table
    from orchestrate.results.report.html import write_report as render_page
    stats = outcome.stats
    problem = outcome.fit.problem
    rows = [[e.name, _g(e.value, 7), _g(e.std, 3), f"[{_g(e.ci95[0])}, {_g(e.ci95[1])}]",
             _g(e.start), e.at_bound or ""] for e in (stats.estimates if stats else [])]
    table = Table(("parameter", "value", "std", "95 % interval", "start", "at bound"), rows,
                  frozenset({1, 2, 4}))
    residual_rows = [[exp, signal, _g(v["rms"], 4), _g(v["rms_over_sigma"], 3),
                      "validation" if exp in outcome.validation else "fitted"]
                     for table_ in (outcome.residuals, outcome.validation)
                     for exp, signals in table_.items() for signal, v in signals.items()]
    report = Report(
        title=f"estimate: {problem.spec.instance}", status="completed",
        passed=outcome.converged, description=problem.spec.description,
        summary=[("status", outcome.status), ("simulations", str(outcome.fit.simulations)),
                 ("Jacobian", outcome.fit.method), ("cost", _g(outcome.fit.best.cost)),
                 ("seconds", f"{outcome.fit.seconds:.2f}")],
        metrics=table,
        validation=Table(("experiment", "signal", "RMS", "RMS / sigma", "role"),
                         residual_rows, frozenset({2, 3})),
        figures=[Image(caption, png) for caption, png in images],
        warnings=stats.warnings if stats else [])
    return render_page(out / "report.html", report)
