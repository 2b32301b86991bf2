"""What a run prepares before its first step: the parameters and start values (overrides
applied), the instances reset, the value buses, one prepared get and set per FMU and type,
the stimulus slots, the recorder. (The FMI calls of a run, the initialisation first, are the
loop stage's: orchestrate.run.loop.sequence.)

Buses (numpy arrays; the FMUs read and write them through ctypes pointers):

* output bus (Real: float64, Integer/Boolean: int32, the FMI 3.0 UInt32, Int64, UInt64: the
  wide bus, int64, a UInt64 as its 64 bits): slot 0 of the Real bus is the time,
  then each instance's region that its get of type T fills in one call (connection sources and
  recorded variables), then one slot per stimulus;
* input bus: each instance's region that its set of type T sends in one call (inputs set by the
  master), gathered from the output bus (connection sources and stimulus slots alike; a wide
  input connected to a narrower integer output from that output's bus).

Per kind the output bus and the input bus are the two halves of one array (the recorder's
``whole``), so that one copy of it records a row (see recorder.py); ``Plan.c_buses`` are
ctypes views of the buses through which the step loop copies single values (algorithms.py).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from orchestrate.fmi.description import Variable
from orchestrate.fmi.instance import ClockTick, Instance, RawFunction
from orchestrate.fmi.names import BOOLEAN, INTEGER, REAL, WIDE, FmuFailure
from orchestrate.run.loop.buses import BUS_DTYPES, KINDS, bus_kind, wide_bits
from orchestrate.run.loop.loopsource import StepFailed
from orchestrate.run.recorder import POST, PRE, Column, Recorder
from orchestrate.run.staging import Stimuli
from orchestrate.run.system import Connection, Instances, StimulusDef, System, VarRef
from orchestrate.scenario.schema import ScalarValue

TYPES = (REAL, INTEGER, BOOLEAN)
GROUPS = (REAL, "Float32", INTEGER, "Int8", "UInt8", "Int16", "UInt16", "Enumeration",
          BOOLEAN, *WIDE)
"""One get and one set per instance and group: a type, or the FMI 3.0 type of a narrower
Real or Integer (Variable.fmi_type); FMI 2.0 has Real, Integer and Boolean only."""


def _group(var: Variable) -> str:
    return var.fmi_type or var.type
CBus = ctypes.Array[ctypes.c_double] | ctypes.Array[ctypes.c_int] | ctypes.Array[
    ctypes.c_longlong]
_C_BUS = {"real": ctypes.c_double, "int": ctypes.c_int, "wide": ctypes.c_longlong}


class SetCall(NamedTuple):
    """One prepared set of type T of an instance: the values it sends sit in the input bus
    at slots lo, lo+1, ...; each is gathered from an output-bus slot (`sources`)."""

    name: str                            # its C name (from the version module)
    function: RawFunction
    vrs: ctypes.Array[ctypes.c_uint]
    n: ctypes.c_size_t
    pointer: ctypes.c_void_p             # into the input bus at lo
    kind: str                            # bus kind: 'real', 'int' or 'wide'
    lo: int
    sources: tuple[int, ...]
    source_index: NDArray[np.intp]       # the sources as an index array ...
    target: NDArray[np.generic]          # ... for output_bus.take(source_index, None, target)
    counted: bool = False                # the call also takes the value count (FMI 3.0)
    scratch: ctypes.Array[ctypes.c_bool] | None = None   # C bools the call sends (FMI 3.0)
    values: ctypes.c_size_t | None = None   # with arrays: the values, more than the vrs
    source_kinds: tuple[str, ...] = ()   # the bus of each source when not all are on the
                                         # call's (a wide input from an Int32 output)

    def from_kind(self, pos: int) -> str:
        """The bus kind of the output-bus slot the pos-th value comes from."""
        return self.source_kinds[pos] if self.source_kinds else self.kind

    @property
    def one_bus(self) -> bool:
        """Do all values come from the output bus of the call's own kind (one gather)?"""
        return not self.source_kinds

    def gather(self, buses: dict[tuple[str, str], NDArray[np.generic]]) -> None:
        """The values from the output bus into the input bus (outside the step loop)."""
        if self.one_bus:
            buses[(PRE, self.kind)].take(self.source_index, None, self.target, "clip")
            return
        for pos, slot in enumerate(self.sources):
            self.target[pos] = buses[(PRE, self.from_kind(pos))][slot]


class GetCall(NamedTuple):
    """One prepared get of type T of an instance, into its region of the output bus."""

    name: str                            # its C name (from the version module)
    function: RawFunction
    vrs: ctypes.Array[ctypes.c_uint]
    n: ctypes.c_size_t
    pointer: ctypes.c_void_p
    counted: bool = False                # the call also takes the value count (FMI 3.0)
    scratch: ctypes.Array[ctypes.c_bool] | None = None   # C bools the call fills (FMI 3.0)
    values: ctypes.c_size_t | None = None   # with arrays: the values, more than the vrs
    kind: str = "real"                   # bus kind
    lo: int = 0                          # its region of the output bus starts here ...
    target: NDArray[np.generic] | None = None   # ... and is this view (with a scratch)

    def args(self, component: ctypes.c_void_p) -> tuple[object, ...]:
        return ((component, self.vrs, self.n, self.pointer, self.values or self.n)
                if self.counted else (component, self.vrs, self.n, self.pointer))


@dataclass
class InstancePlan:
    index: int
    name: str
    slave: Instance
    sets: tuple[SetCall, ...]
    gets: tuple[GetCall, ...]
    multiple: int
    h: ctypes.c_double
    k_last_full: int     # last macro index k whose step of `multiple` ends by the stop time
    clocked: dict[str, tuple[SetCall, ...]] = field(default_factory=dict)
    """Input clock -> the sets of the clocked inputs it clocks (made only at its ticks)."""
    ticked: dict[str, tuple[GetCall, ...]] = field(default_factory=dict)
    """Triggered output clock -> the gets of the clocked outputs it clocks (made only in
    the Event Mode where it ticked, after the updates)."""

    def check(self, name: str, status: int, t: float) -> None:
        self.slave.check(name, status, t)

    def do_step(self, t: float, h: float) -> None:
        """The step t -> t + h outside the step loop (a retried step)."""
        self.slave.step(t, h)

    def set_inputs(self, buses: dict[tuple[str, str], NDArray[np.generic]], t: float) -> None:
        """Gather the inputs from the output bus and set them (outside the step loop)."""
        for call in self.sets:
            self._set(call, buses, t)

    def set_clocked(self, buses: dict[tuple[str, str], NDArray[np.generic]],
                    ticking: Sequence[ClockTick], t: float) -> None:
        """The clocked inputs of the ticking input clocks, gathered from the output bus and
        set (the instance's ``on_tick``: in Event Mode, after the clocks were set active)."""
        for clock in ticking:
            for call in self.clocked.get(clock.name, ()):
                self._set(call, buses, t)

    def get_clocked(self, ticked: Sequence[ClockTick], t: float) -> None:
        """The clocked outputs of the triggered output clocks that ticked, got into the
        output bus (the instance's ``on_output_tick``: in Event Mode, after the updates)."""
        for clock in ticked:
            self._get(self.ticked.get(clock.name, ()), t)

    def _set(self, call: SetCall, buses: dict[tuple[str, str], NDArray[np.generic]],
             t: float) -> None:
        call.gather(buses)
        if call.scratch is not None:   # as the step loop does (algorithms._sets)
            for pos, value in enumerate(call.target.tolist()):
                call.scratch[pos] = value
            call.target[:] = list(call.scratch)
        self.check(call.name, call.function(
            self.slave.component, call.vrs, call.n, call.pointer,
            *((call.values or call.n,) if call.counted else ())), t)

    def get_outputs(self, t: float) -> None:
        self._get(self.gets, t)

    def _get(self, calls: Sequence[GetCall], t: float) -> None:
        for call in calls:
            self.check(call.name, call.function(*call.args(self.slave.component)), t)
            if call.scratch is not None and call.target is not None:
                call.target[:] = list(call.scratch)


@dataclass
class Plan:
    system: System
    instances: list[InstancePlan]          # listing order
    order: list[InstancePlan]              # Gauss-Seidel order (also initialisation order)
    buses: dict[tuple[str, str], NDArray[np.generic]]   # (PRE|POST, real|int) -> bus
    c_buses: dict[tuple[str, str], CBus]   # ctypes views of the same buses
    stimuli: Stimuli
    recorder: Recorder
    values: dict[str, list[tuple[Variable, ScalarValue]]] = field(default_factory=dict)
    t: ctypes.c_double = field(default_factory=ctypes.c_double)

    def failure(self, exc: StepFailed) -> FmuFailure:
        """The FmuFailure of a call that failed in the step loop."""
        return self.instances[exc.index].slave.failure(
            exc.function, exc.status, self.system.time(exc.k) if exc.time is None else exc.time)

    def inputs_at_stop(self) -> None:
        """The input bus as the master would set it at the stop time (stimuli sampled
        there, connected inputs from the last outputs), without calling the FMUs: the last
        row's inputs."""
        self.stimuli.set_at(self.system.time(self.system.n_steps))
        for inst in self.instances:
            for call in inst.sets:
                call.gather(self.buses)
                if call.scratch is not None:   # as the FMU would get them (Float32 ...)
                    for pos, value in enumerate(call.target.tolist()):
                        call.scratch[pos] = value
                    call.target[:] = list(call.scratch)


def _pointer(bus: NDArray[np.generic], lo: int) -> ctypes.c_void_p:
    return ctypes.c_void_p(int(bus.ctypes.data) + lo * bus.itemsize)


def _start(var: Variable) -> float | int:
    value = var.start_value
    if value is None:
        return 0
    if isinstance(value, bool):
        return int(value)
    return wide_bits(int(value)) if var.type in WIDE else value


@dataclass
class _Layout:
    """Slots of every variable on the buses (counted before the buses exist)."""

    out_slot: dict[VarRef, int] = field(default_factory=dict)
    in_slot: dict[VarRef, int] = field(default_factory=dict)
    out_size: dict[str, int] = field(default_factory=lambda: {"real": 1, "int": 0, "wide": 0})
    in_size: dict[str, int] = field(default_factory=lambda: {"real": 0, "int": 0, "wide": 0})
    gets: dict[str, dict[str, list[Variable]]] = field(default_factory=dict)
    sets: dict[str, dict[str, list[Variable]]] = field(default_factory=dict)
    clocked: dict[str, dict[str, dict[str, list[Variable]]]] = field(default_factory=dict)
    ticked: dict[str, dict[str, dict[str, list[Variable]]]] = field(default_factory=dict)
    stim_slot: dict[VarRef, int] = field(default_factory=dict)

    def take_out(self, ref: VarRef, kind: str) -> None:
        self.out_slot[ref] = self.out_size[bus_kind(kind)]
        self.out_size[bus_kind(kind)] += 1

    def take_in(self, ref: VarRef, kind: str) -> None:
        self.in_slot[ref] = self.in_size[bus_kind(kind)]
        self.in_size[bus_kind(kind)] += 1


def _layout(system: System) -> _Layout:
    lay = _Layout()
    sources = {c.src for c in system.connections}
    recorded = set(system.record)
    for name, inst in system.instances.items():
        lay.gets[name] = {t: [] for t in GROUPS}
        lay.sets[name] = {t: [] for t in GROUPS}
        lay.clocked[name] = {}
        lay.ticked[name] = {}
        triggered = {c.name for c in inst.model.clocks if c.triggered}
        # an array is got as a whole (FMI 3.0: one value reference, all its elements)
        wanted_arrays = {v.array for v in inst.model.variables.values()
                         if v.array is not None and (VarRef(name, v.name) in sources
                                                     or VarRef(name, v.name) in recorded)}
        for var in inst.model.variables.values():
            ref = VarRef(name, var.name)
            if not inst.model.moves(var):
                continue
            if ref in system.inputs_set and var.clocks:   # set at its clock's ticks only
                groups = lay.clocked[name].setdefault(var.clocks[0], {t: [] for t in GROUPS})
                groups[_group(var)].append(var)
            elif ref in system.inputs_set:
                lay.sets[name][_group(var)].append(var)
            elif ref in sources or ref in recorded or (var.array is not None
                                                       and var.array in wanted_arrays):
                if var.clocks and set(var.clocks) <= triggered:   # got at its clock's ticks
                    groups = lay.ticked[name].setdefault(var.clocks[0],
                                                         {t: [] for t in GROUPS})
                    groups[_group(var)].append(var)
                else:
                    lay.gets[name][_group(var)].append(var)
        for kind in GROUPS:
            for var in lay.gets[name][kind]:
                lay.take_out(VarRef(name, var.name), kind)
            for var in lay.sets[name][kind]:
                lay.take_in(VarRef(name, var.name), kind)
        for groups in lay.clocked[name].values():
            for kind in GROUPS:
                for var in groups[kind]:
                    lay.take_in(VarRef(name, var.name), kind)
        for groups in lay.ticked[name].values():
            for kind in GROUPS:
                for var in groups[kind]:
                    lay.take_out(VarRef(name, var.name), kind)
    for s in system.stimuli:
        lay.stim_slot[s.target] = lay.out_size[bus_kind(s.variable.type)]
        lay.out_size[bus_kind(s.variable.type)] += 1
    return lay


def _source_slot(system: System, lay: _Layout, ref: VarRef) -> tuple[str, int]:
    """The bus kind and output-bus slot an input set by the master is gathered from."""
    driver: Connection | StimulusDef = system.inputs_set[ref]
    if isinstance(driver, StimulusDef):
        return bus_kind(driver.variable.type), lay.stim_slot[ref]
    return bus_kind(_group(system.variable(driver.src))), lay.out_slot[driver.src]


def _scratch(slave: Instance, kind: str, n: int) -> ctypes.Array[ctypes.c_bool] | None:
    """The C array a get or set of group kind goes through when its C values are not the
    bus's (FMI 3.0 Boolean, Float32, Int8 ...); None when the call uses the bus itself."""
    ctype = slave.version.scratch_types.get(kind)
    return None if ctype is None else (ctype * n)()


def _address(array: ctypes.Array[ctypes.c_bool]) -> ctypes.c_void_p:
    return ctypes.c_void_p(ctypes.addressof(array))


def _vrs(variables: list[Variable]) -> list[int]:
    """The value references of a call: each array's once (its elements follow each other,
    in order, all of them)."""
    out: list[int] = []
    for var in variables:
        if var.array is None or var.element == 0:
            out.append(var.vr)
    return out


def _set_calls(system: System, lay: _Layout, name: str, slave: Instance,
               buses: dict[tuple[str, str], NDArray[np.generic]],
               groups: dict[str, list[Variable]] | None = None) -> tuple[SetCall, ...]:
    """The instance's sets per group (of `groups`: default its inputs set every step)."""
    calls: list[SetCall] = []
    for kind in GROUPS:
        variables = (lay.sets[name] if groups is None else groups)[kind]
        if not variables:
            continue
        refs = [VarRef(name, v.name) for v in variables]
        lo = lay.in_slot[refs[0]]
        bus_in = buses[(POST, bus_kind(kind))]
        located = [_source_slot(system, lay, r) for r in refs]
        sources = tuple(slot for _, slot in located)
        source_kinds = tuple(k for k, _ in located)
        raw = slave.raw.set[kind]
        scratch = _scratch(slave, kind, len(refs))
        vrs = _vrs(variables)
        calls.append(SetCall(
            name=raw.name, function=raw.function,
            vrs=(ctypes.c_uint * len(vrs))(*vrs), n=ctypes.c_size_t(len(vrs)),
            values=None if len(vrs) == len(refs) else ctypes.c_size_t(len(refs)),
            pointer=_pointer(bus_in, lo) if scratch is None else _address(scratch),
            kind=bus_kind(kind), lo=lo, sources=sources,
            source_index=np.array(sources, dtype=np.intp), target=bus_in[lo:lo + len(refs)],
            counted=slave.version.values_counted, scratch=scratch,
            source_kinds=() if all(k == bus_kind(kind) for k in source_kinds) else source_kinds))
    return tuple(calls)


def _get_calls(lay: _Layout, name: str, slave: Instance,
               buses: dict[tuple[str, str], NDArray[np.generic]],
               groups: dict[str, list[Variable]] | None = None) -> tuple[GetCall, ...]:
    """The instance's gets per group (of `groups`: default its outputs got every step)."""
    calls: list[GetCall] = []
    for kind in GROUPS:
        variables = (lay.gets[name] if groups is None else groups)[kind]
        if not variables:
            continue
        lo = lay.out_slot[VarRef(name, variables[0].name)]
        raw = slave.raw.get[kind]
        scratch = _scratch(slave, kind, len(variables))
        vrs = _vrs(variables)
        calls.append(GetCall(
            name=raw.name, function=raw.function,
            vrs=(ctypes.c_uint * len(vrs))(*vrs), n=ctypes.c_size_t(len(vrs)),
            values=None if len(vrs) == len(variables) else ctypes.c_size_t(len(variables)),
            pointer=(_pointer(buses[(PRE, bus_kind(kind))], lo) if scratch is None
                     else _address(scratch)),
            counted=slave.version.values_counted, scratch=scratch, kind=bus_kind(kind), lo=lo,
            target=buses[(PRE, bus_kind(kind))][lo:lo + len(variables)]))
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


def row_times(system: System) -> NDArray[np.float64]:
    """The time of each row of a complete run: every record_every-th communication point
    and the stop."""
    rows = -(-system.n_steps // system.record_every) + 1
    k = np.minimum(np.arange(rows) * system.record_every, system.n_steps)
    times = system.start + k * system.step
    times[-1] = system.time(system.n_steps)
    return times


def _buses(sizes: dict[str, tuple[int, int]]) -> tuple[
        dict[str, NDArray[np.generic]], dict[tuple[str, str], NDArray[np.generic]],
        dict[tuple[str, str], CBus]]:
    """Per kind one array, its output half and input half, and ctypes views of both."""
    whole: dict[str, NDArray[np.generic]] = {
        kind: np.zeros(sum(sizes[kind]), dtype=BUS_DTYPES[kind]) for kind in KINDS}
    buses: dict[tuple[str, str], NDArray[np.generic]] = {}
    c_buses: dict[tuple[str, str], CBus] = {}
    for kind, (n_out, n_in) in sizes.items():
        buses[(PRE, kind)] = whole[kind][:n_out]
        buses[(POST, kind)] = whole[kind][n_out:]
        ctype = _C_BUS[kind]
        memory = memoryview(whole[kind])  # type: ignore[arg-type]  # ctypes views share it
        c_buses[(PRE, kind)] = (ctype * n_out).from_buffer(memory)
        c_buses[(POST, kind)] = (ctype * n_in).from_buffer(memory, n_out * memory.itemsize)
    return whole, buses, c_buses


def _stimuli(system: System, lay: _Layout,
             buses: dict[tuple[str, str], NDArray[np.generic]]) -> Stimuli:
    by_kind: dict[str, list[StimulusDef]] = {"real": [], "int": [], "wide": []}
    for s in sorted(system.stimuli, key=lambda s: lay.stim_slot[s.target]):
        by_kind[bus_kind(s.variable.type)].append(s)
    views: dict[str, NDArray[np.generic]] = {}
    for kind, stims in by_kind.items():
        if stims:
            lo = lay.stim_slot[stims[0].target]
            views[kind] = buses[(PRE, kind)][lo:lo + len(stims)]
    return Stimuli(by_kind=by_kind, views=views, start=system.start, step=system.step,
                   slots={kind: [lay.stim_slot[s.target] for s in stims]
                          for kind, stims in by_kind.items()})


def build_plan(system: System, live: Instances,
               overrides: Mapping[str, ScalarValue] | None = None) -> Plan:
    """Everything one run prepares: the parameters and start values with overrides
    ({'inst.var': value}, checked: UserError) applied, the instances back in the instantiated
    state (reset when they ran before; their Warning counts cleared), the buses (holding the
    start values), the prepared calls of every instance, the stimuli and the recorder."""
    values = system.with_values(overrides or {})
    live.prepare_run()
    for slave in live.slaves.values():
        slave.warnings.clear()
    lay = _layout(system)
    whole, buses, c_buses = _buses({
        "real": (lay.out_size["real"], max(lay.in_size["real"], 1)),
        "int": (max(lay.out_size["int"], 1), max(lay.in_size["int"], 1)),
        "wide": (max(lay.out_size["wide"], 1), max(lay.in_size["wide"], 1))})
    for ref, slot in lay.out_slot.items():
        var = system.variable(ref)
        buses[(PRE, bus_kind(var.type))][slot] = _start(var)
    for ref, slot in lay.in_slot.items():
        var = system.variable(ref)
        buses[(POST, bus_kind(var.type))][slot] = _start(var)
    plans: dict[str, InstancePlan] = {}
    for index, (name, inst) in enumerate(system.instances.items()):
        slave = live.slaves[name]
        n = inst.step_multiple
        if inst.model.clocks:
            slave.schedule_clocks(system.step)
        plans[name] = InstancePlan(
            index=index, name=name, slave=slave,
            sets=_set_calls(system, lay, name, slave, buses),
            gets=_get_calls(lay, name, slave, buses), multiple=n,
            h=ctypes.c_double(n * system.step), k_last_full=system.n_steps - n,
            clocked={clock: _set_calls(system, lay, name, slave, buses, groups)
                     for clock, groups in lay.clocked[name].items()},
            ticked={clock: _get_calls(lay, name, slave, buses, groups)
                    for clock, groups in lay.ticked[name].items()})
        if inst.model.clocks:
            slave.on_tick = functools.partial(plans[name].set_clocked, buses)
            slave.on_output_tick = plans[name].get_clocked
    times = row_times(system)
    recorder = Recorder(_columns(system, lay), len(times), buses, times=times,
                        every=system.record_every, whole=whole)
    return Plan(system=system, instances=list(plans.values()),
                order=[plans[n] for n in system.order], buses=buses, c_buses=c_buses,
                stimuli=_stimuli(system, lay, buses), recorder=recorder, values=values)


def result_columns(system: System) -> list[Column]:
    """The columns a run of the system records (without instantiating anything)."""
    return _columns(system, _layout(system))
