"""The master algorithms: fixed-step Gauss-Seidel and Jacobi, with step multiples.

Communication points are t_k = start + k * step, computed from the integer k. Per macro
step from t_k:

* Gauss-Seidel: the instances step one after another in the system's order; just before its
  step each instance gets its inputs from the latest outputs (instances stepped earlier
  in this macro step already show their values at t_k+1), and right after it its outputs are
  read.
* Jacobi (libcosim's fixed-step algorithm): every instance gets its inputs from the outputs
  all instances had at t_k; then all step t_k -> t_k+1; then all outputs are read.
  Direct-feedthrough outputs are not re-evaluated within the step.

An instance with step multiple n steps from t_k with n * step at every k divisible by n (the
last one shortened to end at the stop time); its inputs are set only then. Its outputs are
read when its step is over (at the end of macro step k + n - 1, when the others reach its
time) and hold until its next step is over: libcosim's decimation. Stimuli are sampled at
t_k (zero-order hold) in both algorithms.

The step loop is generated for each plan (loop.py); this module emits its part of a macro
step: per instance the copies of its inputs and its set calls (one per type), its step, its
get calls, each guarded by the instance's step multiple, in the algorithm's order.
Values move between ctypes views of the buses one by one; sets of more than COPY_LIMIT
values gather them from the output bus with one ``ndarray.take`` (stimuli among them are
then staged into the output bus first, staging.py), unless some come from another bus (a
wide input connected to an Int32 output: one by one, as C converts int to long long).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence

from orchestrate.fmi.instance import ClockTick
from orchestrate.fmi.names import Status
from orchestrate.run.loop.loopsource import LoopWriter
from orchestrate.run.plan import GetCall, InstancePlan, Plan
from orchestrate.run.recorder import PRE

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"
COPY_LIMIT = 6       # sets of up to this many values copy them one by one

Part = Callable[[int], None]   # emits its lines at the given indent


def _sets(w: LoopWriter, plan: Plan, inst: InstancePlan, indent: int) -> None:
    i = inst.index
    comp = w.bind(f"c{i}", inst.slave.component)
    stimuli = plan.stimuli
    for j, call in enumerate(inst.sets):
        if w.one_by_one or len(call.sources) <= COPY_LIMIT or not call.one_bus:
            for pos, slot in enumerate(call.sources):   # a wide input's maybe from 'int'
                kind = call.from_kind(pos)
                source = stimuli.source(w, kind, slot) or w.output(kind, slot)
                w.copy(indent, w.input(call.kind, call.lo + pos), source)
        else:
            stimuli.stage(call.kind, call.sources)
            w.call(indent, w.bind(f"take{i}_{j}", plan.buses[(PRE, call.kind)].take),
                   [w.bind(f"src{i}_{j}", call.source_index), "None",
                    w.bind(f"dst{i}_{j}", call.target), "'clip'"])
        if call.scratch is not None:   # values of a narrower C type (FMI 3.0): from the
            scratch = w.bind(f"sb{i}_{j}", call.scratch)   # input bus, and back as the FMU
            for pos in range(len(call.sources)):            # gets them (what is recorded)
                w.copy(indent, f"{scratch}[{pos}]", w.input(call.kind, call.lo + pos))
                w.copy(indent, w.input(call.kind, call.lo + pos), f"{scratch}[{pos}]")
        n = w.bind(f"sn{i}_{j}", call.n)
        values = n if call.values is None else w.bind(f"sv{i}_{j}", call.values)
        w.checked_call(indent, i, call.name, w.bind(f"set{i}_{j}", call.function),
                       [comp, w.bind(f"svr{i}_{j}", call.vrs), n,
                        w.bind(f"sp{i}_{j}", call.pointer), *([values] if call.counted else [])])


def _step(w: LoopWriter, inst: InstancePlan, indent: int) -> None:
    i = inst.index
    comp = w.bind(f"c{i}", inst.slave.component)
    h_c = w.bind(f"h{i}", inst.h)
    if inst.multiple != 1:   # the last step of a multiple may end at the stop time
        h_c = w.step_size(h_c, inst.k_last_full)
    slave = inst.slave
    do_step = slave.raw.do_step
    outputs = [w.bind(f"so{i}_{j}", p) for j, p in enumerate(slave.step_pointers)]
    w.checked_call(indent, i, do_step.name, w.bind(f"step{i}", do_step.function),
                   [comp, w.time, h_c, w.true, *outputs])
    if slave.terminate_flag is not None:   # the step asked to end the run (FMI 3.0)
        w.stop_if(indent, i, do_step.name, f"term{i}", slave.terminate_flag,
                  int(Status.DISCARD))
    if slave.events is not None:
        _events(w, inst, comp, indent)


EVENT_TIME_TOL = 1e-9     # a step ending this close before the next time event reaches it


def _events(w: LoopWriter, inst: InstancePlan, comp: str, indent: int) -> None:
    """Event Mode after the step, when the step needs it or reached the next time event:
    enter it, the input clocks that tick set active, the triggered output clocks got, update
    the discrete states until no update is needed again, the triggered output clocks got
    again, the clocked outputs of those that ticked (either reading) got, back to Step Mode;
    an update that ends the simulation stops the run as the step's termination."""
    i, slave = inst.index, inst.slave
    ev = slave.events
    assert ev is not None
    reached = w.value(f"er{i}", ev.reached)
    due = w.all_of(w.value(f"ed{i}", ev.next_defined),
                   f"{reached} + {EVENT_TIME_TOL!r} * (1.0 + {w.absolute(reached)}) >= "
                   f"{w.value(f'et{i}', ev.next_time)}")
    ticks = [_tick(w, c) for c in slave.ticks]
    inner = w.when(indent, w.any_of(w.value(f"en{i}", ev.needed), due, *ticks))
    w.checked_call(inner, i, ev.enter.name, w.bind(f"eenter{i}", ev.enter.function), [comp])
    _clocks(w, inst, comp, inner, ticks, inputs=True)
    for j, clock in enumerate(slave.triggered):   # which ticked (before the updates)
        w.checked_call(inner, i, clock.call.name, w.bind(f"tclk{i}_{j}", clock.call.function),
                       [comp, w.bind(f"tvr{i}_{j}", clock.vrs), w.bind(f"tn{i}_{j}", clock.n),
                        w.bind(f"tv{i}_{j}", clock.values)])
    again = w.repeat(inner)
    w.checked_call(again, i, ev.update.name, w.bind(f"eupdate{i}", ev.update.function),
                   [comp, *(w.bind(f"eu{i}_{j}", p) for j, p in enumerate(ev.update_pointers))])
    w.until_not(again, w.value(f"ea{i}", ev.again))
    _clocks(w, inst, comp, inner, ticks, inputs=False)
    for j, clock in enumerate(slave.triggered):   # read again after the updates
        assert clock.after is not None
        w.checked_call(inner, i, clock.call.name, w.bind(f"tclk{i}_{j}", clock.call.function),
                       [comp, w.bind(f"tvr{i}_{j}", clock.vrs), w.bind(f"tn{i}_{j}", clock.n),
                        w.bind(f"ta{i}_{j}", clock.after)])
    for j, clock in enumerate(slave.triggered):   # its clocked outputs, got at its ticks
        calls = inst.ticked.get(clock.name, ())
        if calls:
            assert clock.after is not None
            before = w.value(f"tk{i}_{j}", ctypes.c_bool.from_buffer(clock.values))
            after = w.value(f"tka{i}_{j}", ctypes.c_bool.from_buffer(clock.after))
            _get_calls(w, inst, w.when(inner, w.any_of(before, after)), calls, f"t{j}_")
    w.stop_if(inner, i, slave.raw.do_step.name, f"eterm{i}", ev.terminate, int(Status.DISCARD))
    w.checked_call(inner, i, ev.leave.name, w.bind(f"eleave{i}", ev.leave.function), [comp])


def _tick(w: LoopWriter, clock: ClockTick) -> str:
    """The condition that the clock ticks at t_k+1, the end of macro step k (integers)."""
    if clock.shift == 0:
        return f"(k + 1) % {clock.period} == 0"
    return w.all_of(f"k + 1 >= {clock.shift}", f"(k + 1 - {clock.shift}) % {clock.period} == 0")


def _clocks(w: LoopWriter, inst: InstancePlan, comp: str, indent: int, ticks: list[str],
            inputs: bool) -> None:
    """In Event Mode at the end of the step: each input clock that ticks set active (before
    the updates), or each output clock that ticks got (after them)."""
    i = inst.index
    for j, (clock, tick) in enumerate(zip(inst.slave.ticks, ticks, strict=True)):
        if clock.is_input != inputs:
            continue
        when = w.when(indent, tick)
        w.checked_call(when, i, clock.call.name, w.bind(f"clk{i}_{j}", clock.call.function),
                       [comp, w.bind(f"cvr{i}_{j}", clock.vrs), w.bind(f"cn{i}_{j}", clock.n),
                        w.bind(f"cv{i}_{j}", clock.values)])


def _gets(w: LoopWriter, inst: InstancePlan, indent: int) -> None:
    _get_calls(w, inst, indent, inst.gets, "")


def _get_calls(w: LoopWriter, inst: InstancePlan, indent: int, calls: Sequence[GetCall],
               tag: str) -> None:
    """The gets of calls (their bound names told apart by tag)."""
    i = inst.index
    comp = w.bind(f"c{i}", inst.slave.component)
    for j, call in enumerate(calls):
        n = w.bind(f"gn{tag}{i}_{j}", call.n)
        values = n if call.values is None else w.bind(f"gv{tag}{i}_{j}", call.values)
        w.checked_call(indent, i, call.name, w.bind(f"get{tag}{i}_{j}", call.function),
                       [comp, w.bind(f"gvr{tag}{i}_{j}", call.vrs), n,
                        w.bind(f"gp{tag}{i}_{j}", call.pointer),
                        *([values] if call.counted else [])])
        if call.scratch is not None:   # values of a narrower C type: into the output bus
            scratch = w.bind(f"gb{tag}{i}_{j}", call.scratch)
            for pos in range((call.values or call.n).value):
                w.copy(indent, w.output(call.kind, call.lo + pos), f"{scratch}[{pos}]")


def _at_step_start(w: LoopWriter, inst: InstancePlan, indent: int, *parts: Part) -> None:
    """The parts only at the macro steps where the instance's own step starts."""
    if inst.multiple != 1:
        indent = w.when(indent, f"k % {inst.multiple} == 0")
    for part in parts:
        part(indent)


def _at_step_end(w: LoopWriter, inst: InstancePlan, indent: int, *parts: Part) -> None:
    """The parts only at the macro steps where the instance's own step ends (it has reached
    t_k+1): its outputs are passed on from then, as libcosim's decimation does."""
    if inst.multiple != 1:
        indent = w.when(indent, w.any_of(f"(k + 1) % {inst.multiple} == 0", "k == n_steps - 1"))
    for part in parts:
        part(indent)


def emit_macro_step(w: LoopWriter, plan: Plan, indent: int) -> None:
    """The algorithm's part of macro step k: every instance's sets, steps and gets."""
    order = [plan.instances[p.index] for p in plan.order]

    def sets(inst: InstancePlan) -> Part:
        return lambda ind: _sets(w, plan, inst, ind)

    def step(inst: InstancePlan) -> Part:
        return lambda ind: _step(w, inst, ind)

    def gets(inst: InstancePlan) -> Part:
        return lambda ind: _gets(w, inst, ind)

    if plan.system.algorithm == GAUSS_SEIDEL:
        for inst in order:    # each instance: inputs from the latest outputs, step, outputs
            _at_step_start(w, inst, indent, sets(inst), step(inst))
            if inst.gets:
                _at_step_end(w, inst, indent, gets(inst))
    elif plan.system.algorithm == JACOBI:
        for inst in order:    # every set, then every step, then every get
            if inst.sets:
                _at_step_start(w, inst, indent, sets(inst))
        for inst in order:
            _at_step_start(w, inst, indent, step(inst))
        for inst in order:
            if inst.gets:
                _at_step_end(w, inst, indent, gets(inst))
    else:  # pragma: no cover - the schema admits no other
        raise ValueError(plan.system.algorithm)


def macro_step(plan: Plan, t: float, h: float) -> None:
    """One macro step t -> t + h of every instance outside the generated loop, in the
    algorithm's order (the substeps of a retried step, recovery.py): stimuli sampled at t,
    inputs gathered from the output bus. Systems with step multiples are not retried, so
    every instance steps. FmuFailure when a call fails."""
    plan.stimuli.set_at(t)
    order = [plan.instances[p.index] for p in plan.order]
    if plan.system.algorithm == GAUSS_SEIDEL:
        for inst in order:
            inst.set_inputs(plan.buses, t)
            inst.do_step(t, h)
            inst.get_outputs(t + h)
    else:
        for inst in order:
            inst.set_inputs(plan.buses, t)
        for inst in order:
            inst.do_step(t, h)
        for inst in order:
            inst.get_outputs(t + h)
