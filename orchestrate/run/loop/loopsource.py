"""The writer of the generated step loop: the text and the objects it binds.

Each concern emits its own part of a macro step through the writer's methods: the algorithm
its sets, steps and gets (algorithms.py), the stimuli their staging (staging.py), the
recorder its writes (recorder.py); loop.py puts the parts in order inside the frame. The
methods are named for what they do (copy a value, make a checked FMI call, run a part only
when a condition holds), so that the emitters depend on the writer's vocabulary rather than
on Python: a writer of C source can sit beside this one and offer the same methods.

Names in the generated code: ``k`` the macro-step index, ``j`` its position in the chunk,
``OUT_<kind>`` / ``IN_<kind>`` ctypes views of the output and input bus ('real', 'int',
'wide'),
``S<n>`` the list of stimulus n's values in the chunk, ``t_c`` the c_double time of the
step's start, ``s`` the status of the last FMI call, ``WARNINGS`` per instance index the
Counter of its calls that returned Warning.

Also what the two step loops (loop.py, cloop.py) share when they run: their exceptions, what
they need of the recovery, and the chunked run itself (``run_chunks``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from orchestrate.fmi.names import FAILED_ABOVE


class StepFailed(Exception):
    """Raised by the loop: instance `index` returned `status` from `function` in macro
    step k (Discard, Error or Fatal); time: when the call was made, if not at t_k (the clock
    loop's split steps)."""

    def __init__(self, index: int, function: str, status: int, k: int,
                 time: float | None = None):
        super().__init__(function)
        self.index = index
        self.function = function
        self.status = status
        self.k = k
        self.time = time


class Interrupted(Exception):
    """Ctrl-C during the loop: macro steps before k are complete; `begun` tells whether
    step k itself was begun."""

    def __init__(self, k: int, begun: bool = True):
        super().__init__(k)
        self.k = k
        self.begun = begun


class Replay(Protocol):
    """A step loop that can run macro steps again after a rollback (loop.Loop and
    cloop.CompiledLoop)."""

    def replay(self, k0: int, k1: int) -> None: ...


class Recovery(Protocol):
    """What the step loops' run needs of the rollback of discarded steps (recovery.py)."""

    def checkpoint(self, k: int) -> None: ...

    def retry(self, loop: Replay, failed: StepFailed) -> bool: ...


def run_chunks(loop: Replay, n_steps: int, size: Callable[[], int],
               steps: Callable[[int, int], None], done: Callable[[int], object],
               recovery: Recovery | None, reached: Callable[[int], int] = lambda k: k
               ) -> None:
    """The run of both step loops (loop.Loop.run, cloop.CompiledLoop.run): every macro step,
    steps(k0, k1) per chunk of size() steps, done(n) after each chunk of n steps. With a
    recovery, each chunk starts at a checkpoint, and a failed step is handed to it: when it
    retries the step successfully, the next chunk starts after it. Ctrl-C between chunks:
    Interrupted(reached(k), begun=False), k the first step of the chunk not run."""
    k = 0
    try:
        while k < n_steps:
            k1 = min(n_steps, k + size())
            if recovery is not None:
                recovery.checkpoint(k)
            try:
                steps(k, k1)
            except StepFailed as exc:
                if recovery is None or not recovery.retry(loop, exc):
                    raise
                k1 = exc.k + 1
            done(k1 - k)
            k = k1
    except KeyboardInterrupt:
        raise Interrupted(reached(k), begun=False) from None


class LoopWriter:
    """Collects lines of Python source and the objects they refer to (by bound name)."""

    def __init__(self, env: dict[str, Any] | None = None) -> None:
        self.lines: list[str] = []
        self.env: dict[str, Any] = {} if env is None else env

    def part(self) -> LoopWriter:
        """A writer for a part emitted out of order: its own lines, the same bindings."""
        return LoopWriter(self.env)

    def extend(self, part: LoopWriter) -> None:
        self.lines.extend(part.lines)

    def bind(self, name: str, value: object) -> str:
        """Make value available to the loop as `name`."""
        assert name not in self.env or self.env[name] is value, name
        self.env[name] = value
        return name

    def add(self, indent: int, text: str) -> None:
        self.lines.append("    " * indent + text)

    # ---- the vocabulary of the emitters -------------------------------------------------

    time = "t_c"          # the start of the macro step, as the step's argument
    true = "true"         # the C true, as an FMI call argument
    one_by_one = False    # True: sets always copy their values one by one (no gathers)

    @staticmethod
    def output(kind: str, slot: int) -> str:
        return f"OUT_{kind}[{slot}]"

    @staticmethod
    def input(kind: str, slot: int) -> str:
        return f"IN_{kind}[{slot}]"

    @staticmethod
    def stimulus(column: int) -> str:
        return f"S{column}[j]"

    def copy(self, indent: int, target: str, source: str) -> None:
        self.add(indent, f"{target} = {source}")

    def call(self, indent: int, function: str, args: list[str]) -> None:
        self.add(indent, f"{function}({', '.join(args)})")

    def checked_call(self, indent: int, index: int, name: str, function: str,
                     args: list[str]) -> None:
        """An FMI call of instance `index`; a status worse than Warning stops the loop, a
        Warning is counted in WARNINGS[index] (the instance's Counter: function -> count)."""
        self.add(indent, f"s = {function}({', '.join(args)})")
        self.add(indent, "if s:")
        self.add(indent + 1, f"if s > {int(FAILED_ABOVE)}:")
        self.add(indent + 2, f"raise StepFailed({index}, {name!r}, s, k)")
        self.add(indent + 1, f"WARNINGS[{index}][{name!r}] += 1")

    def stop_if(self, indent: int, index: int, name: str, flag_name: str, flag: object,
                status: int) -> None:
        """Stop the loop as a call of instance `index` that returned `status` when the
        C bool `flag` (a ctypes.c_bool the FMU set through a step argument) is true."""
        flag_name = self.bind(flag_name, flag)
        self.add(indent, f"if {flag_name}.value:")
        self.add(indent + 1, f"raise StepFailed({index}, {name!r}, {status}, k)")

    def value(self, name: str, obj: object) -> str:
        """The value of a ctypes scalar (c_bool, c_double) the FMU writes through a pointer
        argument, as an expression."""
        return f"{self.bind(name, obj)}.value"

    def repeat(self, indent: int) -> int:
        """What follows at indent + 1 runs again and again, until ``until_not`` stops it."""
        self.add(indent, "while True:")
        return indent + 1

    def until_not(self, indent: int, condition: str) -> None:
        """Inside ``repeat``: leave the repetition when condition is false."""
        self.add(indent, f"if not ({condition}):")
        self.add(indent + 1, "break")

    @staticmethod
    def all_of(*conditions: str) -> str:
        return " and ".join(f"({c})" for c in conditions)

    @staticmethod
    def absolute(x: str) -> str:
        return f"abs({x})"

    def when(self, indent: int, condition: str) -> int:
        """What follows at indent + 1 runs only when condition holds."""
        self.add(indent, f"if {condition}:")
        return indent + 1

    @staticmethod
    def any_of(*conditions: str) -> str:
        return " or ".join(conditions)

    @staticmethod
    def quotient(a: str, b: int) -> str:
        """a // b for a >= 0."""
        return f"({a}) // {b}"

    @staticmethod
    def step_size(h: str, k_last_full: int) -> str:
        """The step of an instance with a step multiple: h, or for a step that would pass
        the stop time the rest up to it, (n_steps - k) * h."""
        return f"({h} if k <= {k_last_full} else c_double((n_steps - k) * h))"

    def copy_row(self, indent: int, rows: str, row: str, bus: str) -> None:
        """Row `row` of the bound 2-D array `rows` becomes a copy of the bound array `bus`."""
        self.add(indent, f"{rows}[{row}] = {bus}")
