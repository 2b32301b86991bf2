"""What a run prepares before its first step: the value buses, one prepared get and set
per FMU and type, the stimulus slots, the recorder; and the FMI initialisation sequence.

Buses (numpy arrays; the FMUs read and write them through ctypes pointers):

* output bus (Real: float64, Integer/Boolean: int32): slot 0 of the Real bus is the time,
  then each instance's region that its fmi2Get<T> fills in one call (connection sources and
  recorded variables), then one slot per stimulus;
* input bus: each instance's region that its fmi2Set<T> sends in one call (inputs set by the
  master), gathered from the output bus (connection sources and stimulus slots alike).

Per kind the output bus and the input bus are the two halves of one array (``Plan.whole``),
so that one copy of it records a row (see recorder.py); ``Plan.c_buses`` are ctypes views
of the buses through which the step loops copy single values (algorithms.py).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from orchestrate.errors import FmuFailure
from orchestrate.fmu_io import BOOLEAN, INTEGER, REAL, STRING, RawFunction, Slave, Variable
from orchestrate.recorder import POST, PRE, Column, Recorder
from orchestrate.scenario import ScalarValue
from orchestrate.stimuli import evaluate
from orchestrate.system import Connection, Instances, StimulusDef, System, VarRef

TYPES = (REAL, INTEGER, BOOLEAN)
_CTYPES: dict[str, type[ctypes.c_double] | type[ctypes.c_int]] = {
    REAL: ctypes.c_double, INTEGER: ctypes.c_int, BOOLEAN: ctypes.c_int}

# prepared calls (plain tuples; algorithms.compile_loop binds their parts to local names)
SetCall = tuple[Callable[..., object], NDArray[np.intp], NDArray[np.generic], RawFunction,
                ctypes.Array[ctypes.c_uint], ctypes.c_size_t, ctypes.c_void_p, str]
GetCall = tuple[RawFunction, ctypes.Array[ctypes.c_uint], ctypes.c_size_t, ctypes.c_void_p, str]
StimulusRows = tuple[tuple[Callable[..., object], NDArray[np.generic]], ...]


def _bus(kind: str) -> str:
    return "real" if kind == REAL else "int"


@dataclass
class InstancePlan:
    index: int
    name: str
    slave: Slave
    sets: tuple[SetCall, ...]
    gets: tuple[GetCall, ...]
    multiple: int
    h: ctypes.c_double
    k_last_full: int     # last macro index k whose step of `multiple` ends by the stop time
    # per set call: (bus kind, first slot in the input bus, output-bus slot of each value)
    set_slots: tuple[tuple[str, int, tuple[int, ...]], ...] = ()


@dataclass
class Plan:
    system: System
    instances: list[InstancePlan]          # listing order
    order: list[InstancePlan]              # Gauss-Seidel order (also initialisation order)
    buses: dict[tuple[str, str], NDArray[np.generic]]   # (PRE|POST, real|int) -> bus
    stimuli: dict[str, list[StimulusDef]]  # real|int -> stimuli in slot order
    stimulus_views: dict[str, NDArray[np.generic]]
    recorder: Recorder
    t: ctypes.c_double = field(default_factory=ctypes.c_double)
    whole: dict[str, NDArray[np.generic]] = field(default_factory=dict)  # kind -> [out | in]
    c_buses: dict[tuple[str, str], ctypes.Array[ctypes.c_double] | ctypes.Array[ctypes.c_int]
                  ] = field(default_factory=dict)
    stimulus_slots: dict[str, list[int]] = field(default_factory=dict)  # kind -> out slots

    def stimulus_columns(self, times: NDArray[np.float64]) -> list[list[float] | list[int]]:
        """Per stimulus (Real ones first, then Integer/Boolean, each in slot order) its
        values at the given times as a list, typed as its bus holds them."""
        columns: list[list[float] | list[int]] = []
        for kind, stims in self.stimuli.items():
            dtype = self.buses[(PRE, kind)].dtype
            for s in stims:
                values = evaluate(s.spec, times, s.table)
                if s.variable.type == INTEGER:
                    values = np.rint(values)
                elif s.variable.type == BOOLEAN:
                    values = values != 0
                columns.append(np.asarray(values).astype(dtype).tolist())
        return columns

    def row_times(self) -> NDArray[np.float64]:
        """The time of each row of a complete run."""
        system = self.system
        rows = self.recorder.capacity
        k = np.minimum(np.arange(rows) * system.record_every, system.n_steps)
        times = system.start + k * system.step
        times[-1] = system.time(system.n_steps)
        return times

    def stimulus_rows(self, times: NDArray[np.float64]) -> StimulusRows:
        """Stimulus values at the given times, ready for set_stimuli: per bus kind the
        (len(times), n) block's take method and the bus slots it fills."""
        rows: list[tuple[Callable[..., object], NDArray[np.generic]]] = []
        for kind, stims in self.stimuli.items():
            if not stims:
                continue
            block = np.empty((len(times), len(stims)), dtype=self.buses[(PRE, kind)].dtype)
            for j, s in enumerate(stims):
                values = evaluate(s.spec, times, s.table)
                if s.variable.type == INTEGER:
                    values = np.rint(values)
                elif s.variable.type == BOOLEAN:
                    values = values != 0
                block[:, j] = values
            rows.append((block.take, self.stimulus_views[kind]))
        return tuple(rows)

    @staticmethod
    def set_stimuli(rows: StimulusRows, j: int) -> None:
        """Copy row j of the stimulus blocks into the bus slots (no temporary arrays)."""
        for take, slots in rows:
            take(j, 0, slots, "clip")

    def gather_inputs(self) -> None:
        """Fill the input bus from the output bus without calling the FMUs (last row)."""
        for inst in self.instances:
            for take, src, dst, *_ in inst.sets:
                take(src, None, dst, "clip")


def _pointer(bus: NDArray[np.generic], lo: int) -> ctypes.c_void_p:
    return ctypes.c_void_p(int(bus.ctypes.data) + lo * bus.itemsize)


def _start(var: Variable) -> float | int:
    value = var.start_value
    return 0 if value is None else int(value) if isinstance(value, bool) else value


@dataclass
class _Layout:
    """Slots of every variable on the buses (counted before the buses exist)."""

    out_slot: dict[VarRef, int] = field(default_factory=dict)
    in_slot: dict[VarRef, int] = field(default_factory=dict)
    out_size: dict[str, int] = field(default_factory=lambda: {"real": 1, "int": 0})
    in_size: dict[str, int] = field(default_factory=lambda: {"real": 0, "int": 0})
    gets: dict[str, dict[str, list[Variable]]] = field(default_factory=dict)
    sets: dict[str, dict[str, list[Variable]]] = field(default_factory=dict)
    stim_slot: dict[VarRef, int] = field(default_factory=dict)

    def take_out(self, ref: VarRef, kind: str) -> None:
        self.out_slot[ref] = self.out_size[_bus(kind)]
        self.out_size[_bus(kind)] += 1

    def take_in(self, ref: VarRef, kind: str) -> None:
        self.in_slot[ref] = self.in_size[_bus(kind)]
        self.in_size[_bus(kind)] += 1


def _layout(system: System) -> _Layout:
    lay = _Layout()
    sources = {c.src for c in system.connections}
    recorded = set(system.record)
    for name, inst in system.instances.items():
        lay.gets[name] = {t: [] for t in TYPES}
        lay.sets[name] = {t: [] for t in TYPES}
        for var in inst.model.variables.values():
            ref = VarRef(name, var.name)
            if var.type == STRING:
                continue
            if ref in system.inputs_set:
                lay.sets[name][var.type].append(var)
            elif ref in sources or ref in recorded:
                lay.gets[name][var.type].append(var)
        for kind in TYPES:
            for var in lay.gets[name][kind]:
                lay.take_out(VarRef(name, var.name), kind)
            for var in lay.sets[name][kind]:
                lay.take_in(VarRef(name, var.name), kind)
    for s in system.stimuli:
        lay.stim_slot[s.target] = lay.out_size[_bus(s.variable.type)]
        lay.out_size[_bus(s.variable.type)] += 1
    return lay


def _source_slot(system: System, lay: _Layout, ref: VarRef) -> int:
    driver: Connection | StimulusDef = system.inputs_set[ref]
    if isinstance(driver, StimulusDef):
        return lay.stim_slot[ref]
    return lay.out_slot[driver.src]


def _set_calls(system: System, lay: _Layout, name: str, slave: Slave,
               buses: dict[tuple[str, str], NDArray[np.generic]]) -> tuple[SetCall, ...]:
    calls: list[SetCall] = []
    for kind in TYPES:
        variables = lay.sets[name][kind]
        if not variables:
            continue
        refs = [VarRef(name, v.name) for v in variables]
        lo = lay.in_slot[refs[0]]
        bus_in, bus_out = buses[(POST, _bus(kind))], buses[(PRE, _bus(kind))]
        sources = np.array([_source_slot(system, lay, r) for r in refs], dtype=np.intp)
        target = bus_in[lo:lo + len(refs)]
        vrs = (ctypes.c_uint * len(refs))(*(v.vr for v in variables))
        calls.append((bus_out.take, sources, target, slave.raw.set[kind], vrs,
                      ctypes.c_size_t(len(refs)), _pointer(bus_in, lo), f"fmi2Set{kind}"))
    return tuple(calls)


def _get_calls(lay: _Layout, name: str, slave: Slave,
               buses: dict[tuple[str, str], NDArray[np.generic]]) -> tuple[GetCall, ...]:
    calls: list[GetCall] = []
    for kind in TYPES:
        variables = lay.gets[name][kind]
        if not variables:
            continue
        lo = lay.out_slot[VarRef(name, variables[0].name)]
        vrs = (ctypes.c_uint * len(variables))(*(v.vr for v in variables))
        calls.append((slave.raw.get[kind], vrs, ctypes.c_size_t(len(variables)),
                      _pointer(buses[(PRE, _bus(kind))], lo), f"fmi2Get{kind}"))
    return tuple(calls)


def _columns(system: System, lay: _Layout) -> list[Column]:
    columns = [Column("time", REAL, PRE, 0, "s", "independent")]
    for ref in system.record:
        var = system.variable(ref)
        if ref in lay.in_slot:
            columns.append(Column(str(ref), var.type, POST, lay.in_slot[ref], var.unit,
                                  var.causality))
        else:
            columns.append(Column(str(ref), var.type, PRE, lay.out_slot[ref], var.unit,
                                  var.causality))
    return columns


def n_rows(system: System) -> int:
    """Rows of a complete run: every record_every-th communication point and the stop."""
    return -(-system.n_steps // system.record_every) + 1


def _set_slots(system: System, lay: _Layout, name: str
               ) -> tuple[tuple[str, int, tuple[int, ...]], ...]:
    slots: list[tuple[str, int, tuple[int, ...]]] = []
    for kind in TYPES:
        refs = [VarRef(name, v.name) for v in lay.sets[name][kind]]
        if refs:
            slots.append((_bus(kind), lay.in_slot[refs[0]],
                          tuple(_source_slot(system, lay, r) for r in refs)))
    return tuple(slots)


def build_plan(system: System, live: Instances) -> Plan:
    lay = _layout(system)
    sizes = {"real": (lay.out_size["real"], max(lay.in_size["real"], 1)),
             "int": (max(lay.out_size["int"], 1), max(lay.in_size["int"], 1))}
    whole: dict[str, NDArray[np.generic]] = {
        "real": np.zeros(sum(sizes["real"]), dtype=np.float64),
        "int": np.zeros(sum(sizes["int"]), dtype=np.int32)}
    buses: dict[tuple[str, str], NDArray[np.generic]] = {}
    c_buses: dict[tuple[str, str], ctypes.Array[ctypes.c_double] | ctypes.Array[ctypes.c_int]
                  ] = {}
    for kind, (n_out, n_in) in sizes.items():
        buses[(PRE, kind)] = whole[kind][:n_out]
        buses[(POST, kind)] = whole[kind][n_out:]
        ctype = ctypes.c_double if kind == "real" else ctypes.c_int
        memory = memoryview(whole[kind])  # type: ignore[arg-type]  # ctypes views share it
        c_buses[(PRE, kind)] = (ctype * n_out).from_buffer(memory)
        c_buses[(POST, kind)] = (ctype * n_in).from_buffer(memory, n_out * memory.itemsize)
    for ref, slot in lay.out_slot.items():
        var = system.variable(ref)
        buses[(PRE, _bus(var.type))][slot] = _start(var)
    for ref, slot in lay.in_slot.items():
        var = system.variable(ref)
        buses[(POST, _bus(var.type))][slot] = _start(var)
    plans: dict[str, InstancePlan] = {}
    for index, (name, inst) in enumerate(system.instances.items()):
        slave = live.slaves[name]
        n = inst.step_multiple
        plans[name] = InstancePlan(
            index=index, name=name, slave=slave,
            sets=_set_calls(system, lay, name, slave, buses),
            gets=_get_calls(lay, name, slave, buses), multiple=n,
            h=ctypes.c_double(n * system.step), k_last_full=system.n_steps - n,
            set_slots=_set_slots(system, lay, name))
    stimuli: dict[str, list[StimulusDef]] = {"real": [], "int": []}
    for s in sorted(system.stimuli, key=lambda s: lay.stim_slot[s.target]):
        stimuli[_bus(s.variable.type)].append(s)
    views: dict[str, NDArray[np.generic]] = {}
    for kind, stims in stimuli.items():
        if stims:
            lo = lay.stim_slot[stims[0].target]
            views[kind] = buses[(PRE, kind)][lo:lo + len(stims)]
    recorder = Recorder(_columns(system, lay), n_rows(system), buses)
    return Plan(system=system, instances=list(plans.values()),
                order=[plans[n] for n in system.order], buses=buses, stimuli=stimuli,
                stimulus_views=views, recorder=recorder, whole=whole, c_buses=c_buses,
                stimulus_slots={kind: [lay.stim_slot[s.target] for s in stims]
                                for kind, stims in stimuli.items()})


# ---- initialisation ------------------------------------------------------------------------------


def _check(inst: InstancePlan, function: str, status: int, t: float) -> None:
    if status > 1:
        raise inst.slave.failure(function, status, t)


def _sets(inst: InstancePlan, t: float) -> None:
    for take, src, dst, fn, vrs, n, ptr, fname in inst.sets:
        take(src, None, dst, "clip")
        _check(inst, fname, fn(inst.slave.component, vrs, n, ptr), t)


def _gets(inst: InstancePlan, t: float) -> None:
    for fn, vrs, n, ptr, fname in inst.gets:
        _check(inst, fname, fn(inst.slave.component, vrs, n, ptr), t)


def initialize(plan: Plan, values: dict[str, list[tuple[Variable, ScalarValue]]]) -> None:
    """FMI 2.0 initialisation of every instance: set up the experiment, set parameters and
    start values, initialisation mode, one pass in Gauss-Seidel order setting inputs
    (connections and stimuli at the start time) and getting outputs, exit, outputs again."""
    system = plan.system
    t0 = system.start
    for inst in plan.instances:
        inst.slave.setup(system.tolerance, t0, system.stop)
        inst.slave.set_values(values[inst.name], t0)
    for inst in plan.instances:
        inst.slave.enter_initialization(t0)
    plan.set_stimuli(plan.stimulus_rows(np.array([t0])), 0)
    for inst in plan.order:
        _sets(inst, t0)
        _gets(inst, t0)
    for inst in plan.instances:
        inst.slave.exit_initialization(t0)
    for inst in plan.order:
        _gets(inst, t0)


def failure_of(plan: Plan, index: int, function: str, status: int, t: float) -> FmuFailure:
    return plan.instances[index].slave.failure(function, status, t)


def result_columns(system: System) -> list[Column]:
    """The columns a run of the system records (without instantiating anything)."""
    return _columns(system, _layout(system))
