"""The loop stage of one run: every FMI call of the run, in order, on a prepared plan.

``LoopRun(plan, choice)`` chooses the step loop (compiled C or Python, step_loop.py) and the
recovery of discarded steps (recovery.py); ``run`` then makes the run's calls: the
initialisation (set up the experiment, parameters and start values, initialisation mode, one
pass in Gauss-Seidel order setting inputs and getting outputs, exit, outputs again), the
first row, every macro step chunk by chunk (with checkpoints and retries when the system
allows them), the last row's inputs and the last row. A call that fails in the loop ends
the run here: ``termination`` or ``failure`` says how (recovery.failed_step), ``k`` and
``begun`` where. Ctrl-C, a real-time over-run and a failed initialisation call propagate.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from orchestrate.fmi.names import FmuFailure
from orchestrate.run.loop.loopsource import StepFailed
from orchestrate.run.loop.step_loop import step_loop
from orchestrate.run.plan import Plan
from orchestrate.run.recovery import Recovery, Termination, failed_step


def initialize(plan: Plan) -> None:
    """The initialisation of every instance: set up the experiment, set parameters and
    start values, initialisation mode, one pass in Gauss-Seidel order setting inputs
    (connections and stimuli at the start time) and getting outputs, exit, outputs again."""
    system = plan.system
    t0 = system.start
    for inst in plan.instances:
        inst.slave.setup(system.tolerance, t0, system.stop)
        inst.slave.set_values(plan.values[inst.name], t0)
    for inst in plan.instances:
        inst.slave.enter_initialization(t0)
    plan.stimuli.set_at(t0)
    for inst in plan.order:
        inst.set_inputs(plan.buses, t0)
        inst.get_outputs(t0)
    for inst in plan.instances:
        inst.slave.exit_initialization(t0)
    for inst in plan.order:
        inst.get_outputs(t0)


class LoopRun:
    """The step loop of a plan and its recovery; ``run`` runs them (see the module doc)."""

    def __init__(self, plan: Plan, choice: str = "c"):
        self.plan = plan
        self.stepper, self.note = step_loop(plan, choice)
        self.recovery = Recovery(plan)
        for inst in plan.instances:
            inst.slave.log.discards_expected = self.recovery.active
        self.k, self.begun = 0, False      # where the run stopped: before step k, or in it
        self.termination: Termination | None = None
        self.failure: FmuFailure | None = None
        self.marks: list[float] = []       # start, initialised, loop over

    @property
    def kind(self) -> str:
        return self.stepper.kind

    @property
    def init_seconds(self) -> float:
        return self.marks[1] - self.marks[0] if len(self.marks) > 1 else 0.0

    @property
    def loop_seconds(self) -> float:
        return self.marks[2] - self.marks[1] if len(self.marks) > 2 else 0.0

    def run(self, done: Callable[[int], object], chunk: int | None = None,
            started: Callable[[], object] | None = None) -> None:
        """Every call of the run; done(n) after each chunk of n macro steps (chunk: steps
        per chunk, e.g. 1 for real-time pacing; default: the loop's own); started() after
        the first row, before the first step."""
        plan, system = self.plan, self.plan.system
        retry = self.recovery if self.recovery.active else None
        self.marks = [time.perf_counter()]
        try:
            initialize(plan)
            plan.recorder.start(system.start)
            self.marks.append(time.perf_counter())
            if started is not None:
                started()
            if chunk is None:
                self.stepper.run(done, recovery=retry)
            else:
                self.stepper.run(done, chunk=chunk, recovery=retry)
            self.marks.append(time.perf_counter())
            self.k = system.n_steps
            plan.inputs_at_stop()
            plan.recorder.complete()
        except StepFailed as exc:
            self.k, self.begun = exc.k, True
            outcome = failed_step(plan, exc, self.recovery)
            if isinstance(outcome, Termination):
                self.termination = outcome
            else:
                self.failure = outcome
        finally:
            if len(self.marks) == 2:   # stopped in the loop
                self.marks.append(time.perf_counter())
            self.recovery.close()
