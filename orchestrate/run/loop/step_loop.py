"""The step loop of a plan in Python, and the choice between it and the loop in C
(``step_loop``: cloop.py by default, this one with ``--loop python`` or when no C compiler
is found; both make the same calls and give the same results to the bit).

The Python loop: source in which every instance, every FMI call and every value copied
between FMUs is spelt out, with all arguments (component, value-reference array, count,
pointer into the value bus) bound to local names.

Each concern emits its part of the macro step through the writer (loopsource.py): the
stimuli their staging (staging.py), the algorithm its sets, steps and gets (algorithms.py),
the recorder its writes (recorder.py). Per macro step and instance this makes one set
and one get per type and the step, nothing else but single-value copies between
ctypes views of the buses and, at output points, one numpy copy of the buses into the
recorder. ``Loop.source`` shows what runs; ``Loop.run`` runs every macro step, a chunk of
CHUNK steps per call, with the stimuli evaluated per chunk.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable, Sequence
from types import CodeType
from typing import Any

from orchestrate.fmi.instance import C_TRUE
from orchestrate.run.algorithms import emit_macro_step
from orchestrate.run.loop.buses import KINDS
from orchestrate.run.loop.ccompile import CompileError
from orchestrate.run.loop.clockloop import ClockLoop
from orchestrate.run.loop.cloop import CompiledLoop
from orchestrate.run.loop.loopsource import (
    Interrupted,
    LoopWriter,
    Recovery,
    StepFailed,
    run_chunks,
)
from orchestrate.run.plan import Plan
from orchestrate.run.recorder import POST, PRE

CHUNK = 1000          # macro steps per call of the step loop (stimuli are evaluated per chunk)

Steps = Callable[[int, int, Sequence[Sequence[float] | Sequence[int]]], None]


class Loop:
    """``steps(k0, k1, stimulus_columns)`` runs macro steps k0 <= k < k1
    (stimulus_columns[n][k - k0]: stimulus n at t_k); ``run`` runs them all."""

    kind = "python"

    def __init__(self, plan: Plan, steps: Steps, source: str):
        self.plan = plan
        self.steps = steps
        self.source = source

    def run(self, done: Callable[[int], object] = lambda n: None, chunk: int = CHUNK,
            recovery: Recovery | None = None) -> None:
        """Every macro step of the run; done(n) after each chunk of n steps (chunk: steps
        per call; 1 for real-time pacing, which waits in done). Raises StepFailed, or
        Interrupted on Ctrl-C (also between chunks, with begun False). With a recovery,
        each chunk starts at a checkpoint, and a failed step is handed to it: when it
        retries the step successfully, the next chunk starts after it."""
        run_chunks(self, self.plan.system.n_steps, lambda: chunk, self.replay, done, recovery)

    def replay(self, k0: int, k1: int) -> None:
        """Macro steps k0 <= k < k1 again, after a rollback (recovery.py)."""
        self.steps(k0, k1, self.plan.stimuli.columns(k0, k1))


def compile_loop(plan: Plan) -> Loop:
    """Generate, compile and return the step loop of the plan."""
    system = plan.system
    w = LoopWriter()
    for kind in KINDS:
        w.bind(f"OUT_{kind}", plan.c_buses[(PRE, kind)])
        w.bind(f"IN_{kind}", plan.c_buses[(POST, kind)])
    body = w.part()
    emit_macro_step(body, plan, 3)                 # first: it decides what is staged
    n_stim = plan.stimuli.count
    w.add(0, "def steps(k0, k1, stimuli):")
    if n_stim:
        w.add(1, f"{', '.join(f'S{n}' for n in range(n_stim))}{',' if n_stim == 1 else ''}"
                 " = stimuli")
    w.add(1, "k = k0")
    w.add(1, "try:")
    w.add(2, "for k in range(k0, k1):")
    w.add(3, "t_c.value = start + k * h")
    if n_stim:
        w.add(3, "j = k - k0")
    plan.stimuli.emit_staging(w, 3)
    w.extend(body)
    plan.recorder.emit_writes(w, 3)
    w.add(1, "except KeyboardInterrupt:")
    w.add(2, "raise Interrupted(k) from None")
    w.env.update(t_c=plan.t, start=system.start, h=system.step, n_steps=system.n_steps,
                 true=C_TRUE, c_double=ctypes.c_double, StepFailed=StepFailed,
                 Interrupted=Interrupted,
                 WARNINGS=[inst.slave.warnings for inst in plan.instances])
    names = sorted(w.env)
    source = ("def make(" + ", ".join(names) + "):\n"
              + "\n".join("    " + line for line in w.lines) + "\n    return steps\n")
    namespace: dict[str, Any] = {}
    exec(_compiled(source, system.name), namespace)
    return Loop(plan, namespace["make"](**w.env), source)


@functools.lru_cache(maxsize=32)
def _compiled(source: str, name: str) -> CodeType:
    """Compiled once per distinct source (repeated runs of a system, e.g. a sweep's)."""
    return compile(source, f"<orchestrate step loop of {name}>", "exec")


LOOPS = ("c", "python")


def step_loop(plan: Plan, choice: str = "c"
              ) -> tuple[Loop | CompiledLoop | ClockLoop, str | None]:
    """The plan's step loop: compiled C ("c", cloop.py) or Python ("python"); when the C
    loop cannot be built (no C compiler, or it fails), the Python loop and why; for a
    system with clocks the generated loops cannot follow (System.clock_loop), the clock
    loop (clockloop.py, in Python, whichever was chosen; with "c", and why)."""
    if choice not in LOOPS:
        raise ValueError(f"unknown step loop {choice!r}: {' or '.join(LOOPS)}")
    why = plan.system.clock_loop
    if why is not None:   # clocks the generated loops cannot follow (clockloop.py)
        return ClockLoop(plan), (f"{why}: the step loop ran in Python (the clock loop)"
                                 if choice == "c" else None)
    if choice == "c":
        try:
            return CompiledLoop(plan), None
        except CompileError as exc:
            return compile_loop(plan), f"{exc}: the step loop ran in Python"
    return compile_loop(plan), None
