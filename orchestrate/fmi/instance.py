"""The version-free instance interface the master drives: what every version module's
instance offers (set values by type, step, save and restore the FMU state, terminate,
status and log), and what it hands to the step loop (``RawCalls``: the C functions with
their C names; ``Version``: the C types of those functions for the compiled loop).

Nothing here knows an FMI version; orchestrate.fmi.v2 and v3 implement ``Instance`` (and
``PointInstance``, an instance held at operating points for trim and linearize) on fmpy.
"""

from __future__ import annotations

import ctypes
import itertools
import logging
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from orchestrate.fmi.description import FmuModel, Variable
from orchestrate.fmi.names import FmuFailure, SlaveState, Status, as_status

FMU_LOG = logging.getLogger("orchestrate.fmu")

RawFunction = Callable[..., int]
C_TRUE = ctypes.c_int(1)
"""The C true of an FMI call argument (noSetFMUStatePriorToCurrentPoint)."""


@dataclass(frozen=True)
class Version:
    """What a version module tells the master's writers about its C functions.

    c_types: C name of a step-loop function -> the name of its C function-pointer type;
    c_typedefs: that name -> its typedef (plain C types, no FMI header needed)."""

    name: str                              # "2.0"
    c_types: dict[str, str]
    c_typedefs: dict[str, str]
    values_counted: bool = False           # get and set also take the number of values
    scratch_types: dict[str, type] = field(default_factory=dict)
    """Call group (a type, or an FMI 3.0 fmi_type) -> the ctypes element type its values
    have in C when that is not the bus's (double, int): they go through an array of it."""


class RawCall(NamedTuple):
    """One C function of the step loop, without fmpy's per-call argument conversion: every
    argument must be a prepared ctypes object (c_void_p, c_size_t, c_double, arrays)."""

    name: str                              # its C name, for messages and the C loop
    function: RawFunction


@dataclass(frozen=True)
class EventCalls:
    """Event Mode of a co-simulation instance (FMI 3.0 with ``eventModeUsed``): the calls
    the step loop makes after a step that needs event handling (``needed``, set by the step)
    or that reached the next time event (``next_defined`` and ``next_time``, set by the
    update): enter Event Mode, update the discrete states until ``again`` is false (their
    output arguments: ``update_pointers``), back to Step Mode. ``terminate`` is set by an
    update that ends the run."""

    enter: RawCall
    update: RawCall
    leave: RawCall
    update_pointers: tuple[ctypes.c_void_p, ...]
    needed: ctypes.c_bool
    again: ctypes.c_bool
    terminate: ctypes.c_bool
    next_defined: ctypes.c_bool
    next_time: ctypes.c_double
    reached: ctypes.c_double            # where the step ended (its lastSuccessfulTime)
    changed: tuple[ctypes.c_bool, ...] = ()   # the update's other outputs: kept alive with
                                              # the pointers to them the FMU writes through


@dataclass(frozen=True)
class ClockTick:
    """One time-based periodic clock as the step loop activates it: it ticks at
    start + shift_s + n * interval_s (n = 0, 1, ...; a tunable clock from its last tick on
    with the interval the FMU reports, orchestrate.run.loop.clockloop); when those are
    communication points t_K = start + K * step, K = shift + n * period (shift and period
    in steps, the generated step loops'). In Event Mode at a tick: ``call`` (set the clock
    active for an input clock, before the updates; get it for an output clock, after them)
    with its prepared arguments ``vrs``, ``n``, ``values``."""

    name: str
    is_input: bool
    call: RawCall
    vrs: ctypes.Array[ctypes.c_uint]
    n: ctypes.c_size_t
    values: ctypes.Array[ctypes.c_bool]
    shift: int
    period: int
    interval_s: float = 0.0
    shift_s: float = 0.0
    tunable: bool = False
    after: ctypes.Array[ctypes.c_bool] | None = None
    """A triggered output clock's second reading, after the updates (``values``: the
    first, before them); it ticked when either is true."""

    @property
    def ticked(self) -> bool:
        """Did the triggered output clock tick (either reading true)?"""
        return bool(self.values[0] or (self.after is not None and self.after[0]))

    @property
    def at_start(self) -> bool:
        """Does the clock tick at the start time (when the initialisation ends)?"""
        return self.shift_s <= 1e-9 * self.interval_s

    def ticks(self, k: int) -> bool:
        """Does the clock tick at t_k?"""
        return k >= self.shift and (k - self.shift) % self.period == 0


@dataclass(frozen=True)
class RawCalls:
    """The instance's step-loop functions: get and set per type, and the step."""

    get: dict[str, RawCall]
    set: dict[str, RawCall]
    do_step: RawCall


_LEVELS: dict[int, int] = {Status.OK: logging.INFO, Status.WARNING: logging.WARNING,
                          Status.DISCARD: logging.WARNING, Status.ERROR: logging.ERROR,
                          Status.FATAL: logging.CRITICAL, Status.PENDING: logging.INFO}


class InstanceLog:
    """Receives one instance's log messages; remembers the last problem it reported."""

    def __init__(self, instance: str):
        self.instance = instance
        self.last_problem: str | None = None
        self.discards_expected = False   # a discarded step is retried: its message is info

    def message(self, status: int, category: str, text: str) -> None:
        level = _LEVELS.get(status, logging.ERROR)
        if status == Status.DISCARD and self.discards_expected:
            level = logging.INFO
        if status > Status.OK:
            self.last_problem = text
        FMU_LOG.log(level, "[%s] %s: %s", self.instance, category, text)


LOG_TARGETS: dict[int, InstanceLog] = {}
"""Component environment -> the log of the instance it was given to (the version modules'
logger callbacks look the instance up here)."""
_ENV_IDS = itertools.count(1)


def new_environment(log: InstanceLog) -> int:
    env = next(_ENV_IDS)
    LOG_TARGETS[env] = log
    return env


class Instance(ABC):
    """One FMU instance as the master drives it. A version module implements the calls;
    the status handling (failures, Warnings counted per function) is the same for all."""

    version: Version
    component: ctypes.c_void_p             # the instance pointer the raw calls take
    raw: RawCalls
    termination_said: str                  # a requested termination, in the FMI's words
    step_pointers: tuple[ctypes.c_void_p, ...] = ()   # the step's output arguments (3.0)
    terminate_flag: ctypes.c_bool | None = None       # set by a step that ends the run
    events: EventCalls | None = None                  # Event Mode after steps (3.0)
    ticks: tuple[ClockTick, ...] = ()                 # clocks activated in Event Mode
    on_tick: Callable[[Sequence[ClockTick], float], None] | None = None
    """Sets the clocked inputs of the ticking input clocks (in Event Mode, after they were
    set active, before the updates); the plan installs it (InstancePlan.set_clocked)."""
    triggered: tuple[ClockTick, ...] = ()             # triggered output clocks (read)
    on_output_tick: Callable[[Sequence[ClockTick], float], None] | None = None
    """Gets the clocked outputs of the triggered output clocks that ticked (in Event Mode,
    after the updates); the plan installs it (InstancePlan.get_clocked)."""
    intervals: dict[str, float]
    """Tunable clock -> its interval as the FMU last reported it (fmi3GetIntervalDecimal)."""

    def __init__(self, model: FmuModel, name: str):
        self.model = model
        self.name = name
        self.log = InstanceLog(name)
        self.env = new_environment(self.log)
        self.state = SlaveState.CREATED
        self.warnings: Counter[str] = Counter()   # function -> calls that returned Warning
        self.intervals = {}

    @abstractmethod
    def call_name(self, function: str) -> str:
        """The C name of a call named version-free ("DoStep", "GetFMUstate", "Reset")."""

    def schedule_clocks(self, step: float) -> None:
        """The ticks of the FMU's clocks on the grid of communication steps of `step`
        (``ticks``); orchestrate.run.checks has made sure that they lie on it."""
        if self.model.clocks:   # pragma: no cover - only versions with clocks have any
            raise NotImplementedError("this FMI version has no clocks")

    def clock_step(self, t: float, h: float, ticking: Sequence[ClockTick]) -> dict[str, float]:
        """The step t -> t + h of the clock loop: Event Mode after it when the step needs
        it, it reached the next time event, or clocks tick at t + h (`ticking`: input clocks
        set active, the on_tick sets, updates, output clocks got); the tunable clocks whose
        interval the FMU reports changed then -> their new interval. FmuFailure when a call
        fails (a termination as the step's Discard). Here: the step of a version without
        clocks (FMI 2.0 in a system the clock loop runs)."""
        if ticking:   # pragma: no cover - only versions with clocks have any
            raise NotImplementedError("this FMI version has no clocks")
        self.step(t, h)
        return {}

    def failure(self, function: str, status: int, time: float) -> FmuFailure:
        """The failure of a call that returned status (Discard, Error or Fatal); the
        instance's state follows it."""
        self.state = SlaveState.after(status) or self.state
        return FmuFailure(self.name, function, as_status(status), time, self.log.last_problem)

    def check(self, function: str, status: int, time: float) -> None:
        """The status of a raw call: FmuFailure on Discard, Error, Fatal (or Pending); a
        Warning is counted."""
        if status > Status.WARNING:
            raise self.failure(function, status, time)
        if status == Status.WARNING:
            self.warnings[function] += 1

    def is_step(self, function: str) -> bool:
        """Is function (a failed call's name) the step?"""
        return function == self.raw.do_step.name

    # -- the calls -------------------------------------------------------------------------
    @abstractmethod
    def setup(self, tolerance: float | None, start: float, stop: float) -> None:
        """The experiment (tolerance, start and stop time), before initialisation."""

    @abstractmethod
    def set_values(self, values: Sequence[tuple[Variable, object]], time: float) -> None:
        """Parameters and start values: one call per type."""

    @abstractmethod
    def enter_initialization(self, time: float) -> None: ...

    @abstractmethod
    def exit_initialization(self, time: float) -> None: ...

    @abstractmethod
    def step(self, t: float, h: float) -> None:
        """One step t -> t + h outside the step loop (a retried step)."""

    @abstractmethod
    def terminated(self) -> bool:
        """Did the FMU end the simulation in the step it did not complete?"""

    @abstractmethod
    def last_successful_time(self) -> float | None:
        """Where the FMU's last (incomplete) step got to; None when it cannot say."""

    @abstractmethod
    def get_state(self, handle: ctypes.c_void_p | None = None) -> ctypes.c_void_p:
        """Save the FMU state, into handle when given."""

    @abstractmethod
    def set_state(self, state: ctypes.c_void_p, time: float) -> None: ...

    @abstractmethod
    def free_state(self, state: ctypes.c_void_p) -> None: ...

    @abstractmethod
    def terminate(self, time: float) -> None: ...

    @abstractmethod
    def reset(self) -> None:
        """Back to the instantiated state, e.g. between runs of a sweep."""

    @abstractmethod
    def free(self) -> None: ...


class PointLog:
    """The log of an instance held at points: its messages go to orchestrate.fmu at debug
    level (trim and linearize probe points freely); the last problem goes into error
    messages."""

    def __init__(self, instance: str) -> None:
        self.instance = instance
        self.last_problem: str | None = None

    def message(self, status: int, category: str, text: str) -> None:
        if status > 0 and text:
            self.last_problem = text
        FMU_LOG.debug("[%s] %s: %s", self.instance, category, text)


class PointInstance(ABC):
    """An instance held at operating points (trim, linearize): Model Exchange, or
    Co-Simulation re-initialised at every point. A call that fails raises (fmpy's
    exception); ``log.last_problem`` is what the FMU said last."""

    model_exchange: bool
    log: PointLog

    @abstractmethod
    def call_name(self, function: str) -> str: ...

    @abstractmethod
    def reset(self) -> None: ...

    @abstractmethod
    def setup(self, start: float) -> None: ...

    @abstractmethod
    def set_value(self, var: Variable, value: object) -> None:
        """One parameter or start value (the caller names it in its message)."""

    @abstractmethod
    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None: ...

    @abstractmethod
    def get_real(self, vrs: Sequence[int]) -> list[float]: ...

    @abstractmethod
    def enter_initialization(self) -> None: ...

    @abstractmethod
    def exit_initialization(self) -> None: ...

    @abstractmethod
    def new_discrete_states(self) -> bool:
        """Model Exchange, in event mode: update the discrete states; is another iteration
        needed?"""

    @abstractmethod
    def enter_continuous_time_mode(self) -> None: ...

    @abstractmethod
    def set_time(self, time: float) -> None: ...

    @abstractmethod
    def set_states(self, x: Sequence[float]) -> None: ...

    @abstractmethod
    def derivatives(self, n: int) -> list[float]: ...

    @abstractmethod
    def directional_derivative(self, unknowns: Sequence[int], known: int) -> list[float]:
        """The column of the unknowns' partial derivatives with respect to known."""

    @abstractmethod
    def free(self) -> None: ...

    def native(self) -> tuple[int, dict[str, int]]:
        """For compiled callers that evaluate a Model Exchange instance at many points
        (orchestrate.estimate's kernel): the instance's C handle and the addresses of its C
        functions by role (``set_time``, ``set_real``, ``set_states``, ``get_derivatives``,
        ``get_directional_derivative``, ``get_real``), with the signatures of FMI 2.0's
        functions of those roles. NotImplementedError where the version offers none."""
        raise NotImplementedError("no compiled access to instances of this FMI version")
