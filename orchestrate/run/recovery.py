"""What a run does when an FMU does not complete a macro step: it ended the simulation
(requested termination), or it refused the step (Discard) and the whole system is rolled
back and the step retried in halves.

* **Requested termination**: the step returns Discard and the instance says it ended the
  simulation (``Instance.terminated``; FMI 2.0, 4.2.3: the Boolean status Terminated). The
  run ends as a success (``Termination``). When the instance's last successful time is the
  step's end (it completed the step, then ended the simulation, as the Reference-FMUs'
  Stair does), the result gets a last row there with the outputs every instance then
  reports (``last_row``; an instance later in the order that had not stepped yet reports
  its outputs at the step's start), as fmpy's simulate_fmu and the Reference-FMUs' own
  reference results record it; otherwise (a step not made, or made in part) the result
  ends at the step's start.
* **Discard without termination**: when every instance can get and set its FMU state and
  can vary its communication step, and no instance has a step multiple, every chunk of the
  step loop starts at a checkpoint (the FMU state of every instance and a copy of the
  value buses). A discarded macro step k rolls the system back to the checkpoint, replays the
  steps before k (the FMUs are deterministic; their log messages are not repeated), then
  runs macro step k as 2, 4, ... 2**MAX_DEPTH substeps of the algorithm (data exchanged and
  stimuli sampled at every substep), from t_k each time, until one succeeds; the grid
  continues at t_k+1. Row k of the result holds the inputs of the first substep. Otherwise
  the run stops as for any failed call, and the failure says why no retry was made.
"""

from __future__ import annotations

import ctypes
import logging
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from orchestrate.fmi.instance import FMU_LOG
from orchestrate.fmi.names import FmuFailure, Status
from orchestrate.run.algorithms import macro_step
from orchestrate.run.loop.loopsource import Replay, StepFailed
from orchestrate.run.plan import Plan
from orchestrate.run.recorder import POST
from orchestrate.run.system import System

LOG = logging.getLogger("orchestrate")

MAX_DEPTH = 5          # a discarded macro step is tried with 2, 4, 8, 16, 32 substeps


@dataclass(frozen=True)
class Termination:
    """An instance ended the simulation: the run stops at `time` (its last communication
    point), as a success."""

    instance: str
    time: float
    last_successful_time: float | None
    said: str = "its step returned Discard and it ended the simulation"   # in the FMI's words

    def __str__(self) -> str:
        lst = ("" if self.last_successful_time is None
               else f"; its last successful time {self.last_successful_time!r}")
        return (f"{self.instance} ended the simulation at t = {self.time!r} ({self.said}"
                f"{lst})")


def termination(plan: Plan, failed: StepFailed) -> Termination | None:
    """The termination a failed call in the step loop means, if it means one."""
    slave = plan.instances[failed.index].slave
    if failed.status != Status.DISCARD or not slave.is_step(failed.function):
        return None
    if not slave.terminated():
        return None
    return Termination(slave.name, plan.system.time(failed.k), slave.last_successful_time(),
                       slave.termination_said)


def last_row(plan: Plan, ended: Termination, k: int) -> Termination:
    """After the termination in macro step k: when the instance's last successful time is
    t_k+1 (to within rounding), the row at t_k+1 with the outputs every instance reports
    then, and the termination at that time; else the termination as it is."""
    t = plan.system.time(k + 1)
    lst = ended.last_successful_time
    if lst is None or abs(lst - t) > 1e-9 * max(1.0, abs(t)):
        return ended
    try:
        for inst in plan.order:
            if inst.multiple == 1:   # the others hold their outputs to their step's end
                inst.get_outputs(t)
    except FmuFailure as exc:
        LOG.warning("no row at the last successful time %r: %s", lst, exc)
        return ended
    plan.recorder.append(t)
    return replace(ended, time=t)


def failed_step(plan: Plan, failed: StepFailed, recovery: Recovery) -> Termination | FmuFailure:
    """What a call that failed in the step loop (and was not retried) means: the instance
    ended the simulation, or the run failed (the failure's note says why a discarded step
    was not retried)."""
    ended = termination(plan, failed)
    if ended is not None:
        return ended
    failure = plan.failure(failed)
    slave = plan.instances[failed.index].slave
    if failed.status == Status.DISCARD and slave.is_step(failed.function):
        lst = slave.last_successful_time()
        failure.note = ("" if lst is None else f"its last successful time {lst!r}; ") + (
            f"not retried: {recovery.blocker}" if recovery.blocker
            else f"discarded also with {2 ** MAX_DEPTH} substeps")
    return failure


def retry_blocker(system: System) -> str | None:
    """Why a discarded step of the system cannot be retried (None: it can)."""
    for name, inst in system.instances.items():
        cs = inst.model.capabilities
        assert cs is not None
        fmu = inst.model.path.name
        if not cs.can_get_and_set_state:
            return (f"instance {name!r} ({fmu}) cannot get and set its FMU state "
                    f"(canGetAndSetFMUstate=\"false\"), so the system cannot be rolled back")
        if not cs.can_handle_variable_step:
            return (f"instance {name!r} ({fmu}) cannot vary its communication step "
                    f"(canHandleVariableCommunicationStepSize=\"false\")")
        if inst.model.clocks:
            return (f"instance {name!r} ({fmu}) has clocks (a retried step would have to "
                    f"activate them at substeps)")
        if inst.step_multiple != 1:
            return (f"instance {name!r} has step_multiple {inst.step_multiple} (steps are "
                    f"retried in systems without step multiples)")
    return None


class Recovery:
    """Checkpoints of a run and the retry of discarded macro steps (see the module doc)."""

    def __init__(self, plan: Plan):
        self.plan = plan
        self.blocker = retry_blocker(plan.system)
        self.states: dict[int, ctypes.c_void_p] = {}
        self.k0 = 0
        self.whole: dict[str, NDArray[np.generic]] = {}
        self.warnings: list[Counter[str]] = []
        self.retries = 0                   # macro steps retried successfully

    @property
    def active(self) -> bool:
        return self.blocker is None

    def checkpoint(self, k: int) -> None:
        """The system at t_k, before macro step k."""
        if self.blocker is not None:
            return
        for inst in self.plan.instances:
            try:
                self.states[inst.index] = inst.slave.get_state(self.states.get(inst.index))
            except FmuFailure as exc:   # it said it could; the run goes on without retries
                self.blocker = (f"{inst.slave.call_name('GetFMUstate')} of {inst.name!r} "
                                f"failed ({exc})")
                LOG.warning("%s: discarded steps will not be retried", self.blocker)
                return
        self.whole = {kind: bus.copy() for kind, bus in self.plan.recorder.whole.items()}
        self.warnings = [Counter(inst.slave.warnings) for inst in self.plan.instances]
        self.k0 = k

    def _restore(self) -> None:
        t = self.plan.system.time(self.k0)
        for inst in self.plan.instances:
            inst.slave.set_state(self.states[inst.index], t)
        for kind, bus in self.plan.recorder.whole.items():
            bus[:] = self.whole[kind]
        for inst, counts in zip(self.plan.instances, self.warnings, strict=True):
            inst.slave.warnings.clear()
            inst.slave.warnings.update(counts)

    def retry(self, loop: Replay, failed: StepFailed) -> bool:
        """Retry the discarded macro step failed.k in halves; True when it succeeded (the
        system is then at t_k+1 with the step recorded). False when it is no discarded
        step, the system cannot be retried, or every depth was discarded (the system is
        then at t_k)."""
        plan, system = self.plan, self.plan.system
        slave = plan.instances[failed.index].slave
        if (self.blocker is not None or failed.status != Status.DISCARD
                or not slave.is_step(failed.function) or termination(plan, failed)):
            return False
        k = failed.k
        t, h = system.time(k), system.step
        LOG.info("%s: %s from t = %r (h = %r) returned Discard (last successful time "
                 "%r); the system is rolled back to t = %r and the step retried in halves",
                 slave.name, failed.function, t, h, slave.last_successful_time(), t)
        at_failure = {kind: bus.copy() for kind, bus in plan.recorder.whole.items()}
        self._restore()
        if k > self.k0:   # replay the chunk up to the failed step
            FMU_LOG.disabled, quiet = True, FMU_LOG.disabled
            try:
                loop.replay(self.k0, k)
            finally:
                FMU_LOG.disabled = quiet
        self.checkpoint(k)
        if self.blocker is not None:   # the checkpoint failed: no retries from here on
            self._buses(at_failure)
            return False
        for depth in range(1, MAX_DEPTH + 1):
            n = 2 ** depth
            first: dict[str, NDArray[np.generic]] | None = None
            try:
                for j in range(n):
                    macro_step(plan, t + j * (h / n), h / n)
                    if first is None:
                        first = {kind: plan.buses[(POST, kind)].copy()
                                 for kind in plan.recorder.kinds}
            except FmuFailure as exc:
                index = list(system.instances).index(exc.instance)
                again = StepFailed(index, exc.function, exc.status, k)
                if termination(plan, again):     # it ends the run: keep it as it said so
                    self._buses(at_failure)
                    raise again from None
                if (exc.status != Status.DISCARD
                        or not plan.instances[index].slave.is_step(exc.function)):
                    self._restore()
                    self._buses(at_failure)
                    raise again from None
                LOG.info("%s: the step from t = %r was discarded again with %d substeps",
                         exc.instance, t, n)
                self._restore()
                continue
            plan.recorder.record_step(k, first)
            self.retries += 1
            LOG.info("macro step from t = %r completed in %d substeps of %r s", t, n, h / n)
            return True
        self._buses(at_failure)   # the row at t_k shows what was set for the failed step
        return False

    def _buses(self, values: dict[str, NDArray[np.generic]]) -> None:
        for kind, bus in self.plan.recorder.whole.items():
            bus[:] = values[kind]

    def close(self) -> None:
        """Free the saved FMU states."""
        for inst in self.plan.instances:
            state = self.states.pop(inst.index, None)
            if state is not None:
                inst.slave.free_state(state)
