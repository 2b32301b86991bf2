"""Experiment design (``orchestrate estimate FILE --design``): which of the file's
``candidates`` would tell the free parameters best.

Each candidate is an experiment given as a scenario (an open loop with stimuli, or a closed
loop with its controller and references). It is run once with orchestrate's master, the
estimated instance's free parameters at their starts, and recorded: the instance's inputs
(for a closed loop the voltages the plant would receive), states and outputs. Then the
instance alone — the estimation file's scenario, the model being fitted — is driven by those
inputs from the recorded state at the window's start, and the forward sensitivities of the
fitted outputs (orchestrate.estimate.sensitivities, as the fit computes them) give the
Jacobian J of the weighted residuals with respect to the scaled free quantities at the starts.

The Fisher information of the scaled parameters is the Schur complement of JᵀJ over the
candidate's free initial states (they are estimated too, so their information is not the
parameters'). With ``segment: T`` (an unstable plant, where one simulation over the whole
window says nothing useful) the window is cut into segments of T seconds, each with all its
initial states free, and their informations add up: multiple shooting without the continuity
between segments, so a lower bound of what the fit with continuity learns. The ranking: its
log determinant (larger: a smaller confidence ellipsoid), the predicted standard error of
every parameter (the roots of the inverse's diagonal, times the scales), the worst
correlation between two parameters. A candidate that leaves the file's
``limits`` (e.g. a voltage beyond the rig's ±10 V, θ beyond its stops) is ranked after every
one that keeps them, and says where it left them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.control.evaluator import MODEL_EXCHANGE, EvaluationError
from orchestrate.errors import UserError, close_matches
from orchestrate.estimate.fit import Objective
from orchestrate.estimate.problem import ExperimentData, Free, Problem, _parameters, _target
from orchestrate.estimate.sensitivities import Bank, SimulationFailed
from orchestrate.estimate.spec import CandidateSpec, EstimationFile
from orchestrate.run.runner import simulate
from orchestrate.run.system import Instances, build_system
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.schema import Output
from orchestrate.scenario.source import Source

FloatArray = NDArray[np.float64]


@dataclass
class Ranked:
    """One candidate's predicted information."""

    name: str
    log_det: float                       # of the scaled parameters' Fisher information
    std: dict[str, float]                # predicted standard error, physical units
    relative_std: dict[str, float]       # std / |start|
    worst_correlation: float
    worst_pair: tuple[str, str]
    samples: int
    violations: list[str] = field(default_factory=list)
    error: str = ""

    @property
    def feasible(self) -> bool:
        return not self.violations and not self.error

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "log_det": self.log_det, "std": self.std,
                "relative_std": self.relative_std,
                "worst_correlation": self.worst_correlation,
                "worst_pair": list(self.worst_pair), "samples": self.samples,
                "within_limits": not self.violations, "violations": self.violations,
                "error": self.error}


def _record(spec: EstimationFile, candidate: CandidateSpec, names: list[str]) -> list[str]:
    return list(dict.fromkeys([*(f"{spec.instance}.{n}" for n in names),
                               *candidate.outputs, *spec.limits]))


def _run_candidate(spec: EstimationFile, src: Source, i: int, candidate: CandidateSpec,
                   names: list[str]) -> NDArray[np.void]:
    """The candidate's scenario, run once with the free parameters at their starts."""
    at = ("candidates", i)
    path = (src.base_dir / candidate.scenario).resolve()
    if not path.is_file():
        raise UserError(f"candidate {candidate.name}: scenario {candidate.scenario} not "
                        "found", src.where((*at, "scenario")),
                        "the path is relative to the estimation file")
    scenario = load_scenario(path)
    if spec.instance not in scenario.fmus:
        hint = close_matches(spec.instance, list(scenario.fmus))
        raise UserError(f"candidate {candidate.name}: {candidate.scenario} has no instance "
                        f"{spec.instance!r}", src.where((*at, "scenario")),
                        (hint + " " if hint else "") + "the candidate's scenario must hold "
                        "the estimated instance")
    entry = scenario.fmus[spec.instance]
    starts = {n: p.start for n, p in spec.parameters.items()}
    fmus = {**scenario.fmus,
            spec.instance: entry.model_copy(update={"parameters": {**entry.parameters,
                                                                   **starts}})}
    record = _record(spec, candidate, names)
    scenario = scenario.model_copy(update={
        "fmus": fmus, "output": Output.model_validate(
            {"interval": scenario.output.interval, "record": record, "plot": False})})
    system = build_system(scenario)
    with Instances(system) as live:
        data = simulate(system, live)
    if not data.ok:
        raise SimulationFailed(f"the candidate's run failed: {data.failure}")
    return data.data


def _violations(spec: EstimationFile, data: NDArray[np.void],
                keep: NDArray[np.bool_]) -> list[str]:
    out = []
    t = np.asarray(data["time"])[keep]
    for signal, (lo, hi) in spec.limits.items():
        y = np.asarray(data[signal], dtype=np.float64)[keep]
        for bad, side, bound in ((y < lo - 1e-12, "below", lo), (y > hi + 1e-12, "above",
                                                                  hi)):
            if np.any(bad):
                worst = float(y[bad].min() if side == "below" else y[bad].max())
                out.append(f"{signal} {side} {bound:g} from t = {float(t[bad][0]):g} s "
                           f"(to {worst:.4g})")
    return out


def _experiment(spec: EstimationFile, problem: Problem, candidate: CandidateSpec,
                data: NDArray[np.void], keep: NDArray[np.bool_]) -> ExperimentData:
    tgt = problem.target
    iface = tgt.iface
    times = np.asarray(data["time"], dtype=np.float64)[keep]
    inputs = np.column_stack([np.asarray(data[f"{spec.instance}.{v.name}"])[keep]
                              for v in iface.inputs]) if iface.inputs else \
        np.zeros((times.size, 0))
    outputs = []
    for signal in candidate.outputs:
        name = signal.partition(".")[2]
        matches = [v for v in iface.outputs if v.name == name]
        if not matches:
            raise UserError(f"candidate {candidate.name}: {signal} is not a Real output of "
                            f"{spec.instance}", None, "name outputs of the estimated instance")
        outputs.append(matches[0])
    measured = np.column_stack([np.asarray(data[s], dtype=np.float64)[keep]
                                for s in candidate.outputs])
    x0 = np.array([float(np.asarray(data[f"{spec.instance}.{n}"])[keep][0])
                   for n in iface.names("states")])
    free = list(problem.free)
    indices = []
    states = iface.names("states")
    for name in candidate.free_start:
        k = states.index(name)
        indices.append(len(free))
        free.append(Free(f"{candidate.name}.{name}", float(x0[k]), -math.inf, math.inf,
                         max(1.0, abs(float(x0[k]))), candidate.name, k))
    problem.free[:] = free
    return ExperimentData(candidate.name, times, inputs, list(candidate.outputs), outputs,
                          measured, np.array([candidate.sigma[s] for s in candidate.outputs]),
                          x0, indices)


def _segments(t: FloatArray, keep: NDArray[np.bool_],
              candidate: CandidateSpec) -> list[NDArray[np.bool_]]:
    """The samples of each segment (the window whole without candidate.segment); a segment
    ends where the next begins, sharing that sample."""
    if candidate.segment is None:
        return [keep]
    kept = t[keep]
    edges = np.arange(kept[0], kept[-1], candidate.segment)
    parts = []
    for a in edges:
        b = min(a + candidate.segment, kept[-1])
        part = keep & (t >= a - 1e-9) & (t <= b + 1e-9)
        if part.sum() >= 2:
            parts.append(part)
    return parts


def _information(jac: FloatArray, n_p: int) -> FloatArray:
    """The parameters' block of JᵀJ with the other columns (initial states) eliminated."""
    info = jac.T @ jac
    if info.shape[0] == n_p:
        return info
    a, b, c = info[:n_p, :n_p], info[:n_p, n_p:], info[n_p:, n_p:]
    return a - b @ np.linalg.pinv(c) @ b.T


def rank(spec: EstimationFile, src: Source) -> list[Ranked]:
    """Every candidate's predicted information, best first."""
    if not spec.candidates:
        raise UserError("--design needs candidates: the experiments to compare",
                        src.where(()), "add candidates: [{name, scenario, outputs, sigma}] "
                        "(docs/estimation.md, Experiment design)")
    scenario = (src.base_dir / spec.scenario).resolve()
    tgt = _target(scenario, spec, src)
    if tgt.iface.kind != MODEL_EXCHANGE:
        raise UserError(f"{spec.instance}: the design needs the sensitivities of a Model "
                        "Exchange FMU", src.where(("scenario",)),
                        "use an FMU with Model Exchange and directional derivatives")
    variables, free = _parameters(spec, src, tgt)
    names = [v.name for v in (*tgt.iface.states, *tgt.iface.inputs)]
    names += [n.partition(".")[2] for c in spec.candidates for n in c.outputs]
    n_p = len(variables)
    labels = list(spec.parameters)
    results = []
    for i, candidate in enumerate(spec.candidates):
        try:
            data = _run_candidate(spec, src, i, candidate, list(dict.fromkeys(names)))
            t = np.asarray(data["time"])
            keep = np.ones(t.size, dtype=bool)
            if candidate.window is not None:
                keep = (t >= candidate.window[0] - 1e-9) & (t <= candidate.window[1] + 1e-9)
            violations = _violations(spec, data, keep)
            info = np.zeros((n_p, n_p))
            samples = 0
            t = np.asarray(data["time"])
            with Bank(tgt.definition.model, tgt.iface, tgt.values, variables,
                      float(t[keep][0]), spec.instance) as bank:
                for part in _segments(t, keep, candidate):
                    problem = Problem(spec, src, tgt, variables, list(free), [])
                    seg = candidate if part is keep else candidate.model_copy(
                        update={"free_start": list(tgt.iface.names("states"))})
                    e = _experiment(spec, problem, seg, data, part)
                    problem.experiments.append(e)
                    theta = np.array([f.start / f.scale for f in problem.free])
                    objective = Objective(problem, bank, spec.method.tolerance)
                    jac = objective.simulate(theta, [e], True).jacobian
                    assert jac is not None
                    info += _information(jac, n_p)
                    samples += int(e.measured.shape[0])
        except (SimulationFailed, EvaluationError) as exc:
            results.append(Ranked(candidate.name, -math.inf, {}, {}, math.nan, ("", ""), 0,
                                  [], str(exc)))
            continue
        sign, log_det = np.linalg.slogdet(info)
        cov = np.linalg.pinv(info)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        scales = np.array([f.scale for f in free])
        corr = cov / np.outer(np.where(sd > 0, sd, 1.0), np.where(sd > 0, sd, 1.0))
        np.fill_diagonal(corr, 0.0)
        worst = np.unravel_index(int(np.argmax(np.abs(corr))), corr.shape)
        starts = np.array([abs(p.start) for p in spec.parameters.values()])
        results.append(Ranked(
            candidate.name, float(log_det) if sign > 0 else -math.inf,
            {n: float(s * sc) for n, s, sc in zip(labels, sd, scales, strict=True)},
            {n: float(s * sc / st) if st > 0 else math.inf
             for n, s, sc, st in zip(labels, sd, scales, starts, strict=True)},
            float(abs(corr[worst])) if n_p > 1 else 0.0,
            (labels[worst[0]], labels[worst[1]]) if n_p > 1 else (labels[0], labels[0]),
            samples, violations))
    return sorted(results, key=lambda r: (not r.feasible, -r.log_det))


def table(results: list[Ranked], spec: EstimationFile) -> str:
    names = list(spec.parameters)
    head = ["rank", "candidate", "log det", *(f"{n} ± (rel.)" for n in names),
            "worst correlation", "within limits"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for k, r in enumerate(results, 1):
        if r.error:
            lines.append(f"| {k} | {r.name} | — | " + " | ".join("—" for _ in names)
                         + f" | — | failed: {r.error} |")
            continue
        cells = [str(k), r.name, f"{r.log_det:.2f}"]
        cells += [f"{r.std[n]:.3g} ({100 * r.relative_std[n]:.2g} %)" for n in names]
        cells += [f"{r.worst_correlation:.3f} ({r.worst_pair[0]}, {r.worst_pair[1]})",
                  "yes" if not r.violations else "no: " + "; ".join(r.violations)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write(results: list[Ranked], out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "design.json"
    path.write_text(json.dumps({"ranking": [r.as_dict() for r in results]}, indent=2,
                               allow_nan=True) + "\n", encoding="utf-8")
    return path
