"""The clock loop: the step loop, in plain Python, of a system whose FMI 3.0 clocks the
generated step loops (step_loop.py, cloop.py) cannot follow (``System.clock_loop`` says why,
orchestrate.run.checks.clock_loop_reason): ticks between communication points, tunable
intervals that change during the run, clocked inputs that are set at their clock's ticks.

Per macro step k from t_k to t_k+1 (t_k = start + k * step, from the integer k):

* The step is split at every clock tick t_k < tau < t_k+1 of every instance (ticks within
  TICK_TOL * step of t_k+1 are at t_k+1): each piece [a, b] is a macro step of its own of
  every instance of the system in the algorithm's order (Gauss-Seidel: each instance sets
  its inputs from the latest outputs, steps a -> b, gets its outputs; Jacobi: all sets, all
  steps, all gets), and the instances whose clocks tick at b go through Event Mode after
  their step to b (input clocks set active, their clocked inputs set, the updates, output
  clocks got, the intervals of tunable clocks read; Slave.clock_step).
* Stimuli are sampled at t_k and held over the step, as in the generated loops; a clocked
  input gets its value at its clock's tick: from the latest outputs (connected) or the
  stimulus sampled at the tick time (stimulated).
* Rows stay on the output grid: row k's inputs are those set at t_k (a clocked input: the
  value set at its last tick at or before t_k), row k+1's outputs those got at t_k+1 (a
  clocked output holds the value of its clock's last tick).
* A clock ticks at start + shift + n * interval; a tunable clock whose interval the FMU
  reports changed (fmi3IntervalChanged) at a tick at tau ticks next at tau + the new
  interval (and on from there); reported changed at another event, from its last tick.

Warnings are counted per instance as in the generated loops; a failed call stops the loop
with StepFailed in macro step k, as theirs do, with the time of the call (a piece's start);
a termination requested in a split step ends the run at t_k (the rows up to it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from orchestrate.fmi.instance import ClockTick
from orchestrate.fmi.names import FmuFailure
from orchestrate.run.loop.loopsource import Interrupted, Recovery, StepFailed, run_chunks
from orchestrate.run.plan import InstancePlan, Plan
from orchestrate.run.recorder import POST

CHUNK = 1000          # macro steps per chunk (stimuli are evaluated per chunk)
TICK_TOL = 1e-9       # relative to the step: ticks this close are at the same time


class _Schedule:
    """The ticks of one clock: anchor + n * interval for n = count, count + 1, ..."""

    def __init__(self, clock: ClockTick, anchor: float, interval: float, count: int):
        self.clock = clock
        self.anchor, self.interval, self.count = anchor, interval, count
        self.last: float | None = None

    @property
    def next(self) -> float:
        return self.anchor + self.count * self.interval

    def ticked(self, tau: float) -> None:
        self.last = tau
        self.count += 1

    def changed(self, interval: float, tau: float, ticked: bool) -> None:
        """The FMU reported a new interval at tau (in Event Mode)."""
        base = tau if ticked or self.last is None else self.last
        self.anchor, self.interval, self.count = base, interval, 1
        while self.next <= tau:   # a change at another event: not into the past
            self.count += 1


class ClockLoop:
    """``run`` runs every macro step, as loop.Loop does (see the module doc)."""

    kind = "python"

    def __init__(self, plan: Plan):
        self.plan = plan
        system = plan.system
        self.order = [plan.instances[p.index] for p in plan.order]
        self.tol = TICK_TOL * system.step
        self.schedules: dict[int, list[_Schedule]] = {}
        self.k = 0
        self.source = f"(the clock loop of {system.name}: {system.clock_loop})"

    def _start(self) -> None:
        """The clocks' schedules after the initialisation (a tick at the start time was
        made when it ended; a tunable clock follows the interval the FMU reported then)."""
        start = self.plan.system.start
        self.schedules = {}
        for inst in self.plan.instances:
            slave = inst.slave
            self.schedules[inst.index] = [
                _Schedule(c, start + c.shift_s,
                          slave.intervals.get(c.name, c.interval_s) if c.tunable
                          else c.interval_s, 1 if c.at_start else 0)
                for c in slave.ticks]

    def run(self, done: Callable[[int], object] = lambda n: None, chunk: int = CHUNK,
            recovery: Recovery | None = None) -> None:
        """Every macro step of the run; done(n) after each chunk of n steps. Raises
        StepFailed, or Interrupted on Ctrl-C. (Systems with clocks are not retried.)"""
        run_chunks(self, self.plan.system.n_steps, lambda: chunk, self.replay, done, recovery)

    def replay(self, k0: int, k1: int) -> None:
        """Macro steps k0 <= k < k1."""
        if k0 == 0:
            self._start()
        stimuli = self.plan.stimuli
        blocks = {kind: stimuli.block(kind, k0, k1) for kind in stimuli.views}
        k = k0
        try:
            for k in range(k0, k1):
                self._macro_step(k, {kind: block[k - k0] for kind, block in blocks.items()})
        except KeyboardInterrupt:
            raise Interrupted(k) from None

    def _stage(self, held: dict[str, NDArray[np.generic]]) -> None:
        for kind, view in self.plan.stimuli.views.items():
            view[:] = held[kind]

    def _macro_step(self, k: int, held: dict[str, NDArray[np.generic]]) -> None:
        plan, system = self.plan, self.plan.system
        self.k = k
        self._stage(held)
        t_k = system.start + k * system.step
        t_end = system.start + (k + 1) * system.step
        inputs = {kind: plan.buses[(POST, kind)].copy() for kind in plan.recorder.kinds}
        a, first = t_k, True
        while True:
            ahead = [s.next for ss in self.schedules.values() for s in ss
                     if a + self.tol < s.next < t_end - self.tol]
            b = min(ahead) if ahead else t_end
            self._piece(k, a, b, held, inputs if first else None)
            if b == t_end:
                break
            a, first = b, False
        plan.recorder.record_step(k, inputs)

    def _piece(self, k: int, a: float, b: float, held: dict[str, NDArray[np.generic]],
               inputs: dict[str, NDArray[np.generic]] | None) -> None:
        """Every instance a -> b in the algorithm's order; inputs: row k's input bus, to
        take the inputs set at t_k (the first piece)."""
        if self.plan.system.algorithm == "gauss-seidel":
            for inst in self.order:
                self._sets(inst, a, inputs)
                self._step(k, inst, a, b, held)
                self._gets(k, inst, b)
        else:
            for inst in self.order:
                self._sets(inst, a, inputs)
            for inst in self.order:
                self._step(k, inst, a, b, held)
            for inst in self.order:
                self._gets(k, inst, b)

    def _sets(self, inst: InstancePlan, a: float,
              inputs: dict[str, NDArray[np.generic]] | None) -> None:
        try:
            inst.set_inputs(self.plan.buses, a)
        except FmuFailure as exc:
            raise self._failed(inst, exc, a) from None
        if inputs is not None:
            for call in inst.sets:
                inputs[call.kind][call.lo:call.lo + len(call.target)] = call.target

    def _gets(self, k: int, inst: InstancePlan, b: float) -> None:
        try:
            inst.get_outputs(b)
        except FmuFailure as exc:
            raise self._failed(inst, exc, b) from None

    def _step(self, k: int, inst: InstancePlan, a: float, b: float,
              held: dict[str, NDArray[np.generic]]) -> None:
        schedules = self.schedules.get(inst.index, [])
        ticking = [s for s in schedules if s.next <= b + self.tol]   # (none overdue: a
        # tick too close after a piece's start to end a piece of its own is made at its end)
        clocked = any(s.clock.is_input and inst.clocked.get(s.clock.name) for s in ticking)
        if clocked:        # stimulated clocked inputs: sampled at the tick
            self.plan.stimuli.set_at(b)
        try:
            changed = inst.slave.clock_step(a, b - a, [s.clock for s in ticking])
        except FmuFailure as exc:
            raise self._failed(inst, exc, a) from None
        finally:
            if clocked:
                self._stage(held)
        for s in ticking:
            s.ticked(b)
        for s in schedules:
            if s.clock.name in changed:
                s.changed(changed[s.clock.name], b, s in ticking)

    def _failed(self, inst: InstancePlan, exc: FmuFailure, t: float) -> StepFailed:
        """The loop's failure in macro step k of a call at t (the FMU's message stays in
        its log: Plan.failure takes it from there)."""
        return StepFailed(inst.index, exc.function, int(exc.status), self.k, exc.time)
