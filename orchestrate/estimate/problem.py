"""The estimation problem bound to its FMU and data: which variables are free, each
experiment's sample times, inputs at them, measured outputs, noise, initial state.

Every name in the estimation file is checked here against the instance's FMU (a free
parameter must be a Real parameter of the FMU, with room between the file's bounds and the
FMU's declared min/max; inputs are Real inputs, outputs Real outputs, start values states) and
against the data files' columns; a problem is a UserError at the file's place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.control.evaluator import CO_SIMULATION, MODEL_EXCHANGE, Interface
from orchestrate.control.target import Target, target
from orchestrate.errors import Location, UserError, close_matches
from orchestrate.estimate.data import read_table
from orchestrate.estimate.spec import EstimationFile, ExperimentSpec
from orchestrate.fmi.description import Variable
from orchestrate.fmi.names import REAL
from orchestrate.run.system import System, build_system
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.source import Source
from orchestrate.scenario.stimuli import evaluate

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Free:
    """One estimated quantity: a parameter, or an initial state of one experiment."""

    name: str                  # parameter name, or "experiment.state"
    start: float
    lower: float
    upper: float
    scale: float               # the fit works with value / scale
    experiment: str | None = None
    state: int | None = None   # index of the state for an initial state
    segment: int = 0           # multiple shooting: a segment's initial state (> 0); these are
                               # fitted but not reported


@dataclass
class ExperimentData:
    name: str
    times: FloatArray
    inputs: FloatArray         # nt x nu, all Real inputs of the FMU
    signals: list[str]         # "heli.theta"
    outputs: list[Variable]
    measured: FloatArray       # nt x ny
    sigma: FloatArray          # ny
    x0: FloatArray             # known initial state (free entries at their starts)
    free: list[int] = field(default_factory=list)   # indices into Problem.free
    validation: bool = False
    segments: list[int] = field(default_factory=list)   # multiple shooting: the index into
    cuts: list[int] = field(default_factory=list)       # Problem.free of each segment's first
                                                        # state; the segments' first samples


@dataclass
class Problem:
    spec: EstimationFile
    src: Source
    target: Target
    parameters: list[Variable]
    free: list[Free]
    experiments: list[ExperimentData]

    @property
    def n_parameters(self) -> int:
        return len(self.parameters)

    @property
    def fitted(self) -> list[ExperimentData]:
        return [e for e in self.experiments if not e.validation]


def _scale(start: float, lower: float, upper: float) -> float:
    if start != 0.0:
        return abs(start)
    finite = [abs(b) for b in (lower, upper) if math.isfinite(b) and b != 0.0]
    return max(finite) if finite else 1.0


def _parameters(spec: EstimationFile, src: Source, tgt: Target) -> tuple[list[Variable],
                                                                         list[Free]]:
    model = tgt.definition.model
    variables, free = [], []
    for name, p in spec.parameters.items():
        where = src.where(("parameters", name), key=True)
        var = model.variables.get(name)
        params = [v.name for v in model.variables.values() if v.causality == "parameter"]
        if var is None or var.causality != "parameter":
            hint = close_matches(name, params)
            raise UserError(f"{name} is not a parameter of {spec.instance} ({tgt.fmu_name})",
                            where, (hint + " " if hint else "") + "its parameters: "
                            + ", ".join(params))
        if var.type != "Real":
            raise UserError(f"{name} is a {var.type} parameter; only Real parameters can be "
                            "estimated", where, "remove it from parameters")
        lo, hi = tgt.bounds(name)
        lower, upper = max(p.min, lo), min(p.max, hi)
        if not lower < upper:
            raise UserError(f"parameter {name}: the bounds [{p.min:g}, {p.max:g}] and the "
                            f"FMU's declared range [{lo:g}, {hi:g}] leave no room", where,
                            "choose min and max inside the FMU's range")
        if not lower <= p.start <= upper:
            raise UserError(f"parameter {name}: start {p.start:g} is outside the FMU's "
                            f"declared range [{lo:g}, {hi:g}]",
                            src.where(("parameters", name, "start")), "move the start inside")
        variables.append(var)
        free.append(Free(name, p.start, lower, upper, _scale(p.start, lower, upper)))
    return variables, free


def _signal(text: str, spec: EstimationFile, where: Location, kinds: list[Variable],
            what: str, tgt: Target) -> Variable:
    instance, dot, name = text.partition(".")
    if not dot or instance != spec.instance:
        raise UserError(f"{text!r} is not {spec.instance}.<{what}>", where,
                        f"name a {what} of the estimated instance, e.g. {spec.instance}."
                        + (kinds[0].name if kinds else "x"))
    for v in kinds:
        if v.name == name:
            return v
    names = [v.name for v in kinds]
    hint = close_matches(name, names)
    raise UserError(f"{name} is not a Real {what} of {spec.instance} ({tgt.fmu_name})", where,
                    (hint + " " if hint else "") + f"its {what}s: " + ", ".join(names))


def _experiment(i: int, e: ExperimentSpec, spec: EstimationFile, src: Source, tgt: Target,
                free: list[Free]) -> ExperimentData:
    at = ("experiments", i)
    table = read_table((src.base_dir / e.data).resolve(), src.where((*at, "data")))
    times = table.time
    keep = np.ones(times.size, dtype=bool)
    if e.window is not None:
        keep = (times >= e.window[0]) & (times <= e.window[1])
        if keep.sum() < 2:
            raise UserError(f"the window {e.window} holds fewer than two samples of "
                            f"{table.file.name}", src.where((*at, "window")),
                            f"the data run from {times[0]:g} to {times[-1]:g} s")
    times = times[keep]
    iface = tgt.iface
    inputs = np.tile(tgt.u0, (times.size, 1))
    for s in tgt.system.stimuli:   # the scenario's stimuli, where the data drive nothing
        if s.target.instance == spec.instance and s.variable in iface.inputs:
            inputs[:, iface.inputs.index(s.variable)] = evaluate(s.spec, times, s.table)
    for signal, column in e.inputs.items():
        var = _signal(signal, spec, src.where((*at, "inputs", signal), key=True),
                      list(iface.inputs), "input", tgt)
        inputs[:, iface.inputs.index(var)] = table.column(
            column, src.where((*at, "inputs", signal)))[keep]
    outputs, measured = [], []
    for signal, column in e.outputs.items():
        outputs.append(_signal(signal, spec, src.where((*at, "outputs", signal), key=True),
                               list(iface.outputs), "output", tgt))
        measured.append(table.column(column, src.where((*at, "outputs", signal)))[keep])
    states = iface.names("states")
    x0 = tgt.x0.copy()
    for name, value in e.start.items():
        if name not in states:
            hint = close_matches(name, states)
            raise UserError(f"start: {name} is not a state of {spec.instance}",
                            src.where((*at, "start", name), key=True),
                            (hint + " " if hint else "") + "states: " + ", ".join(states))
        x0[states.index(name)] = value
    indices = []
    for j, name in enumerate(e.free_start if e.name not in spec.validation else []):
        if name not in states:
            hint = close_matches(name, states)
            raise UserError(f"free_start: {name} is not a state of {spec.instance}",
                            src.where((*at, "free_start", j)),
                            (hint + " " if hint else "") + "states: " + ", ".join(states))
        k = states.index(name)
        indices.append(len(free))
        free.append(Free(f"{e.name}.{name}", float(x0[k]), -math.inf, math.inf,
                         max(1.0, abs(float(x0[k]))), e.name, k))
    return ExperimentData(e.name, times, inputs, list(e.outputs), outputs,
                          np.column_stack(measured), np.array(list(e.sigma[s] for s in e.outputs)),
                          x0, indices, e.name in spec.validation)


def cosim_target(system: System, instance: str) -> Target:
    """The instance of a Co-Simulation-only FMU: its "states" are the Real variables with a
    start value to set (initial exact or approx), its inputs and outputs the Real ones."""
    definition = system.instances[instance]
    model = definition.model
    real = [v for v in model.variables.values() if v.type == REAL]
    states = tuple(v for v in real if v.settable_before_init
                   and v.causality not in ("parameter", "input"))
    iface = Interface(kind=CO_SIMULATION, analytic=False, states=states, derivatives=(),
                      inputs=tuple(v for v in real if v.causality == "input"),
                      outputs=tuple(v for v in real if v.causality == "output"))
    values = {v.name: x for v, x in definition.values}

    def start(v: Variable) -> float:
        x = values.get(v.name, v.start_value)
        return float(x) if isinstance(x, int | float) else 0.0
    x0 = np.array([start(v) for v in iface.states], dtype=np.float64)
    u0 = np.array([start(v) for v in iface.inputs], dtype=np.float64)
    return Target(system=system, instance=instance, iface=iface, time=system.start, x0=x0,
                  u0=u0)


def _target(scenario: Path, spec: EstimationFile, src: Source) -> Target:
    """The instance through control's Target: Model Exchange when the FMU has it with
    directional derivatives and method.jacobian allows, else its Co-Simulation interface
    (finite differences of whole simulations)."""
    system = build_system(load_scenario(scenario), cosimulation=False)
    if spec.instance not in system.instances:
        names = list(system.instances)
        hint = close_matches(spec.instance, names)
        raise UserError(f"instance {spec.instance!r} is not in {scenario.name}",
                        src.where(("instance",)), (hint + " " if hint else "")
                        + "instances: " + ", ".join(names))
    md = system.instances[spec.instance].model.description
    wanted = spec.method.jacobian
    if md.modelExchange is not None and wanted != "finite-differences":
        tgt = target(system.scenario, spec.instance)
        if tgt.iface.kind == MODEL_EXCHANGE and tgt.iface.analytic:
            return tgt
        if wanted == "sensitivities":
            raise UserError(f"{spec.instance} ({tgt.fmu_name}) provides no directional "
                            "derivatives: the sensitivities take df/dx from them",
                            src.where(("method", "jacobian")),
                            "write jacobian: finite-differences (whole simulations)")
    if wanted == "sensitivities":
        raise UserError(f"{spec.instance} ({system.instances[spec.instance].model.path.name}) "
                        "has no Model Exchange interface: sensitivities need one",
                        src.where(("method", "jacobian")),
                        "write jacobian: finite-differences (whole simulations)")
    if md.coSimulation is None:
        raise UserError(f"{spec.instance}: finite differences of whole simulations need the "
                        "FMU's Co-Simulation interface, which it does not have",
                        src.where(("method", "jacobian")), "write jacobian: sensitivities")
    return cosim_target(build_system(load_scenario(scenario)), spec.instance)


def build_problem(spec: EstimationFile, src: Source) -> Problem:
    """Check the estimation file against its scenario, FMU and data; UserError when wrong."""
    scenario = (src.base_dir / spec.scenario).resolve()
    if not scenario.is_file():
        raise UserError(f"scenario {spec.scenario} not found", src.where(("scenario",)),
                        "the path is relative to the estimation file")
    tgt = _target(scenario, spec, src)
    if not spec.experiments:
        raise UserError("the file has candidates but no experiments: nothing to fit",
                        src.where(("candidates",), key=True),
                        "rank the candidates with --design, or add experiments with data")
    variables, free = _parameters(spec, src, tgt)
    experiments = [_experiment(i, e, spec, src, tgt, free)
                   for i, e in enumerate(spec.experiments)]
    return Problem(spec, src, tgt, variables, free, experiments)


def scenario_path(problem: Problem) -> Path:
    return (problem.src.base_dir / problem.spec.scenario).resolve()
