"""The system a scenario describes: FMU instances, their variables, the connections (the
graph algorithms are orchestrate.run.graph) and the one reader of instance.variable names,
everything checked before a run; and the live instances that runs use (instantiated once,
reset between runs).
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from orchestrate.errors import Location, UserError, close_matches
from orchestrate.fmi.description import (
    FmuModel,
    Variable,
    holds,
    integer_range,
    type_label,
    variable_hint,
)
from orchestrate.fmi.fmu_io import extract, open_instance, remove_extracted
from orchestrate.fmi.instance import Instance
from orchestrate.fmi.names import STRING, WIDE, FmuFailure
from orchestrate.run.arrays import array_values, check_whole_arrays, element_pairs
from orchestrate.run.checks import (
    BINARY,
    SetValue,
    Use,
    binary_value,
    check_capabilities,
    check_clocked_inputs,
    check_exact_stimulus,
    check_result_size,
    clock_loop_reason,
    declared_variables,
    settable_value,
)
from orchestrate.run.graph import Connection, VarRef, find_algebraic_loop, gauss_seidel_order
from orchestrate.run.models import load_model, sized_model
from orchestrate.run.signals import PanelSpec, Signal, Wiring, check_panels
from orchestrate.scenario.parameter_file import parameter_values
from orchestrate.scenario.point import start_values
from orchestrate.scenario.schema import HexValue, ScalarValue, Scenario
from orchestrate.scenario.stimuli import (
    ConstantStimulus,
    StimulusSpec,
    Table,
    TableError,
    TableStimulus,
    load_table,
)

TIME_TOL = 1e-9


@dataclass
class InstanceDef:
    name: str
    model: FmuModel
    values: list[tuple[Variable, ScalarValue]]   # parameters and start values, in that order
    step_multiple: int
    where: Location


@dataclass(frozen=True)
class StimulusDef:
    target: VarRef
    variable: Variable
    spec: StimulusSpec
    table: Table | None
    where: Location


@dataclass
class System:
    """A validated system: everything a run needs, checked against the FMUs."""

    scenario: Scenario
    instances: dict[str, InstanceDef]    # in scenario listing order
    connections: list[Connection]
    stimuli: list[StimulusDef]
    order: list[str]                     # Gauss-Seidel order, also the initialisation order
    record: list[VarRef]
    start: float
    stop: float
    step: float
    n_steps: int
    record_every: int                    # output interval in communication steps
    tolerance: float | None
    algorithm: str
    inputs_set: dict[VarRef, Connection | StimulusDef] = field(default_factory=dict)
    clock_loop: str | None = None        # why the clock loop runs the system (checks.py)

    @property
    def name(self) -> str:
        return self.scenario.name

    def variable(self, ref: VarRef) -> Variable:
        return self.instances[ref.instance].model.variables[ref.variable]

    def time(self, k: int) -> float:
        """Communication point t_k = start + k * step."""
        return self.start + k * self.step

    def with_values(self, overrides: Mapping[str, ScalarValue]) -> dict[str, list[
            tuple[Variable, ScalarValue]]]:
        """Each instance's parameters and start values with overrides ('inst.var': value)
        applied; UserError for an unknown or unsettable variable or a wrong type."""
        result = {name: list(inst.values) for name, inst in self.instances.items()}
        for key, value in overrides.items():
            ref = resolve(key, models_of(self.instances), Location(None), "override")
            var = self.variable(ref)
            if var.causality != "parameter" and not var.settable_before_init:
                raise UserError(f"{key} cannot be set before initialisation", None,
                                "override parameters and start values only")
            value = _check_value(var, value, ref, Location(None),
                                 self.instances[ref.instance].model)
            values = [(v, x) for v, x in result[ref.instance] if v.name != var.name]
            result[ref.instance] = [*values, (var, value)]
        return result


# ---- building ------------------------------------------------------------------------------


def _names_of(model: FmuModel, causalities: Iterable[str]) -> list[str]:
    wanted = set(causalities)
    return [v.name for v in model.variables.values() if v.causality in wanted]


def _unknown_variable(ref: VarRef, model: FmuModel, where: Location, role: str,
                      causalities: Sequence[str]) -> UserError:
    fix = variable_hint(ref.variable, model, _names_of(model, causalities),
                        f"{'/'.join(causalities)}s of {ref.instance}")
    return UserError(f"{role}: instance {ref.instance!r} ({model.path.name}) has no variable "
                     f"{ref.variable!r}", where, fix)


ALL_KINDS = ("parameter", "input", "output")


def resolve(text: str, models: Mapping[str, FmuModel], where: Location, role: str,
            causalities: Sequence[str] = ALL_KINDS, recordable: bool = False) -> VarRef:
    """The one reader of 'instance.variable' names (scenarios, sweeps, SSP packages):
    the instance and the variable checked, else a UserError naming role, the place and the
    nearest names. causalities are the variables the fix lists; recordable refuses String
    variables."""
    inst, _, var = text.partition(".")
    if not var:
        raise UserError(f"{role}: {text!r} is not of the form instance.variable", where,
                        "write e.g. heli.theta")
    if inst not in models:
        names = list(models)
        hint = close_matches(inst, names)
        raise UserError(f"{role}: unknown instance {inst!r} in {text!r}", where,
                        (hint + " " if hint else "") + "instances: " + ", ".join(names))
    ref = VarRef(inst, var)
    model = models[inst]
    if var not in model.variables and var in model.arrays:
        elements = model.arrays[var]
        raise UserError(f"{role}: {text} is an array of {len(elements)} elements; name one "
                        f"({elements[0]} ... {elements[-1]})", where,
                        f"write e.g. {inst}.{elements[0]}")
    if var not in model.variables:
        raise _unknown_variable(ref, model, where, role, causalities)
    if recordable and model.variables[var].type == STRING:
        raise UserError(f"{role}: {text} is a String variable; String variables are never "
                        f"recorded", where,
                        "record Real, Integer, Boolean and Enumeration variables")
    if recordable and not model.moves(model.variables[var]):
        raise UserError(f"{role}: {text} is {model.not_moved(model.variables[var])}", where,
                        "leave it out of output.record")
    return ref


def models_of(instances: Mapping[str, InstanceDef]) -> dict[str, FmuModel]:
    return {name: inst.model for name, inst in instances.items()}


def _a(word: str) -> str:
    """'an input', 'a parameter'."""
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def _check_value(var: Variable, value: ScalarValue, ref: VarRef, where: Location,
                 model: FmuModel) -> ScalarValue:
    return settable_value(var.type, declared_variables(model)[var.name], value, str(ref),
                          where)


def _instance_values(scenario: Scenario, name: str, model: FmuModel) -> list[
        tuple[Variable, SetValue]]:
    entry = scenario.fmus[name]
    values: list[tuple[Variable, SetValue]] = []
    for section, table in (("parameters", entry.parameters), ("start", entry.start)):
        for var_name, value in table.items():
            where = scenario.where("fmus", name, section, var_name, key=True)
            ref = VarRef(name, var_name)
            var = model.variables.get(var_name)
            if var is None and var_name in model.arrays:
                values.extend(array_values(
                    scenario, name, model, section, var_name, value,
                    lambda v, x, r, w: _check_value(v, x, r, w, model)))
                continue
            if isinstance(value, list):
                raise UserError(f"{ref} is no array; a list sets every element of an FMI 3.0 "
                                f"array", where, "write one value")
            if var is None:
                wanted = ("parameter",) if section == "parameters" else ("input", "output")
                raise _unknown_variable(ref, model, where, section, wanted)
            if var.name in model.structural:   # sizes arrays: set in Configuration Mode
                if section != "parameters":
                    raise UserError(f"{ref} is a structural parameter", where,
                                    "set it under parameters:")
                values.append((var, _check_value(var, value, ref, scenario.where(
                    "fmus", name, section, var_name), model)))
                continue
            if not model.settable(var):
                raise UserError(f"{ref} is {model.not_moved(var)}; it cannot be set either",
                                where, "leave it at the FMU's start value")
            if section == "parameters" and var.causality != "parameter":
                fix = ("set it under start:" if var.settable_before_init
                       else "it is calculated by the FMU and cannot be set")
                raise UserError(f"{ref} is not a parameter (causality {var.causality})",
                                where, fix)
            if section == "start" and var.causality == "parameter":
                raise UserError(f"{ref} is a parameter", where, "set it under parameters:")
            if section == "start" and not var.settable_before_init:
                raise UserError(f"{ref} has no start value to set (causality {var.causality}, "
                                f"initial {var.initial or 'calculated'}): the FMU calculates it",
                                where, "remove it; set the variables it is calculated from")
            if var.type == BINARY or isinstance(value, HexValue):
                values.append((var, binary_value(var, value, str(ref), scenario.where(
                    "fmus", name, section, var_name))))
                continue
            values.append((var, _check_value(var, value, ref, scenario.where(
                "fmus", name, section, var_name), model)))
    return values


def _check_experiment(scenario: Scenario) -> tuple[int, int]:
    exp = scenario.experiment
    if not (math.isfinite(exp.start) and math.isfinite(exp.stop) and math.isfinite(exp.step)):
        raise UserError("experiment start, stop and step must be finite numbers",
                        scenario.where("experiment"))
    if exp.stop <= exp.start:
        raise UserError(f"experiment.stop = {exp.stop!r} is not after start = {exp.start!r}",
                        scenario.where("experiment", "stop"), "choose stop > start")
    span = exp.stop - exp.start
    n = round(span / exp.step)
    if n < 1 or abs(n * exp.step - span) > TIME_TOL * max(1.0, abs(span)):
        lo = max(1, math.floor(span / exp.step))
        raise UserError(f"stop - start = {span!r} is not a whole number of steps of "
                        f"{exp.step!r}", scenario.where("experiment", "stop"),
                        f"choose stop = {exp.start + lo * exp.step!r} or "
                        f"{exp.start + (lo + 1) * exp.step!r}, or another step")
    interval = scenario.output.interval
    every = 1
    if interval is not None:
        every = round(interval / exp.step)
        if every < 1 or abs(every * exp.step - interval) > TIME_TOL * max(1.0, interval):
            raise UserError(f"output.interval = {interval!r} is not a multiple of the step "
                            f"{exp.step!r}", scenario.where("output", "interval"),
                            f"use a multiple of {exp.step!r}, e.g. "
                            f"{max(1, round(interval / exp.step)) * exp.step!r}")
    return n, every


def _connections(scenario: Scenario, instances: dict[str, InstanceDef]) -> list[Connection]:
    out: list[Connection] = []
    seen: dict[VarRef, Connection] = {}
    models = models_of(instances)
    for i, text in enumerate(scenario.connections):
        where = scenario.where("connections", i)
        a, written_b, c, written_d = scenario.connection_parts(i)
        role = f"connection {text!r}"
        pairs = ([(written_b, written_d)] if a not in instances or c not in instances
                 else element_pairs(instances[a].model, written_b, instances[c].model,
                                     written_d, role, where))
        for b, d in pairs:
            src = resolve(f"{a}.{b}", models, where, role, ("output",))
            dst = resolve(f"{c}.{d}", models, where, role, ("input",))
            src_model, dst_model = instances[a].model, instances[c].model
            sv, dv = src_model.variables[b], dst_model.variables[d]
            if dv.causality == "output":
                raise UserError(f"connection {text!r} goes into {dst}, an output", where,
                                "a connection ends at an input; inputs of "
                                f"{c}: {', '.join(_names_of(dst_model, ['input'])) or 'none'}")
            if dv.causality != "input":
                raise UserError(f"connection {text!r} goes into {dst}, which is "
                                f"{_a(dv.causality)}, not an input", where,
                                "a connection ends at an input; set parameters under parameters:")
            if sv.causality != "output":
                raise UserError(f"connection {text!r} starts at {src}, which is "
                                f"{_a(sv.causality)}, not an output", where,
                                "a connection starts at an output; outputs of "
                                f"{a}: {', '.join(_names_of(src_model, ['output'])) or 'none'}")
            if dst in seen:
                first = seen[dst]
                raise UserError(f"input {dst} is connected twice: line {first.where.line} "
                                f"({scenario.connections[first.index]!r}) and line "
                                f"{where.line} ({text!r})", where,
                                "an input takes one connection; remove one of them")
            if STRING in (sv.type, dv.type):
                raise UserError(f"connection {text!r}: String variables are never connected "
                                f"(orchestrate passes Real, Integer, Boolean and Enumeration "
                                f"values)", where, "set a String input under start: instead")
            for ref, var, model in ((src, sv, src_model), (dst, dv, dst_model)):
                if not model.moves(var):
                    raise UserError(f"connection {text!r}: {ref} is {model.not_moved(var)}", where,
                                    "remove the connection")
            integers = integer_range(sv) is not None and integer_range(dv) is not None
            if sv.type != dv.type and not integers:
                raise UserError(f"connection {text!r}: {src} is {sv.type} but {dst} is "
                                f"{dv.type}", where, "connect variables of the same type (or "
                                "an integer to an integer input that holds its values)")
            if not holds(dv, sv):
                raise UserError(f"connection {text!r}: {dst} ({type_label(dv)}) cannot hold "
                                f"every value of {src} ({type_label(sv)})", where,
                                "connect variables whose types hold the same values, or a "
                                "narrower source to a wider input")
            if sv.unit != dv.unit:
                raise UserError(f"connection {text!r}: unit mismatch, {src} is in "
                                f"{sv.unit or 'no unit'} but {dst} is in {dv.unit or 'no unit'}",
                                where, "connect variables with the same unit (the master does "
                                       "not convert units)")
            conn = Connection(src, dst, sv.type, i, where)
            seen[dst] = conn
            out.append(conn)
    return out


def _stimuli(scenario: Scenario, instances: dict[str, InstanceDef],
             connected: dict[VarRef, Connection]) -> list[StimulusDef]:
    out: list[StimulusDef] = []
    for target, spec in scenario.stimuli.items():
        where = scenario.where("stimuli", target, key=True)
        role = f"stimulus {target!r}"
        ref = resolve(target, models_of(instances), where, role, ("input",))
        inst = ref.instance
        model = instances[inst].model
        var = model.variables[ref.variable]
        if var.causality != "input":
            raise UserError(f"{role}: {ref} is {_a(var.causality)}, not an input", where,
                            "stimuli drive inputs; inputs of " + inst + ": "
                            + (", ".join(_names_of(model, ["input"])) or "none"))
        if var.type == STRING:
            raise UserError(f"{role}: {ref} is a String input; stimuli drive Real, Integer, "
                            f"Boolean and Enumeration inputs", where,
                            "set a String input under start: instead")
        if not model.moves(var):
            raise UserError(f"{role}: {ref} is {model.not_moved(var)}", where,
                            "set the input under start: instead")
        if ref in connected:
            conn = connected[ref]
            raise UserError(f"{role}: {ref} is already connected (line {conn.where.line}: "
                            f"{scenario.connections[conn.index]!r})", where,
                            "an input is either connected or driven by a stimulus")
        table = None
        if isinstance(spec, TableStimulus):
            try:
                table = load_table((scenario.base_dir / spec.file).resolve(), spec.column,
                                   spec.time_column)
            except TableError as exc:
                raise UserError(f"{role}: {exc.message}", scenario.where(
                    "stimuli", target, "file"), exc.fix) from None
        if var.type in WIDE:
            check_exact_stimulus(var, declared_variables(model)[var.name], spec, table,
                                 str(ref), role,
                                 lambda field, t=target: scenario.where("stimuli", t, field))
        out.append(StimulusDef(ref, var, spec, table, where))
    return out


# ---- graph ------------------------------------------------------------------------------------


def feedthrough_inputs(instances: Mapping[str, InstanceDef]) -> set[VarRef]:
    return {VarRef(name, i) for name, inst in instances.items()
            for i in inst.model.feedthrough_inputs()}


def _check_order(scenario: Scenario, names: list[str]) -> list[str] | None:
    order = scenario.order
    if order is None:
        return None
    where = scenario.where("order")
    for i, name in enumerate(order):
        if name not in names:
            hint = close_matches(name, names)
            raise UserError(f"order: unknown instance {name!r}", scenario.where("order", i),
                            (hint + " " if hint else "") + "instances: " + ", ".join(names))
        if order.index(name) != i:
            raise UserError(f"order: {name!r} is listed twice", scenario.where("order", i),
                            "list every instance exactly once")
    missing = [n for n in names if n not in order]
    if missing:
        raise UserError(f"order does not list {', '.join(missing)}", where,
                        "list every instance exactly once")
    return list(order)


# ---- recording ------------------------------------------------------------------------------


def _default_record(instances: Mapping[str, InstanceDef], set_inputs: set[VarRef]
                    ) -> list[VarRef]:
    refs: list[VarRef] = []
    for name, inst in instances.items():
        for var in inst.model.variables.values():
            ref = VarRef(name, var.name)
            if not inst.model.moves(var):
                continue
            # a wide integer output is recorded when output.record names it: the default
            # recording of a scenario stays as before they were recorded at all
            if ref in set_inputs or (var.causality == "output" and var.type not in WIDE):
                refs.append(ref)
    return refs


def _record(scenario: Scenario, instances: Mapping[str, InstanceDef],
            set_inputs: set[VarRef]) -> list[VarRef]:
    wanted = scenario.output.record
    if wanted is None:
        return _default_record(instances, set_inputs)
    everything = [VarRef(n, v.name) for n, inst in instances.items()
                  for v in inst.model.variables.values()]
    refs: list[VarRef] = []
    for i, text in enumerate(wanted):
        where = scenario.where("output", "record", i)
        inst_name, _, var_name = text.partition(".")
        a_name = (inst_name in instances        # an array element, a[2], is a name
                  and var_name in instances[inst_name].model.variables)
        if any(ch in text for ch in "*?[") and not a_name:
            hits = [r for r in everything if fnmatch.fnmatchcase(str(r), text)
                    and instances[r.instance].model.moves(
                        instances[r.instance].model.variables[r.variable])]
            if not hits:
                raise UserError(f"output.record: {text!r} matches no variable", where,
                                "patterns match instance.variable, e.g. heli.*")
        else:
            hits = [resolve(text, models_of(instances), where, "output.record",
                            recordable=True)]
        refs.extend(r for r in hits if r not in refs)
    return refs


def _check_plots(scenario: Scenario, record: Sequence[VarRef],
                 connections: Sequence[Connection]) -> None:
    """Every signal of output.plots is recorded (or a connection's destination whose source
    is); every ylim is [low, high] with low < high."""
    plots = scenario.output.plots or []
    specs = [PanelSpec(p.title, tuple(p.signals)) for p in plots]
    signals = [Signal(str(r)) for r in record]
    wiring = Wiring([(str(c.src), str(c.dst)) for c in connections])
    for i, j, name in check_panels(specs, signals, wiring):
        hint = close_matches(name, [str(r) for r in record])
        raise UserError(f"output.plots[{i}] names {name!r}, which is not recorded",
                        scenario.where("output", "plots", i, "signals", j),
                        (f"{hint} " if hint else "") + "name a recorded instance.variable, "
                        "or 'a - b' of two (output.record says what is recorded)")
    for i, p in enumerate(plots):
        if p.ylim is not None and not p.ylim[0] < p.ylim[1]:
            raise UserError(f"output.plots[{i}].ylim is {p.ylim}: low is not below high",
                            scenario.where("output", "plots", i, "ylim"),
                            "write ylim: [low, high] with low < high")


def build_system(scenario: Scenario, cosimulation: bool = True) -> System:
    """Check the scenario against its FMUs and derive everything a run needs
    (cosimulation=False: Model Exchange-only FMUs too, for trim and linearize)."""
    n_steps, every = _check_experiment(scenario)
    cache: dict[Path, FmuModel] = {}
    instances: dict[str, InstanceDef] = {}
    points: dict[str, list[tuple[Variable, float]]] = {}
    sized: dict[tuple[Path, tuple[tuple[str, int], ...]], FmuModel] = {}
    for name, entry in scenario.fmus.items():
        model = load_model(scenario, name, cache, cosimulation)
        model = sized_model(scenario, name, model, sized, cosimulation)
        values = _instance_values(scenario, name, model)
        if entry.parameters_from is not None:   # the file's values unless parameters: names them
            values += [(v, x) for v, x in parameter_values(
                (scenario.base_dir / entry.parameters_from).resolve(), model, name,
                scenario.where("fmus", name, "parameters_from")) if v.name not in entry.parameters]
        if entry.start_from is not None:   # the point's values unless start: names them
            points[name] = start_values((scenario.base_dir / entry.start_from).resolve(),
                                        model, name, scenario.where("fmus", name, "start_from"))
            values += [(v, x) for v, x in points[name] if v.name not in entry.start]
        instances[name] = InstanceDef(name, model, values, entry.step_multiple,
                                      scenario.where("fmus", name, key=True))
    connections = _connections(scenario, instances)
    connected = {c.dst: c for c in connections}
    stimuli = _stimuli(scenario, instances, connected)
    driven = {*connected, *(s.target for s in stimuli)}
    stimuli += [StimulusDef(VarRef(name, v.name), v,
                            ConstantStimulus.model_validate({"type": "constant", "value": x}),
                            None, scenario.where("fmus", name, "start_from"))
                for name, point in points.items() for v, x in point
                if v.causality == "input" and VarRef(name, v.name) not in driven]
    loop = find_algebraic_loop({n: i.model.depends for n, i in instances.items()},
                               connections)
    if loop is not None:
        first = next(c for c in connections if c.src == loop[0] and c.dst == loop[1])
        raise UserError("algebraic loop: " + " -> ".join(str(v) for v in loop)
                        + " (each input on it passes straight through to an output)",
                        first.where, "break the loop: remove a connection, or put an FMU "
                                     "without direct feedthrough into it")
    names = list(instances)
    order = _check_order(scenario, names) or gauss_seidel_order(
        names, connections, feedthrough_inputs(instances))
    inputs_set: dict[VarRef, Connection | StimulusDef] = {**connected}
    inputs_set.update({s.target: s for s in stimuli})
    check_whole_arrays(instances, inputs_set)
    clocked_inputs = check_clocked_inputs(models_of(instances), inputs_set)
    record = _record(scenario, instances, set(inputs_set))
    _check_plots(scenario, record, connections)
    exp = scenario.experiment
    uses = [Use(n, i.model, i.step_multiple, i.where) for n, i in instances.items()]
    check_capabilities(uses, n_steps, exp.step)
    clock_loop = clock_loop_reason(uses, exp.step, clocked_inputs)
    check_result_size(-(-n_steps // every) + 1, 1 + len(record), exp.step, every,
                      scenario.where("experiment", "stop"))
    return System(scenario=scenario, instances=instances, connections=connections,
                  stimuli=stimuli, order=order, record=record, start=exp.start, stop=exp.stop,
                  step=exp.step, n_steps=n_steps, record_every=every,
                  tolerance=exp.tolerance, algorithm=scenario.algorithm,
                  inputs_set=inputs_set, clock_loop=clock_loop)


# ---- live instances ---------------------------------------------------------------------------


class Instances:
    """The instantiated FMUs of a system, kept alive across runs (reset in between).

    Use as a context manager, or call close(). Files are extracted once per FMU file (once per
    instance for FMUs that can be instantiated only once per process)."""

    def __init__(self, system: System):
        self.system = system
        self.slaves: dict[str, Instance] = {}
        self._folders: list[Path] = []
        self.runs = 0
        shared: dict[Path, Path] = {}
        try:
            for name, inst in system.instances.items():
                model = inst.model
                if model.once_per_process or model.path not in shared:
                    folder = extract(model)
                    self._folders.append(folder)
                    shared.setdefault(model.path, folder)
                else:
                    folder = shared[model.path]
                self.slaves[name] = open_instance(model, name, folder)
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Instances:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def prepare_run(self) -> None:
        """Bring every instance back to the instantiated state (reset after a run)."""
        if self.runs:
            for slave in self.slaves.values():
                slave.reset()
        self.runs += 1

    def terminate(self, time: float) -> list[FmuFailure]:
        """Terminate every instance that allows it; failures are returned."""
        problems: list[FmuFailure] = []
        for slave in self.slaves.values():
            try:
                slave.terminate(time)
            except FmuFailure as failure:
                problems.append(failure)
        return problems

    def close(self) -> None:
        for slave in self.slaves.values():
            slave.free()
        self.slaves.clear()
        for folder in self._folders:
            remove_extracted(folder)
        self._folders.clear()
