"""The fit: weighted nonlinear least squares on (measured - simulated) / sigma at the data's
sample times, by scipy's bounded trust-region method (``least_squares``, ``method='trf'``)
with the exact Jacobian from the forward sensitivities. The optimiser works on the scaled
quantities value / scale (orchestrate.estimate.problem.Free.scale), so magnitudes do not
matter. A trial point the FMU cannot simulate gives non-finite residuals: the trust region
rejects it and shrinks. Multistart: further starts from a seeded Latin hypercube over the
bounds; each is fitted, the best kept.

Growing horizon (``method.horizon: growing``, the default): a single-shooting simulation
that starts far from the data drifts away from them (the azimuth integrates every error), and
the cost becomes a maze of small steps. So each start is first fitted to the data's first
2.5 s, then 5 s, 10 s, ... (windows up to half the longest experiment), each fit starting
from the last, and finally to all the data; only the last fit's result counts. Experiments
shorter than 5 s start from a fifth of the longest (windows of 2.5 s: 0.5 s, 1 s, all).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.stats import qmc

from orchestrate.estimate.problem import ExperimentData, Problem
from orchestrate.estimate.sensitivities import Bank, Experiment, SimulationFailed

FloatArray = NDArray[np.float64]


@dataclass
class Evaluation:
    residuals: FloatArray                 # weighted, all fitted experiments
    jacobian: FloatArray | None           # d residuals / d scaled quantities
    simulated: dict[str, FloatArray]      # experiment -> nt x ny


@dataclass
class StartResult:
    start: FloatArray                     # scaled
    theta: FloatArray | None = None       # scaled solution
    cost: float = math.inf                # 0.5 * sum of squared weighted residuals
    converged: bool = False
    iterations: int = 0
    message: str = ""
    active: FloatArray | None = None      # -1 at lower bound, 1 at upper, 0 free


@dataclass
class FitResult:
    problem: Problem
    theta: FloatArray                     # scaled solution of the best start
    best: StartResult
    starts: list[StartResult]
    evaluation: Evaluation                # residuals and Jacobian at the solution
    simulations: int
    seconds: float
    method: str = "sensitivities"
    workers: int = 1                      # processes the whole simulations ran on
    predictions: dict[str, FloatArray] = field(default_factory=dict)   # validation experiments


class Objective:
    """Weighted residuals and their Jacobian at scaled points; one simulation per experiment
    gives both (cached for the last point)."""

    def __init__(self, problem: Problem, bank: Bank, tolerance: float,
                 finite_differences: bool = False):
        self.problem = problem
        self.bank = bank
        self.tolerance = tolerance
        self.scales = np.array([f.scale for f in problem.free])
        self.n_p = problem.n_parameters
        self.simulations = 0
        self._key: bytes | None = None
        self._value: Evaluation | None = None
        self.experiments = {e.name: Experiment(e.times, e.inputs, [v.vr for v in e.outputs])
                            for e in problem.experiments}
        self.size = sum(e.measured.size for e in problem.fitted)
        self.finite_differences = finite_differences

    def physical(self, theta: FloatArray) -> FloatArray:
        return theta * self.scales

    def _x0(self, e: ExperimentData, values: FloatArray) -> FloatArray:
        x0 = e.x0.copy()
        for i in e.free:
            x0[self.problem.free[i].state] = values[i]   # type: ignore[index]
        return x0

    def simulate(self, theta: FloatArray, experiments: list[ExperimentData],
                 sensitivities: bool) -> Evaluation:
        values = self.physical(theta)
        first = experiments[0]
        self.bank.set(values[:self.n_p], self._x0(first, values), first.inputs[0])
        residuals, blocks, simulated = [], [], {}
        nx = len(first.x0)
        for e in experiments:
            x0 = self._x0(e, values)
            s0 = None
            sensitivities = sensitivities and self.bank.sensitivities
            if sensitivities:
                s0 = np.zeros((nx, self.n_p + len(e.free)))
                for j, i in enumerate(e.free):
                    s0[self.problem.free[i].state, self.n_p + j] = self.scales[i]
            self.simulations += 1
            tr = self.bank.simulate(self.experiments[e.name], x0, s0, self.scales,
                                    self.tolerance, self.tolerance)
            simulated[e.name] = tr.y
            residuals.append(((e.measured - tr.y) / e.sigma).ravel())
            if sensitivities:
                block = np.zeros((e.measured.size, len(self.problem.free)))
                dy = -tr.dy / e.sigma[None, :, None]
                flat = dy.reshape(e.measured.size, -1)
                block[:, :self.n_p] = flat[:, :self.n_p]
                for j, i in enumerate(e.free):
                    block[:, i] = flat[:, self.n_p + j]
                blocks.append(block)
        return Evaluation(np.concatenate(residuals), np.vstack(blocks) if blocks else None,
                          simulated)

    def evaluate(self, theta: FloatArray) -> Evaluation | None:
        key = np.asarray(theta, dtype=np.float64).tobytes()
        if key != self._key:
            self._key = key
            try:
                self._value = self.simulate(theta, self.problem.fitted,
                                            not self.finite_differences)
            except SimulationFailed:
                self._value = None
        return self._value

    def residuals(self, theta: FloatArray) -> FloatArray:
        value = self.evaluate(theta)
        return value.residuals if value is not None else np.full(self.size, np.nan)

    def jacobian(self, theta: FloatArray) -> FloatArray:
        value = self.evaluate(theta)
        if value is None or value.jacobian is None:
            return np.full((self.size, len(self.problem.free)), np.nan)
        return value.jacobian


def starts(problem: Problem) -> list[FloatArray]:
    """The file's start, then `multistart` Latin-hypercube points over the bounds (scaled;
    free initial states stay at their starts)."""
    scales = np.array([f.scale for f in problem.free])
    first = np.array([f.start for f in problem.free]) / scales
    out = [first]
    count = problem.spec.method.multistart
    if count:
        n_p = problem.n_parameters
        sampler = qmc.LatinHypercube(d=n_p, seed=problem.spec.method.seed)
        lo = np.array([f.lower for f in problem.free[:n_p]])
        hi = np.array([f.upper for f in problem.free[:n_p]])
        for row in qmc.scale(sampler.random(count), lo, hi):
            point = first.copy()
            point[:n_p] = row / scales[:n_p]
            out.append(point)
    return out


def fit_start(objective: Objective, theta0: FloatArray, max_iterations: int) -> StartResult:
    problem = objective.problem
    scales = objective.scales
    lo = np.array([f.lower for f in problem.free]) / scales
    hi = np.array([f.upper for f in problem.free]) / scales
    result = StartResult(start=theta0)
    if objective.evaluate(theta0) is None:
        result.message = "the start cannot be simulated"
        return result
    jac = "2-point" if objective.finite_differences else objective.jacobian
    sol = least_squares(objective.residuals, theta0, jac=jac, bounds=(lo, hi),
                        method="trf", x_scale=1.0, ftol=1e-12, xtol=1e-12, gtol=1e-12,
                        max_nfev=max_iterations)
    result.theta = np.clip(sol.x, lo, hi)
    result.cost = float(sol.cost)
    result.converged = bool(sol.status > 0)
    result.iterations = int(sol.nfev)
    result.message = str(sol.message)
    result.active = sol.active_mask.astype(float)
    return result


HORIZON = 2.5     # seconds: the first window of the growing horizon
#: experiments too short for HORIZON to grow (under 2 * HORIZON) begin at a fifth of the longest
SHORT = 5


def windows(problem: Problem) -> list[float]:
    """The growing horizon's windows (seconds from each experiment's start); the last is
    all the data (inf). The first is method.horizon_start, else 2.5 s; when the longest
    experiment is under 5 s (2.5 s could not grow) a fifth of it: short windows cut from an
    unstable system's record (over 2.5 s the helicopter's arm multiplies an initial error
    4400-fold) are fitted over 0.5 s, 1 s, then all."""
    method = problem.spec.method
    if method.horizon != "growing" or method.shooting == "multiple":
        return [math.inf]
    longest = max(float(e.times[-1] - e.times[0]) for e in problem.fitted)
    first = method.horizon_start or (HORIZON if longest >= 2 * HORIZON else longest / SHORT)
    out, w = [], first
    while w <= longest / 2:
        out.append(w)
        w *= 2
    return [*out, math.inf]


def truncated(problem: Problem, window: float) -> Problem:
    """The problem with each experiment cut to its first `window` seconds."""
    if math.isinf(window):
        return problem
    cut = []
    for e in problem.experiments:
        n = int(np.searchsorted(e.times, e.times[0] + window, side="right"))
        n = max(n, 2)
        cut.append(dataclasses.replace(e, times=e.times[:n], inputs=e.inputs[:n],
                                       measured=e.measured[:n]))
    return dataclasses.replace(problem, experiments=cut)


Objectives = Callable[[Problem], "Objective"]


def fit_growing(problem: Problem, objectives: Objectives, theta0: FloatArray,
                counter: list[int]) -> StartResult:
    """One start through the growing horizon; counter[0] accumulates simulations."""
    method = problem.spec.method
    theta = theta0
    result = StartResult(start=theta0)
    iterations = 0
    for window in windows(problem):
        objective = objectives(truncated(problem, window))
        result = fit_start(objective, theta, method.max_iterations)
        counter[0] += objective.simulations
        iterations += result.iterations
        if result.theta is None:
            break
        theta = result.theta
    result.start = theta0
    result.iterations = iterations
    return result


def fit(problem: Problem, bank: Bank | None, finite_differences: bool = False,
        objectives: Objectives | None = None, method: str | None = None) -> FitResult:
    """Fit every start; the best converged one is the result (the best of all when none
    converged). With the bank: its sensitivities, or (finite_differences) scipy's 2-point
    differences of whole simulations (the benchmark's comparison; the bank may then have no
    sensitivities). objectives: another source of residuals and Jacobians per (truncated)
    problem (orchestrate.estimate.cosim), `method` its name for the results."""
    began = time.perf_counter()
    counter = [0]
    if objectives is None:
        assert bank is not None
        tolerance = problem.spec.method.tolerance

        def objectives(p: Problem) -> Objective:
            return Objective(p, bank, tolerance, finite_differences)
    results = [fit_growing(problem, objectives, s, counter) for s in starts(problem)]
    objective = objectives(problem)
    finished = [r for r in results if r.theta is not None]
    pool = [r for r in finished if r.converged] or finished
    if not pool:
        return FitResult(problem, results[0].start, results[0], results,
                         Evaluation(np.zeros(0), None, {}), counter[0],
                         time.perf_counter() - began)
    best = min(pool, key=lambda r: r.cost)
    assert best.theta is not None
    evaluation = objective.simulate(best.theta, problem.fitted, True)
    predictions = {}
    held_out = [e for e in problem.experiments if e.validation]
    if held_out:
        predictions = objective.simulate(best.theta, held_out, False).simulated
    return FitResult(problem, best.theta, best, results, evaluation,
                     counter[0] + objective.simulations, time.perf_counter() - began,
                     method=method or ("finite-differences" if finite_differences
                                       else "sensitivities"),
                     predictions=predictions)
