"""Running a system: the run itself as one pass (``simulate``: plan -> step loop -> recorder
-> RunData, on instances kept alive for repeated runs). Writing its files is
:mod:`orchestrate.results.files` (``run_system``, ``run_scenario``)."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.fmi.names import FmuFailure
from orchestrate.run.loop.loopsource import Interrupted
from orchestrate.run.loop.sequence import LoopRun
from orchestrate.run.pacing import Overrun, Pacer, PaceStats
from orchestrate.run.plan import build_plan
from orchestrate.run.recorder import DTYPES, Column
from orchestrate.run.recovery import Termination, last_row
from orchestrate.run.system import Instances, System
from orchestrate.scenario.schema import ScalarValue

LOG = logging.getLogger("orchestrate")


@dataclass
class RunData:
    """What one run produced, before anything is written to files."""

    data: NDArray[np.void]              # structured array: "time", then "inst.var" fields
    columns: list[Column]
    failure: FmuFailure | None = None
    interrupted: bool = False
    steps: int = 0                      # communication steps completed
    simulated_time: float = 0.0
    wall_time: float = 0.0
    loop: str = "c"                     # the step loop that ran: "c" or "python"
    loop_note: str | None = None        # why the Python loop ran when "c" was asked for
    init_seconds: float = 0.0           # the FMI initialisation
    loop_seconds: float = 0.0           # the step loop (stimuli sampled per chunk included)
    pacing: PaceStats | None = None     # with real-time pacing
    overrun: Overrun | None = None      # the run stopped on a real-time over-run (policy fail)
    termination: Termination | None = None   # an instance ended the run (a success)
    retries: int = 0                    # discarded macro steps retried successfully
    warnings: dict[str, dict[str, int]] = field(default_factory=dict)  # inst -> fn -> count

    @property
    def ok(self) -> bool:
        return self.failure is None and not self.interrupted and self.overrun is None

    @property
    def timing(self) -> dict[str, float | int | str]:
        """As the JSON result gives it."""
        return {"loop_seconds": self.loop_seconds, "init_seconds": self.init_seconds,
                "steps": self.steps, "loop": self.loop}

    @property
    def status(self) -> str:
        """completed, terminated (by an instance), interrupted or failed."""
        if self.interrupted:
            return "interrupted"
        if not self.ok:
            return "failed"
        return "terminated" if self.termination is not None else "completed"


def empty_data(columns: list[Column]) -> NDArray[np.void]:
    return np.zeros(0, dtype=[(c.name, DTYPES[c.type]) for c in columns])


class _NoProgress:
    """No bar. (Even a disabled tqdm takes a multiprocessing lock, a semaphore that leaks
    when the process is killed: a sweep worker, for instance.)"""

    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


class _Progress:
    """tqdm's bar, made (and tqdm imported) only once the run has taken BAR_DELAY seconds,
    as tqdm's own ``delay`` would show it: a short run never loads tqdm."""

    def __init__(self, system: System):
        self.system = system
        self.done = 0
        self.since = time.perf_counter()
        self.bar: Any = None

    def update(self, n: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
        elif time.perf_counter() - self.since >= BAR_DELAY:
            from tqdm import tqdm

            self.bar = tqdm(total=self.system.n_steps, initial=self.done, unit="step",
                            leave=False, file=sys.stderr, disable=None,
                            desc=self.system.name, dynamic_ncols=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


BAR_DELAY = 1.0      # seconds before the progress bar appears


def _progress(system: System, enabled: bool) -> _Progress | _NoProgress:
    return _Progress(system) if enabled else _NoProgress()


def simulate(system: System, live: Instances,
             overrides: Mapping[str, ScalarValue] | None = None,
             progress: bool = False, pacer: Pacer | None = None, loop: str = "c"
             ) -> RunData:
    """One run of an already validated system on live instances (reset first when the
    instances ran before). overrides: {'inst.var': value} for parameters and start values.
    An FMU failure does not raise: the rows up to the last completed communication point
    are returned with RunData.failure set. pacer: hold every communication point to the
    wall clock (orchestrate.run.pacing); an over-run under its fail policy stops the run like an
    FMU failure (RunData.overrun). loop: the step loop, "c" (compiled; the Python loop when
    no C compiler is found) or "python".

    One pass, each stage entered once: the plan (values, reset, buses, prepared calls,
    stimuli, recorder; plan.py) -> the loop stage (the step loop and its recovery; then
    every FMI call of the run: initialisation, the steps, the last row; loop/sequence.py)
    -> the recorder's rows (recorder.py; after a requested termination that completed its
    step, one more row at the last successful time, recovery.last_row) -> the instances
    terminated (system.py) -> the result."""
    bar = _progress(system, progress)
    plan = build_plan(system, live, overrides)
    stage = LoopRun(plan, loop)
    failure: FmuFailure | None = None
    overrun: Overrun | None = None
    interrupted = False
    k, begun = 0, False   # where the run stopped: before macro step k, or inside it (begun)
    paced = [0]           # macro steps completed, for the pacer
    wall = time.perf_counter()

    def paced_step(n: int) -> None:
        bar.update(n)
        paced[0] += n
        assert pacer is not None
        pacer.wait(system.time(paced[0]))

    try:
        if pacer is None:
            stage.run(bar.update)
        else:
            stage.run(paced_step, chunk=1, started=lambda: pacer.start(system.start))
        k, begun, failure = stage.k, stage.begun, stage.failure
    except FmuFailure as exc:      # in the initialisation
        failure = exc
    except Interrupted as exc:
        k, begun = exc.k, exc.begun
        interrupted = True
    except Overrun as exc:
        k, overrun = paced[0], exc
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    ended, kind, seconds = stage.termination, stage.kind, (stage.init_seconds,
                                                           stage.loop_seconds)
    rec = plan.recorder
    rec.stopped(k, begun)
    if ended is not None:   # the row at its last successful time, from the live instances
        ended = last_row(plan, ended, k)
    for problem in live.terminate(system.time(k)):
        LOG.warning("%s", problem)
    t_end = system.time(k) if ended is None else ended.time
    data = rec.result()
    wall = time.perf_counter() - wall
    if ended is not None:
        LOG.info("%s", ended)
    warnings = {name: dict(sorted(slave.warnings.items()))
                for name, slave in live.slaves.items() if slave.warnings}
    return RunData(data=data, columns=rec.columns, failure=failure,
                   interrupted=interrupted, steps=k, wall_time=wall,
                   simulated_time=t_end - system.start,
                   pacing=None if pacer is None else pacer.stats(), overrun=overrun,
                   termination=ended, retries=stage.recovery.retries, warnings=warnings,
                   loop=kind, loop_note=stage.note,
                   init_seconds=seconds[0], loop_seconds=seconds[1])
