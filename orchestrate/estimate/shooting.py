"""Multiple shooting (``method: {shooting: multiple, segment: T}``): each fitted experiment is
cut into segments of T seconds; every segment after the first starts from free initial
states (all of them, fitted but not reported), simulated with its own sensitivities, and
continuity residuals (x_end of segment j − x_start of segment j + 1) / w join them, with
w = c · max(1, |x0|) per state: first with c = 1e-4 (loosely joined segments: the trust
region moves freely), then, from that solution, with c = 1e-7 (continuous to that level:
the segment states are then no freer than the one initial state, and the intervals are
single shooting's). For data of unstable or marginally stable systems, where one
simulation from the start drifts off the data. The segments' states start from a
simulation at the start parameters, the measured states replaced by the data at each
segment's start.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from orchestrate.estimate.fit import Evaluation, FitResult, Objective, fit
from orchestrate.estimate.problem import ExperimentData, Free, Problem
from orchestrate.estimate.sensitivities import Bank, Experiment

FloatArray = NDArray[np.float64]
LOOSE, TIGHT = 1e-4, 1e-7


def boundaries(e: ExperimentData, segment: float) -> list[int]:
    """Sample indices where segments start, and the last sample."""
    out = [0]
    t0 = float(e.times[0])
    k = 1
    while True:
        i = int(np.searchsorted(e.times, t0 + k * segment - 1e-9))
        if i >= e.times.size - 1:
            break
        if i > out[-1]:
            out.append(i)
        k += 1
    return [*out, e.times.size - 1]


def with_segments(problem: Problem, bank: Bank) -> Problem:
    """The problem with each fitted experiment's segment states as free quantities (hidden),
    their starts from a simulation at the start parameters with the data's measured states."""
    segment = problem.spec.method.segment
    assert segment is not None
    free = list(problem.free)
    scales = np.array([f.scale for f in free])
    values = np.array([f.start for f in free])
    names = problem.target.iface.names("states")
    experiments = []
    for e in problem.experiments:
        if e.validation:
            experiments.append(e)
            continue
        cuts = boundaries(e, segment)
        x0 = e.x0.copy()
        for i in e.free:
            x0[free[i].state] = free[i].start  # type: ignore[index]
        bank.set(values[:problem.n_parameters], x0, e.inputs[0])
        guess = bank.simulate(Experiment(e.times, e.inputs, [v.vr for v in e.outputs]), x0,
                              None, scales).z
        measured = {names.index(v.name): j for j, v in enumerate(e.outputs)
                    if v.name in names}
        segments = []
        for j, a in enumerate(cuts[1:-1], start=1):
            start = guess[a, :len(names)].copy()
            for state, column in measured.items():
                start[state] = e.measured[a, column]
            first = len(free)
            for k, name in enumerate(names):
                free.append(Free(f"{e.name}.segment{j}.{name}", float(start[k]), -np.inf,
                                 np.inf, max(1.0, abs(float(start[k]))), e.name, k, j))
            segments.append(first)
        experiments.append(dataclasses.replace(e, segments=segments, cuts=cuts))
    return dataclasses.replace(problem, free=free, experiments=experiments)


class ShootingObjective(Objective):
    """Data residuals of every segment and the continuity residuals between them."""

    def __init__(self, problem: Problem, bank: Bank, tolerance: float, continuity: float):
        super().__init__(problem, bank, tolerance)
        self.continuity = continuity
        self.size += sum(len(e.segments) * len(e.x0) for e in problem.fitted)

    def simulate(self, theta: FloatArray, experiments: list[ExperimentData],
                 sensitivities: bool) -> Evaluation:
        if not all(e.cuts for e in experiments):       # validation: one simulation
            return super().simulate(theta, experiments, False)
        values = self.physical(theta)
        n_p, n = self.n_p, len(self.problem.free)
        first = experiments[0]
        self.bank.set(values[:n_p], self._x0(first, values), first.inputs[0])
        nx = len(first.x0)
        data_rows, data_blocks, cont_rows, cont_blocks, simulated = [], [], [], [], {}
        for e in experiments:
            pieces = []
            cuts = e.cuts
            for j in range(len(cuts) - 1):
                a, b = cuts[j], cuts[j + 1]
                last = j == len(cuts) - 2
                if j == 0:
                    x0, own = self._x0(e, values), list(e.free)
                    seeds = [self.problem.free[i].state for i in own]
                else:
                    base = e.segments[j - 1]
                    own = list(range(base, base + nx))
                    x0, seeds = values[base:base + nx].copy(), list(range(nx))
                s0 = np.zeros((nx, n_p + len(own)))
                for c, (i, state) in enumerate(zip(own, seeds, strict=True)):
                    s0[state, n_p + c] = self.scales[i]
                self.simulations += 1
                tr = self.bank.simulate(Experiment(e.times[a:b + 1], e.inputs[a:b + 1],
                                                   [v.vr for v in e.outputs]), x0, s0,
                                        self.scales, self.tolerance, self.tolerance)
                rows = slice(0, b - a + 1 if last else b - a)
                y = tr.y[rows]
                pieces.append(y)
                data_rows.append(((e.measured[a:a + y.shape[0]] - y) / e.sigma).ravel())
                block = np.zeros((y.size, n))
                flat = (-tr.dy[rows] / e.sigma[None, :, None]).reshape(y.size, -1)
                block[:, :n_p] = flat[:, :n_p]
                for c, i in enumerate(own):
                    block[:, i] = flat[:, n_p + c]
                data_blocks.append(block)
                if not last:
                    z = tr.z[-1]
                    nxt = e.segments[j]
                    weight = self.continuity * np.maximum(1.0, np.abs(values[nxt:nxt + nx]))
                    cont_rows.append((z[:nx] - values[nxt:nxt + nx]) / weight)
                    cblock = np.zeros((nx, n))
                    columns = z[nx:].reshape(-1, nx).T          # nx x (n_p + own)
                    cblock[:, :n_p] = columns[:, :n_p] / weight[:, None]
                    for c, i in enumerate(own):
                        cblock[:, i] = columns[:, n_p + c] / weight
                    for k in range(nx):
                        cblock[k, nxt + k] -= self.scales[nxt + k] / weight[k]
                    cont_blocks.append(cblock)
            simulated[e.name] = np.vstack(pieces)
        residuals = np.concatenate(data_rows + cont_rows)
        jacobian = np.vstack(data_blocks + cont_blocks) if sensitivities else None
        return Evaluation(residuals, jacobian, simulated)


def fit_multiple(problem: Problem, bank: Bank) -> FitResult:
    """The two passes: loosely joined segments from every start, then the best one tightly."""
    segmented = with_segments(problem, bank)
    tolerance = problem.spec.method.tolerance
    loose = fit(segmented, bank,
                objectives=lambda p: ShootingObjective(p, bank, tolerance, LOOSE))
    if loose.best.theta is None:
        return loose
    scales = np.array([f.scale for f in segmented.free])
    spec = problem.spec.model_copy(update={"method": problem.spec.method.model_copy(
        update={"multistart": 0})})
    again = dataclasses.replace(
        segmented, spec=spec,
        free=[dataclasses.replace(f, start=float(v)) for f, v in
              zip(segmented.free, loose.theta * scales, strict=True)])
    tight = fit(again, bank, objectives=lambda p: ShootingObjective(p, bank, tolerance, TIGHT))
    tight.problem = segmented
    tight.starts = loose.starts
    tight.simulations += loose.simulations
    tight.seconds += loose.seconds
    tight.best.iterations += loose.best.iterations
    return tight
