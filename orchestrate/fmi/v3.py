"""FMI 3.0 on fmpy: the ``Instance`` of orchestrate.fmi.instance for FMI 3.0 Co-Simulation
FMUs, the logger callback, and the C names and C types of the step-loop functions.

What the master uses of FMI 3.0 (docs/scenario.md, "FMI 3.0"):

* ``fmi3InstantiateCoSimulation`` with ``eventModeUsed`` when the FMU has event mode (then
  ``Instance.events``: after exit of initialisation, and after a step that needs it or that
  reached ``nextEventTime``, Event Mode, ``fmi3UpdateDiscreteStates`` until no update is
  needed, Step Mode; the step loops emit the same, orchestrate.run.algorithms), with
  ``earlyReturnAllowed = false`` (an FMU that might return early from a step must not) and
  no intermediate update; the instance environment tells the instances apart in the
  logger callback (fmpy's ``FMU3Slave.instantiate`` passes none, so the call is made here).
* The tolerance, start and stop time go to ``fmi3EnterInitializationMode`` (there is no
  setupExperiment in FMI 3.0); after ``fmi3ExitInitializationMode`` the instance is in Step
  Mode (with event mode: after the first update).
* In the step loop, as for FMI 2.0, the C functions of the library fmpy loaded
  (``FMU3Slave.dll``) are called with prepared ctypes arguments: ``fmi3GetFloat64``,
  ``fmi3GetInt32``, ``fmi3GetBoolean``, ``fmi3GetFloat32``, ``fmi3GetInt8`` ... and the sets
  (each also takes the number of values: ``Version.values_counted``; a Boolean, Float32,
  Int8, UInt8, Int16, UInt16, UInt32 or Enumeration goes through an array of its C type next
  to the bus: ``Version.scratch_types``) and ``fmi3DoStep`` with its four output arguments
  (``Instance.step_pointers``). A step that sets ``terminateSimulation`` ends the run as a
  requested termination does (``terminate_flag``).
* Float64, Float32 (as Real), Int32, Int8, UInt8, Int16, UInt16, Enumeration (as Integer),
  UInt32, Int64, UInt64 (on the wide bus: ``fmi3GetInt64`` and ``fmi3GetUInt64`` straight
  into it, a UInt32 through an array of its C type) and Boolean variables, and the elements
  of arrays of them, are recorded, connected and stimulated, and set exactly as parameters
  and start values; String and Binary variables are set as parameters and start values only
  (``fmi3SetString``, ``fmi3SetBinary``). Structural parameters the scenario sets are set
  first, in Configuration Mode (``fmi3EnterConfigurationMode`` ... ``fmi3ExitConfigurationMode``);
  the model's arrays are sized by them (orchestrate.fmi.description.read_model's sizes).
* Time-based periodic clocks (``Instance.ticks``, ``schedule_clocks``): in the Event Mode
  after the step that ends at a tick (and at the end of the initialisation),
  ``fmi3SetClock`` for the input clocks that tick and then the sets of their clocked inputs
  (``Instance.on_tick``) before the updates, ``fmi3GetClock`` for the output clocks after
  them, ``fmi3GetIntervalDecimal`` of the tunable clocks (``fmi3IntervalChanged``: the new
  interval, which the clock loop follows; ``clock_step``). The generated step loops emit the
  same for ticks on the communication points (algorithms._events); the clock loop
  (orchestrate.run.loop.clockloop) calls ``clock_step`` for the rest.
* Triggered output clocks (``Instance.triggered``; the only output clocks FMI 3.0 allows):
  in every Event Mode, ``fmi3GetClock`` of each after the input clocks and their clocked
  inputs are set and before the updates (FMUs built on the framework deactivate every clock
  in ``fmi3UpdateDiscreteStates``), and again after the updates (an FMU may report a tick
  there); a clock ticked when either reading is true. After the updates the clocked
  outputs of those that ticked are got (``Instance.on_output_tick``), and not after
  the steps: they hold their value between ticks.
* ``Point`` (trim, linearize; orchestrate.fmi.v3_point): Model Exchange, or Co-Simulation
  with directional derivatives.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import (
    FMU3Model,
    FMU3Slave,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
)

from orchestrate.fmi.description import Clock, FmuModel, Variable
from orchestrate.fmi.instance import (
    C_TRUE,
    LOG_TARGETS,
    ClockTick,
    EventCalls,
    Instance,
    RawCall,
    RawCalls,
    Version,
)
from orchestrate.fmi.names import BOOLEAN, INTEGER, REAL, STRING, FmuFailure, SlaveState, Status

_C_NAMES = {REAL: "Float64", INTEGER: "Int32", BOOLEAN: "Boolean", "Float32": "Float32",
            "Int8": "Int8", "UInt8": "UInt8", "Int16": "Int16", "UInt16": "UInt16",
            "Enumeration": "Int64", "UInt32": "UInt32", "Int64": "Int64", "UInt64": "UInt64"}
# the C element type of each group whose C values are not the bus's (double, int; Int64 and
# UInt64 are the wide bus's long long, a UInt64 as its 64 bits)
_SCRATCH: dict[str, type] = {BOOLEAN: ctypes.c_bool, "Float32": ctypes.c_float,
                             "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8,
                             "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16,
                             "Enumeration": ctypes.c_int64, "UInt32": ctypes.c_uint32}
_SET_ELEMENT: dict[str, type] = {**_SCRATCH, REAL: ctypes.c_double, INTEGER: ctypes.c_int,
                                 "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64}
"""The C element type of the values of each group that set_values sends."""
_C_ELEMENT = {"Float64": "double", "Int32": "int", "Boolean": "_Bool", "Float32": "float",
              "Int8": "signed char", "UInt8": "unsigned char", "Int16": "short",
              "UInt16": "unsigned short", "Int64": "long long", "UInt32": "unsigned int",
              "UInt64": "unsigned long long"}


def _typedefs() -> tuple[dict[str, str], dict[str, str]]:
    """The C names of the step loop's get and set functions -> their pointer types, and
    those types' typedefs (fmi3FunctionTypes.h, spelt with plain C types)."""
    types: dict[str, str] = {}
    defs: dict[str, str] = {}
    for name, element in _C_ELEMENT.items():
        for verb, const in (("Get", ""), ("Set", "const ")):
            function = f"fmi3{verb}{name}"
            types[function] = f"{function}TYPE"
            defs[f"{function}TYPE"] = (f"typedef int (*{function}TYPE)(void *, const unsigned "
                                       f"int *, size_t, {const}{element} *, size_t);")
    return types, defs


_GET_SET_TYPES, _GET_SET_DEFS = _typedefs()
EVENT_TIME_TOL = 1e-9     # as orchestrate.run.algorithms.EVENT_TIME_TOL
_INTERVAL_NOT_YET_KNOWN, _INTERVAL_UNCHANGED, _INTERVAL_CHANGED = 0, 1, 2   # fmi3IntervalQualifier
MOVED = (REAL, INTEGER, BOOLEAN, "Float32", "Int8", "UInt8", "Int16", "UInt16", "Enumeration",
         "UInt32", "Int64", "UInt64")

VERSION = Version(
    name="3.0",
    c_types={**_GET_SET_TYPES, "fmi3DoStep": "fmi3DoStepTYPE",
             "fmi3EnterEventMode": "fmi3ModeTYPE", "fmi3EnterStepMode": "fmi3ModeTYPE",
             "fmi3UpdateDiscreteStates": "fmi3UpdateDiscreteStatesTYPE",
             "fmi3SetClock": "fmi3SetClockTYPE", "fmi3GetClock": "fmi3GetClockTYPE"},
    c_typedefs={
        **_GET_SET_DEFS,
        "fmi3DoStepTYPE": "typedef int (*fmi3DoStepTYPE)(void *, double, double, _Bool, "
                          "_Bool *, _Bool *, _Bool *, double *);",
        "fmi3ModeTYPE": "typedef int (*fmi3ModeTYPE)(void *);",
        "fmi3SetClockTYPE": "typedef int (*fmi3SetClockTYPE)(void *, const unsigned int *, "
                            "size_t, const _Bool *);",
        "fmi3GetClockTYPE": "typedef int (*fmi3GetClockTYPE)(void *, const unsigned int *, "
                            "size_t, _Bool *);",
        "fmi3UpdateDiscreteStatesTYPE": "typedef int (*fmi3UpdateDiscreteStatesTYPE)(void *, "
                                        "_Bool *, _Bool *, _Bool *, _Bool *, _Bool *, "
                                        "double *);"},
    values_counted=True, scratch_types=_SCRATCH)


_NAMES = {"GetFMUstate": "GetFMUState", "SetFMUstate": "SetFMUState",
          "FreeFMUstate": "FreeFMUState", "GetReal": "GetFloat64", "SetReal": "SetFloat64",
          "GetInteger": "GetInt32", "SetInteger": "SetInt32",
          # the calls of an instance at points (trim, linearize): FMI 3.0 takes the
          # experiment at fmi3EnterInitializationMode
          "SetupExperiment": "EnterInitializationMode",
          "NewDiscreteStates": "UpdateDiscreteStates",
          "GetDerivatives": "GetContinuousStateDerivatives"}


API = "FMI 3.0"
PLATFORM_FOLDER = fmpy.platform_tuple      # binaries/x86_64-linux, x86_64-windows, ...


def required_functions(cosimulation: bool) -> list[str]:
    """The FMI 3.0 functions fmpy binds for an FMU of the kind (fmi/binary.py checks that
    the library exports them; an FMI 3.0 library exports every function of the standard,
    whatever interfaces it declares)."""
    cls = FMU3Slave if cosimulation else FMU3Model
    return sorted(name for name in dir(cls) if name.startswith("fmi3"))


def call_name(function: str) -> str:
    """The C name of a call named version-free: "DoStep" -> "fmi3DoStep"."""
    return "fmi3" + _NAMES.get(function, function)


def _raw(dll: ctypes.CDLL, name: str) -> RawCall:
    function = dll[name]   # a new function object; fmpy's own (with argtypes) stays untouched
    function.restype = ctypes.c_int
    function.argtypes = None  # type: ignore[assignment]  # ctypes: no conversion at all
    return RawCall(name, function)


def _c_value(kind: str, value: object) -> float | int | bool:
    if kind in (REAL, "Float32"):
        return float(value)  # type: ignore[arg-type]
    if kind == BOOLEAN:
        return bool(value)
    return int(value)  # type: ignore[call-overload]


def _pointers(*values: ctypes.c_bool | ctypes.c_double) -> tuple[ctypes.c_void_p, ...]:
    return tuple(ctypes.c_void_p(ctypes.addressof(v)) for v in values)


def log_callback(forward: Callable[[int, str, str], None]) -> fmi3LogMessageCallback:
    """The FMI 3.0 logger callback of one instance: each message decoded and handed to
    forward(status, category, text); an exception never crosses into C."""
    def message(_env: object, status: int, category: bytes | None,
                text: bytes | None) -> None:
        try:
            forward(status, (category or b"").decode("utf-8", "replace"),
                    (text or b"").decode("utf-8", "replace"))
        except Exception:  # pragma: no cover - never let an exception cross into C
            logging.getLogger("orchestrate").exception("while forwarding an FMU log message")
    return fmi3LogMessageCallback(message)


def _load(model: FmuModel, unzip_dir: Path, name: str,
          model_exchange: bool = False) -> FMU3Slave | FMU3Model:
    """The fmpy object of an instance; loads the FMU's binary (the one place a library is
    loaded for FMI 3.0)."""
    if model_exchange:
        assert model.model_exchange is not None
        return FMU3Model(guid=model.guid, unzipDirectory=str(unzip_dir),
                         modelIdentifier=model.model_exchange.model_identifier,
                         instanceName=name)
    identifier = (model.model_identifier if model.co_simulation is None
                  else model.co_simulation.model_identifier)
    return FMU3Slave(guid=model.guid, unzipDirectory=str(unzip_dir),
                     modelIdentifier=identifier, instanceName=name)


class Slave(Instance):
    """One FMI 3.0 co-simulation instance: fmpy's FMU3Slave plus prepared raw calls, the
    step's output arguments and its log."""

    version = VERSION

    @property
    def termination_said(self) -> str:  # type: ignore[override]
        """Which call asked to end the run: fmi3UpdateDiscreteStates (in the Event Mode
        after a step) or fmi3DoStep."""
        if self.events is not None and self.events.terminate.value:
            return "fmi3UpdateDiscreteStates returned terminateSimulation = true"
        return "fmi3DoStep returned terminateSimulation = true"

    def __init__(self, model: FmuModel, name: str, unzip_dir: Path):
        super().__init__(model, name)
        log = self.log

        self._logger = log_callback(log.message)
        self._intermediate = fmi3IntermediateUpdateCallback()
        self.fmu = _load(model, unzip_dir, name)
        resources = str(unzip_dir / "resources") + "/"
        required = (ctypes.c_uint * 0)()
        caps = model.co_simulation
        self.event_mode = caps is not None and caps.has_event_mode
        component = self.fmu.fmi3InstantiateCoSimulation(
            name.encode("utf-8"), model.guid.encode("utf-8"), resources.encode("utf-8"),
            False, True, self.event_mode, False, required, 0, ctypes.c_void_p(self.env),
            self._logger, self._intermediate)
        if not component:
            self.fmu.freeLibrary()
            LOG_TARGETS.pop(self.env, None)
            raise FmuFailure(name, "fmi3InstantiateCoSimulation", Status.ERROR, 0.0,
                             log.last_problem or "fmi3InstantiateCoSimulation returned NULL")
        self.fmu.component = component
        self.state = SlaveState.INSTANTIATED
        self.component = ctypes.c_void_p(component)
        dll: ctypes.CDLL = self.fmu.dll
        self.raw = RawCalls(
            get={t: _raw(dll, f"fmi3Get{_C_NAMES[t]}") for t in MOVED},
            set={t: _raw(dll, f"fmi3Set{_C_NAMES[t]}") for t in MOVED},
            do_step=_raw(dll, "fmi3DoStep"))
        self._event = ctypes.c_bool(False)
        self.terminate_flag = ctypes.c_bool(False)
        self._early = ctypes.c_bool(False)
        self._last = ctypes.c_double(0.0)
        self.step_pointers = _pointers(self._event, self.terminate_flag, self._early, self._last)
        if self.event_mode:
            again, stop, nominals, values, defined = (ctypes.c_bool(False) for _ in range(5))
            next_time = ctypes.c_double(0.0)
            self.events = EventCalls(
                enter=_raw(dll, "fmi3EnterEventMode"),
                update=_raw(dll, "fmi3UpdateDiscreteStates"),
                leave=_raw(dll, "fmi3EnterStepMode"),
                update_pointers=_pointers(again, stop, nominals, values, defined, next_time),
                needed=self._event, again=again, terminate=stop, next_defined=defined,
                next_time=next_time, reached=self._last, changed=(nominals, values))
        self._experiment: tuple[float | None, float, float] = (None, 0.0, 0.0)

    def call_name(self, function: str) -> str:
        return call_name(function)

    def schedule_clocks(self, step: float) -> None:
        """The ticks of the clocks: in seconds, and in communication steps (interval and
        shift rounded to whole steps; the generated step loops use those only for clocks
        whose ticks lie on the communication points, orchestrate.run.checks)."""
        dll: ctypes.CDLL = self.fmu.dll
        ticks: list[ClockTick] = []
        self.triggered = tuple(   # read with fmi3GetClock in every Event Mode
            ClockTick(name=clock.name, is_input=False, call=_raw(dll, "fmi3GetClock"),
                      vrs=(ctypes.c_uint * 1)(clock.vr), n=ctypes.c_size_t(1),
                      values=(ctypes.c_bool * 1)(False), shift=0, period=0,
                      after=(ctypes.c_bool * 1)(False))
            for clock in self.model.clocks if clock.triggered)
        for clock in self.model.clocks:
            if clock.triggered:
                continue
            is_input = clock.causality == "input"
            name = "fmi3SetClock" if is_input else "fmi3GetClock"
            ticks.append(ClockTick(
                name=clock.name, is_input=is_input, call=_raw(dll, name),
                vrs=(ctypes.c_uint * 1)(clock.vr), n=ctypes.c_size_t(1),
                values=(ctypes.c_bool * 1)(True), shift=round(clock.shift / step),
                period=max(1, round(clock.interval / step)), interval_s=clock.interval,
                shift_s=clock.shift, tunable=clock.interval_variability == "tunable"))
        self.ticks = tuple(ticks)

    def call(self, function: str, time: float, action: Callable[[], object]) -> None:
        """Run one fmpy call; FmuFailure on Discard, Error or Fatal; a Warning is counted."""
        try:
            result = action()
        except FMICallException as exc:
            raise self.failure(function, exc.status, time) from None
        if isinstance(result, int) and result == Status.WARNING:
            self.warnings[function] += 1

    def step(self, t: float, h: float) -> None:
        self.clock_step(t, h, ())

    def clock_step(self, t: float, h: float, ticking: Sequence[ClockTick]) -> dict[str, float]:
        self.check("fmi3DoStep", self.raw.do_step.function(
            self.component, ctypes.c_double(t), ctypes.c_double(h), C_TRUE,
            *self.step_pointers), t)
        if self.terminate_flag.value:
            raise self.failure("fmi3DoStep", Status.DISCARD, t)
        ev = self.events
        if ev is not None:   # as the step loop does (orchestrate.run.algorithms._events)
            reached = ev.reached.value
            if ticking or ev.needed.value or (ev.next_defined.value and reached + EVENT_TIME_TOL
                                              * (1.0 + abs(reached)) >= ev.next_time.value):
                return self._event_iteration(t, True, ticking)
        return {}

    def _event_iteration(self, t: float, enter: bool,
                         ticking: Sequence[ClockTick]) -> dict[str, float]:
        """Event Mode (entered unless the instance is in it already): the input clocks that
        tick set active and their clocked inputs set (``on_tick``), discrete states updated
        until none needs it again, the output clocks that tick got, the intervals of the
        tunable clocks read; then Step Mode. The tunable clocks whose interval changed ->
        the new interval."""
        ev = self.events
        assert ev is not None
        if enter:
            self.check(ev.enter.name, ev.enter.function(self.component), t)
        inputs = [c for c in ticking if c.is_input]
        for clock in inputs:   # as the step loop does (orchestrate.run.algorithms._events)
            clock.values[0] = True
            self.check(clock.call.name, clock.call.function(
                self.component, clock.vrs, clock.n, clock.values), t)
        if inputs and self.on_tick is not None:
            self.on_tick(inputs, t)
        for clock in self.triggered:   # which ticked (reported before the updates)
            self.check(clock.call.name, clock.call.function(
                self.component, clock.vrs, clock.n, clock.values), t)
        while True:
            self.check(ev.update.name, ev.update.function(self.component,
                                                          *ev.update_pointers), t)
            if not ev.again.value:
                break
        for clock in self.triggered:   # and after them (an FMU may report it then)
            self.check(clock.call.name, clock.call.function(
                self.component, clock.vrs, clock.n, clock.after), t)
        ticked = [c for c in self.triggered if c.ticked]
        if ticked and self.on_output_tick is not None:   # their clocked outputs, got now
            self.on_output_tick(ticked, t)
        for clock in ticking:
            if not clock.is_input:
                self.check(clock.call.name, clock.call.function(
                    self.component, clock.vrs, clock.n, clock.values), t)
        changed = self._tunable_intervals(t)
        if ev.terminate.value:
            self.terminate_flag.value = True
            raise self.failure("fmi3DoStep", Status.DISCARD, t)
        self.check(ev.leave.name, ev.leave.function(self.component), t)
        return changed

    def _intervals(self, clocks: Sequence[Clock], time: float) -> list[tuple[float, int]]:
        """fmi3GetIntervalDecimal of the clocks: (interval, qualifier) each."""
        vrs = (ctypes.c_uint * len(clocks))(*(c.vr for c in clocks))
        intervals = (ctypes.c_double * len(clocks))()
        qualifiers = (ctypes.c_int * len(clocks))()
        self.call("fmi3GetIntervalDecimal", time, lambda: self.fmu.fmi3GetIntervalDecimal(
            self.fmu.component, vrs, len(clocks), intervals, qualifiers))
        return list(zip(intervals, qualifiers, strict=True))

    def _tunable_intervals(self, time: float) -> dict[str, float]:
        """In Event Mode: the tunable clocks whose interval the FMU reports changed
        (fmi3IntervalChanged, a positive interval) -> the new interval (also kept in
        ``intervals``); not yet known or unchanged: the clock keeps its schedule."""
        clocks = [c for c in self.model.clocks if c.interval_variability == "tunable"]
        if not clocks:
            return {}
        changed: dict[str, float] = {}
        for clock, (interval, qualifier) in zip(clocks, self._intervals(clocks, time),
                                                strict=True):
            if qualifier == _INTERVAL_CHANGED and interval > 0.0:
                self.intervals[clock.name] = changed[clock.name] = float(interval)
        return changed

    def terminated(self) -> bool:
        """Did the last fmi3DoStep, or the event iteration after it, set
        terminateSimulation?"""
        return bool(self.terminate_flag.value
                    or (self.events is not None and self.events.terminate.value))

    def last_successful_time(self) -> float | None:
        """The lastSuccessfulTime of the last fmi3DoStep."""
        return float(self._last.value)

    # -- FMU state ---------------------------------------------------------------------------
    def get_state(self, handle: ctypes.c_void_p | None = None) -> ctypes.c_void_p:
        state = handle if handle is not None else ctypes.c_void_p()
        self.call("fmi3GetFMUState", 0.0,
                  lambda: self.fmu.fmi3GetFMUState(self.fmu.component, ctypes.byref(state)))
        return state

    def set_state(self, state: ctypes.c_void_p, time: float) -> None:
        self.call("fmi3SetFMUState", time,
                  lambda: self.fmu.fmi3SetFMUState(self.fmu.component, state))
        if self.state is SlaveState.DISCARDED:
            self.state = SlaveState.STEPPING

    def free_state(self, state: ctypes.c_void_p) -> None:
        with contextlib.suppress(FMICallException):
            self.fmu.fmi3FreeFMUState(self.fmu.component, ctypes.byref(state))

    # -- life cycle ----------------------------------------------------------------------------
    def setup(self, tolerance: float | None, start: float, stop: float) -> None:
        """FMI 3.0 takes these at fmi3EnterInitializationMode."""
        self.log.last_problem = None
        self._experiment = (tolerance, start, stop)

    def set_values(self, values: Sequence[tuple[Variable, object]], time: float) -> None:
        """Parameters and start values: one call per group, through the raw calls (String
        through fmpy); structural parameters first, in Configuration Mode."""
        structural = [(v, x) for v, x in values if v.name in self.model.structural]
        if structural:
            self.call("fmi3EnterConfigurationMode", time,
                      lambda: self.fmu.fmi3EnterConfigurationMode(self.fmu.component))
            self._set_groups(structural, time)
            self.call("fmi3ExitConfigurationMode", time,
                      lambda: self.fmu.fmi3ExitConfigurationMode(self.fmu.component))
        self._set_groups([(v, x) for v, x in values if v.name not in self.model.structural],
                         time)

    def _set_groups(self, values: Sequence[tuple[Variable, object]], time: float) -> None:
        """The values, one call per group."""
        by_type: dict[str, list[tuple[int, object]]] = {}
        for var, value in self._whole_arrays(values):
            by_type.setdefault(var.fmi_type or var.type, []).append(
                (-1 if var.array is not None and var.element else var.vr, value))
        fmu, c = self.fmu, self.fmu.component
        for kind in MOVED:   # one call per group, through the raw calls (statuses seen)
            pairs = by_type.get(kind)
            if pairs:
                n = len(pairs)
                refs = [vr for vr, _ in pairs if vr >= 0]   # an array's once
                vrs = (ctypes.c_uint * len(refs))(*refs)
                element = _SET_ELEMENT[kind]
                vals = (element * n)(*(_c_value(kind, v) for _, v in pairs))
                call = self.raw.set[kind]
                self.check(call.name, call.function(self.component, vrs,
                                                    ctypes.c_size_t(len(refs)), vals,
                                                    ctypes.c_size_t(n)), time)
        pairs = by_type.get(STRING)
        if pairs:
            vrs_s = (ctypes.c_uint * len(pairs))(*(vr for vr, _ in pairs))
            texts = (ctypes.c_char_p * len(pairs))(*(str(v).encode("utf-8") for _, v in pairs))
            self.call("fmi3SetString", time,
                      lambda: fmu.fmi3SetString(c, vrs_s, len(pairs), texts, len(pairs)))
        blobs = by_type.get("Binary")
        if blobs:   # scalars (an array's elements would need one size per element: as here)
            vrs_b = (ctypes.c_uint * len(blobs))(*(vr for vr, _ in blobs))
            data = [v.encode("utf-8") if isinstance(v, str) else bytes(v)  # type: ignore[call-overload]
                    for _, v in blobs]   # text (a sweep's override): its UTF-8 bytes
            buffers = [(ctypes.c_uint8 * max(len(d), 1)).from_buffer_copy(d or b"\0")
                       for d in data]
            sizes = (ctypes.c_size_t * len(blobs))(*(len(d) for d in data))
            pointers = (ctypes.POINTER(ctypes.c_uint8) * len(blobs))(
                *(ctypes.cast(b, ctypes.POINTER(ctypes.c_uint8)) for b in buffers))
            self.call("fmi3SetBinary", time, lambda: fmu.fmi3SetBinary(
                c, vrs_b, len(blobs), sizes, pointers, len(blobs)))

    def _whole_arrays(self, values: Sequence[tuple[Variable, object]]
                      ) -> list[tuple[Variable, object]]:
        """The values with every array set as a whole: its elements in order, those not
        given at their start values (FMI 3.0 sets all elements of an array in one call)."""
        given = {var.name: value for var, value in values}
        out: list[tuple[Variable, object]] = []
        done: set[str] = set()
        for var, value in values:
            if var.array is None:
                out.append((var, value))
            elif var.array not in done:
                done.add(var.array)
                for name in self.model.arrays[var.array]:
                    element = self.model.variables[name]
                    start = element.start_value
                    out.append((element, given.get(name, 0 if start is None else start)))
        return out

    def enter_initialization(self, time: float) -> None:
        tolerance, start, stop = self._experiment
        self.call("fmi3EnterInitializationMode", time, lambda: self.fmu.fmi3EnterInitializationMode(
            self.fmu.component, tolerance is not None, tolerance or 0.0, start, True, stop))
        self.state = SlaveState.INITIALIZATION

    def exit_initialization(self, time: float) -> None:
        """Initialised; with event mode the instance is then in Event Mode: the discrete
        states are updated and Step Mode entered."""
        self.call("fmi3ExitInitializationMode", time,
                  lambda: self.fmu.fmi3ExitInitializationMode(self.fmu.component))
        self.state = SlaveState.STEPPING
        self._check_intervals(time)
        if self.events is not None:
            self._event_iteration(time, False, [c for c in self.ticks if c.at_start])

    def _check_intervals(self, time: float) -> None:
        """The intervals of fixed clocks as the FMU reports them when the initialisation
        ends (``fmi3GetIntervalDecimal``, in Event Mode) must be the model description's,
        which the run's ticks follow: FmuFailure otherwise. A tunable clock's known interval
        is followed (``intervals``)."""
        clocks = [c for c in self.model.clocks
                  if c.interval_variability not in ("constant", "triggered")]
        self.intervals = {}
        if not clocks:
            return
        for clock, (interval, qualifier) in zip(clocks, self._intervals(clocks, time),
                                                strict=True):
            known = qualifier != _INTERVAL_NOT_YET_KNOWN
            if clock.interval_variability == "tunable":
                self.intervals[clock.name] = (float(interval) if known and interval > 0.0
                                              else clock.interval)
            elif known and abs(interval - clock.interval) > 1e-9 * clock.interval:
                raise FmuFailure(self.name, "fmi3GetIntervalDecimal", Status.ERROR, time,
                                 f"the clock {clock.name} has the interval {interval!r} s; "
                                 f"the run's ticks follow its intervalDecimal "
                                 f"{clock.interval!r} s (a fixed clock's interval is not "
                                 f"followed)")

    def terminate(self, time: float) -> None:
        if self.state in (SlaveState.STEPPING, SlaveState.DISCARDED):
            self.call("fmi3Terminate", time, lambda: self.fmu.fmi3Terminate(self.fmu.component))
            self.state = SlaveState.TERMINATED

    def reset(self) -> None:
        if self.state is SlaveState.INSTANTIATED:
            return
        if self.state is SlaveState.FATAL:
            raise FmuFailure(self.name, "fmi3Reset", Status.FATAL, 0.0,
                             "the instance returned Fatal before; it cannot be reset")
        self.call("fmi3Reset", 0.0, lambda: self.fmu.fmi3Reset(self.fmu.component))
        self.terminate_flag.value = False
        if self.events is not None:
            self.events.terminate.value = False
            self.events.next_defined.value = False
        self.state = SlaveState.INSTANTIATED

    def free(self) -> None:
        if self.state is SlaveState.FREED:
            return
        try:
            if self.state is not SlaveState.FATAL:
                self.fmu.freeInstance()   # also unloads the library
            else:
                self.fmu.freeLibrary()
        finally:
            self.state = SlaveState.FREED
            LOG_TARGETS.pop(self.env, None)
