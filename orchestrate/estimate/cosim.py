"""Whole simulations through orchestrate's master (the FMU's Co-Simulation interface, the
instance alone, its inputs driven by the data as table stimuli held between samples), for
FMUs without Model Exchange: the Jacobian is then forward differences of whole simulations,
one per free quantity and experiment it touches, spread over dask workers when asked.

A :class:`Case` is what a process needs to run one experiment (picklable: the scenario as
data, the folder holding the FMU and the input table); :func:`run_case` keeps one system and
its live instances per case in the process (reset between runs).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.errors import Location, UserError
from orchestrate.estimate.fit import Evaluation, Objective
from orchestrate.estimate.problem import ExperimentData, Problem
from orchestrate.estimate.sensitivities import SimulationFailed
from orchestrate.fmi.names import FmuFailure

FloatArray = NDArray[np.float64]
FD_STEP = 1e-6      # forward-difference step of a scaled quantity (times max(1, |q|))


@dataclass(frozen=True)
class Case:
    key: str
    scenario: dict[str, Any]
    base_dir: str
    signals: tuple[str, ...]
    samples: int


def _step(e: ExperimentData, where: Location) -> float:
    steps = np.diff(e.times)
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > 1e-9 * max(1.0, dt):
        raise UserError(f"experiment {e.name}: the samples are not evenly spaced; a "
                        "Co-Simulation fit steps the FMU from sample to sample", where,
                        "resample the data on a uniform time grid")
    return dt


def cases(problem: Problem, folder: Path) -> dict[str, Case]:
    """One case per experiment: its input table in folder, the instance alone."""
    tgt = problem.target
    inst = problem.spec.instance
    model = tgt.definition.model
    parameters = {v.name: x for v, x in tgt.values if v.causality == "parameter"}
    start = {v.name: x for v, x in tgt.values if v.causality != "parameter"}
    out = {}
    folder.mkdir(parents=True, exist_ok=True)
    for i, e in enumerate(problem.experiments):
        dt = _step(e, problem.src.where(("experiments", i, "data")))
        names = [v.name for v in tgt.iface.inputs]
        table = folder / f"{e.name}_inputs.csv"
        rows = np.column_stack([e.times, e.inputs])
        table.write_text(",".join(["time", *names]) + "\n" + "\n".join(
            ",".join(repr(float(v)) for v in row) for row in rows) + "\n", encoding="utf-8")
        known = {**start, **{s.name: float(x) for s, x in zip(tgt.iface.states, e.x0,
                                                               strict=True)}}
        scenario = {
            "fmus": {inst: {"path": str(model.path), "parameters": parameters,
                            "start": known}},
            "experiment": {"start": float(e.times[0]), "stop": float(e.times[-1]), "step": dt,
                           "tolerance": problem.spec.method.tolerance},
            "stimuli": {f"{inst}.{n}": {"type": "table", "file": table.name, "column": n,
                                        "interpolation": "hold"} for n in names},
            "output": {"record": list(e.signals), "interval": dt, "plot": False}}
        key = hashlib.sha256(json.dumps([scenario, str(folder)], sort_keys=True,
                                        default=str).encode()).hexdigest()
        out[e.name] = Case(key, scenario, str(folder), tuple(e.signals), e.times.size)
    return out


_LIVE: dict[str, tuple[Any, Any]] = {}


def run_case(case: Case, overrides: dict[str, float]) -> FloatArray:
    """The recorded signals (samples x signals) of one whole simulation; SimulationFailed
    when the FMU fails or the run ends early."""
    from orchestrate.run.runner import simulate
    from orchestrate.run.system import Instances, build_system
    from orchestrate.scenario.schema import scenario_from_dict

    if case.key not in _LIVE:
        system = build_system(scenario_from_dict(case.scenario, base_dir=case.base_dir))
        _LIVE[case.key] = (system, Instances(system))
    system, live = _LIVE[case.key]
    try:
        run = simulate(system, live, overrides=overrides)
    except FmuFailure as exc:
        live.close()
        del _LIVE[case.key]
        raise SimulationFailed(str(exc)) from None
    if not run.ok or len(run.data) != case.samples:
        raise SimulationFailed(str(run.failure) if run.failure else "the run ended early")
    return np.column_stack([np.asarray(run.data[s], dtype=np.float64) for s in case.signals])


def release() -> None:
    while _LIVE:
        _, (_, live) = _LIVE.popitem()
        live.close()


def _guarded(case: Case, overrides: dict[str, float]) -> FloatArray | None:
    try:
        return run_case(case, overrides)
    except SimulationFailed:
        return None


class Runner:
    """Runs batches of (case, overrides) in this process or on a dask client."""

    def __init__(self, client: Any | None = None):
        self.client = client

    def map(self, jobs: Sequence[tuple[Case, dict[str, float]]]) -> list[FloatArray | None]:
        if self.client is None or len(jobs) < 2:
            return [_guarded(c, o) for c, o in jobs]
        futures = self.client.map(_guarded, [c for c, _ in jobs], [o for _, o in jobs],
                                  pure=False)
        return list(self.client.gather(futures))


class CosimObjective(Objective):
    """Weighted residuals of whole simulations and their Jacobian by forward differences
    (one simulation per free quantity and experiment it touches: a parameter touches every
    experiment, a free initial state only its own), run by `runner`."""

    def __init__(self, problem: Problem, runner: Runner, folder: Path):
        super().__init__(problem, None, problem.spec.method.tolerance)  # type: ignore[arg-type]
        self.runner = runner
        self.cases = cases(problem, folder)
        self.lower = np.array([f.lower for f in problem.free]) / self.scales
        self.upper = np.array([f.upper for f in problem.free]) / self.scales

    def _overrides(self, values: FloatArray, e: ExperimentData) -> dict[str, float]:
        inst = self.problem.spec.instance
        out = {f"{inst}.{v.name}": float(x) for v, x in
               zip(self.problem.parameters, values[:self.n_p], strict=True)}
        for i in e.free:
            state = self.problem.target.iface.states[self.problem.free[i].state]  # type: ignore[index]
            out[f"{inst}.{state.name}"] = float(values[i])
        return out

    def _run(self, jobs: list[tuple[Case, dict[str, float]]]) -> list[FloatArray]:
        self.simulations += len(jobs)
        got = self.runner.map(jobs)
        if any(y is None for y in got):
            raise SimulationFailed("a whole simulation failed")
        return [y for y in got if y is not None]

    def simulate(self, theta: FloatArray, experiments: list[ExperimentData],
                 sensitivities: bool) -> Evaluation:
        values = self.physical(theta)
        base = self._run([(self.cases[e.name], self._overrides(values, e))
                          for e in experiments])
        simulated = {e.name: y for e, y in zip(experiments, base, strict=True)}
        residuals = [((e.measured - y) / e.sigma).ravel()
                     for e, y in zip(experiments, base, strict=True)]
        jacobian = None
        if sensitivities:
            n = len(self.problem.free)
            rows = np.cumsum([0] + [e.measured.size for e in experiments])
            jacobian = np.zeros((int(rows[-1]), n))
            jobs, where = [], []
            steps = np.zeros(n)
            for k in range(n):
                h = FD_STEP * max(1.0, abs(theta[k]))
                if theta[k] + h > self.upper[k]:
                    h = -h
                steps[k] = h
                shifted = theta.copy()
                shifted[k] += h
                moved = self.physical(shifted)
                for j, e in enumerate(experiments):
                    if k < self.n_p or k in e.free:
                        jobs.append((self.cases[e.name], self._overrides(moved, e)))
                        where.append((k, j))
            for (k, j), y in zip(where, self._run(jobs), strict=True):
                e = experiments[j]
                jacobian[rows[j]:rows[j + 1], k] = (
                    -(y - simulated[e.name]) / e.sigma / steps[k]).ravel()
        return Evaluation(np.concatenate(residuals), jacobian, simulated)
