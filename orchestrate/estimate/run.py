"""One estimation from its file to its results: read and check the file, bind it to the
FMU and the data, fit, analyse, write."""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from orchestrate.control.evaluator import MODEL_EXCHANGE, EvaluationError
from orchestrate.errors import UserError
from orchestrate.estimate.fit import FitResult, fit
from orchestrate.estimate.output import Outcome, residual_table, write_outputs, write_report
from orchestrate.estimate.problem import Problem, build_problem
from orchestrate.estimate.sensitivities import Bank
from orchestrate.estimate.spec import load_estimation
from orchestrate.estimate.statistics import analyse


def default_out(file: Path) -> Path:
    return Path("results") / file.stem


def estimate_problem(problem: Problem, client: Any | None = None) -> FitResult:
    """Fit: sensitivities for a Model Exchange instance, else finite differences of whole
    Co-Simulation runs (on the dask client's workers when given)."""
    tgt = problem.target
    if tgt.iface.kind != MODEL_EXCHANGE:
        return _estimate_cosim(problem, client)
    time0 = min(float(e.times[0]) for e in problem.experiments)
    try:
        bank = Bank(tgt.definition.model, tgt.iface, tgt.values, problem.parameters, time0,
                    problem.spec.instance)
    except EvaluationError as exc:
        raise UserError(f"{problem.spec.instance}: cannot instantiate the FMU: {exc}",
                        tgt.where) from None
    with bank:
        if problem.spec.method.shooting == "multiple":
            from orchestrate.estimate.shooting import fit_multiple
            return fit_multiple(problem, bank)
        return fit(problem, bank)


def _estimate_cosim(problem: Problem, client: Any | None) -> FitResult:
    from orchestrate.estimate import cosim

    runner = cosim.Runner(client)
    folder = Path(tempfile.mkdtemp(prefix="orchestrate-estimate-"))
    try:
        def objectives(p: Problem) -> cosim.CosimObjective:
            return cosim.CosimObjective(p, runner, folder)
        result = fit(problem, None, objectives=objectives, method="finite-differences")
        if client is not None:
            from orchestrate.sweep.execute import n_workers_of
            result.workers = n_workers_of(client)
        return result
    finally:
        if client is not None:
            client.run(cosim.release)
        cosim.release()
        shutil.rmtree(folder, ignore_errors=True)


def outcome_of(result: FitResult) -> Outcome:
    problem = result.problem
    best = result.best
    if best.theta is None or result.evaluation.jacobian is None:
        return Outcome(result, None, {}, {}, "failed")
    scales = np.array([f.scale for f in problem.free])
    stats = analyse([f.name for f in problem.free], result.theta * scales, scales,
                    np.array([f.start for f in problem.free]),
                    np.array([f.lower for f in problem.free]),
                    np.array([f.upper for f in problem.free]), result.evaluation.jacobian)
    keep = [i for i, f in enumerate(problem.free) if f.segment == 0]
    if len(keep) < len(problem.free):      # multiple shooting: report the marginals
        hidden = {f.name for f in problem.free if f.segment}
        stats = dataclasses.replace(
            stats, estimates=[stats.estimates[i] for i in keep],
            correlation=stats.correlation[np.ix_(keep, keep)],
            flat_directions=[{k: v for k, v in d.items() if k not in hidden}
                             for d in stats.flat_directions],
            warnings=[w for w in stats.warnings if ".segment" not in w])
    residuals = {e.name: residual_table(e, result.evaluation.simulated[e.name])
                 for e in problem.fitted}
    validation = {e.name: residual_table(e, result.predictions[e.name])
                  for e in problem.experiments if e.validation}
    return Outcome(result, stats, residuals, validation,
                   "converged" if best.converged else "not converged")


def run_estimation(file: Path, out: Path | None = None, plots: bool = True,
                   report: bool = False, workers: int | None = None,
                   scheduler: str | None = None) -> tuple[Outcome, list[Path]]:
    spec, src = load_estimation(file)
    problem = build_problem(spec, src)
    if problem.target.iface.kind != MODEL_EXCHANGE and (workers or scheduler):
        from orchestrate.sweep.execute import dask_client
        with dask_client(workers, scheduler) as client:
            outcome = outcome_of(estimate_problem(problem, client))
    else:
        outcome = outcome_of(estimate_problem(problem))
    folder = out if out is not None else default_out(file)
    files = write_outputs(outcome, folder)
    images: list[tuple[str, bytes]] = []
    if (plots or report) and outcome.stats is not None:
        from orchestrate.estimate.plots import write_plots
        images = write_plots(outcome, folder)
        files += [folder / p for p in sorted(p.name for p in folder.glob("*.png"))]
    if report:
        files.append(write_report(outcome, folder, images))
    return outcome, files
