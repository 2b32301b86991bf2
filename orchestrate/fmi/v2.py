"""FMI 2.0 on fmpy: the ``Instance`` and ``PointInstance`` of orchestrate.fmi.instance for
FMI 2.0 FMUs, the logger callback, and the C names and C types of the step-loop functions.

What fmpy offers and how it is used:

* ``fmpy.fmi2.FMU2Slave`` (``FMU2Model`` for Model Exchange) loads the binary (``_load``, the
  one place a library is loaded) and is used for every call outside the step loop
  (instantiate, setupExperiment, initialisation, parameters, terminate, reset, free); its
  methods raise ``fmpy.fmi1.FMICallException`` on Discard, Error and Fatal.
* In the step loop the master calls the FMU's C functions itself, through ctypes function
  objects taken from the library fmpy loaded (``FMU2Slave.dll``) with all arguments prepared
  as ctypes objects once: fmpy's per-call wrappers convert their arguments on every call and
  cost about three times the call itself. ``FMU2Slave.dll`` and ``FMU2Slave.component`` are
  not documented fmpy API; tests/orchestrate/fmi/test_v2.py pins them for the installed fmpy.
* FMU log messages: one ctypes logger callback for every instance (``componentEnvironment``
  tells the instances apart), behind fmpy's native proxy ``fmpy.logging.addLoggerProxy``
  that formats the variadic message; forwarded to Python logging as ``orchestrate.fmu``.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
from collections.abc import Sequence
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)

from orchestrate.fmi.description import FmuModel, Variable
from orchestrate.fmi.instance import (
    C_TRUE,
    LOG_TARGETS,
    Instance,
    PointInstance,
    PointLog,
    RawCall,
    RawCalls,
    Version,
)
from orchestrate.fmi.names import BOOLEAN, INTEGER, REAL, STRING, FmuFailure, SlaveState, Status

TYPES = (REAL, INTEGER, BOOLEAN)

VERSION = Version(
    name="2.0",
    c_types={"fmi2SetReal": "fmi2SetRealTYPE", "fmi2SetInteger": "fmi2SetIntegerTYPE",
             "fmi2SetBoolean": "fmi2SetIntegerTYPE", "fmi2GetReal": "fmi2GetRealTYPE",
             "fmi2GetInteger": "fmi2GetIntegerTYPE", "fmi2GetBoolean": "fmi2GetIntegerTYPE",
             "fmi2DoStep": "fmi2DoStepTYPE"},
    c_typedefs={   # fmi2FunctionTypes.h, spelt with plain C types (fmi2Boolean is int)
        "fmi2SetRealTYPE": "typedef int (*fmi2SetRealTYPE)(void *, const unsigned int *, "
                           "size_t, const double *);",
        "fmi2SetIntegerTYPE": "typedef int (*fmi2SetIntegerTYPE)(void *, const unsigned int *, "
                              "size_t, const int *);",
        "fmi2GetRealTYPE": "typedef int (*fmi2GetRealTYPE)(void *, const unsigned int *, "
                           "size_t, double *);",
        "fmi2GetIntegerTYPE": "typedef int (*fmi2GetIntegerTYPE)(void *, const unsigned int *, "
                              "size_t, int *);",
        "fmi2DoStepTYPE": "typedef int (*fmi2DoStepTYPE)(void *, double, double, int);"})


API = "FMI 2.0"
PLATFORM_FOLDER = fmpy.platform      # binaries/linux64, win64, darwin64, ...


def required_functions(cosimulation: bool) -> list[str]:
    """The FMI 2.0 functions fmpy looks up when it loads an FMU of the kind (fmi/binary.py
    checks that the library exports them)."""
    cls = FMU2Slave if cosimulation else FMU2Model
    return sorted(name for name in dir(cls) if name.startswith("fmi2"))


def call_name(function: str) -> str:
    """The C name of a call named version-free: "DoStep" -> "fmi2DoStep"."""
    return "fmi2" + function


# ---- FMU log messages ---------------------------------------------------------------------------


def _decode(raw: bytes | None) -> str:
    return raw.decode("utf-8", errors="replace") if raw else ""


def _dispatch(env: int | None, instance: bytes | None, status: int, category: bytes | None,
              message: bytes | None) -> None:
    try:
        target = LOG_TARGETS.get(env or 0)
        if target is None:  # an instance this module did not create: fmpy's default output
            fmpy.fmi1.printLogMessage(env, instance or b"", status, category or b"",
                                      message or b"")
            return
        target.message(status, _decode(category), _decode(message))
    except Exception:  # pragma: no cover - never let an exception cross into C
        logging.getLogger("orchestrate").exception("while forwarding an FMU log message")


_LOGGER_CALLBACK = fmi2CallbackLoggerTYPE(_dispatch)


def callback_functions(logger: object, env: int | None = None) -> fmi2CallbackFunctions:
    """The fmi2CallbackFunctions for fmi2Instantiate: the logger (a fmi2CallbackLoggerTYPE,
    kept alive by the caller), fmpy's allocator, the component environment env."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger
    callbacks.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    if env is not None:
        callbacks.componentEnvironment = env
    try:  # the native proxy formats the FMU's printf-style message before Python sees it
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(callbacks))
    except Exception:  # pragma: no cover - proxy library missing on this platform
        pass
    return callbacks


# ---- instances ----------------------------------------------------------------------------------


def _load(model: FmuModel, unzip_dir: Path, name: str,
          model_exchange: bool = False) -> FMU2Slave | FMU2Model:
    """The fmpy object of an instance; loads the FMU's binary (the one place a library is
    loaded)."""
    if model_exchange:
        assert model.model_exchange is not None
        return FMU2Model(guid=model.guid, unzipDirectory=str(unzip_dir),
                         modelIdentifier=model.model_exchange.model_identifier,
                         instanceName=name)
    identifier = (model.model_identifier if model.co_simulation is None
                  else model.co_simulation.model_identifier)
    return FMU2Slave(guid=model.guid, unzipDirectory=str(unzip_dir),
                     modelIdentifier=identifier, instanceName=name)


def _raw(dll: ctypes.CDLL, name: str) -> RawCall:
    function = dll[name]   # a new function object; fmpy's own (with argtypes) stays untouched
    function.restype = ctypes.c_int
    function.argtypes = None  # type: ignore[assignment]  # ctypes: no conversion at all
    return RawCall(name, function)


class Slave(Instance):
    """One FMI 2.0 co-simulation instance: fmpy's FMU2Slave plus prepared raw calls and its
    log."""

    version = VERSION
    termination_said = "fmi2DoStep returned Discard with fmi2Terminated = true"

    def __init__(self, model: FmuModel, name: str, unzip_dir: Path):
        super().__init__(model, name)
        self.fmu = _load(model, unzip_dir, name)
        try:
            self.fmu.instantiate(visible=False, loggingOn=True,
                                 callbacks=callback_functions(_LOGGER_CALLBACK, self.env))
        except Exception:
            self.fmu.freeLibrary()
            del LOG_TARGETS[self.env]
            raise FmuFailure(name, "fmi2Instantiate", Status.ERROR, 0.0,
                             self.log.last_problem or "fmi2Instantiate returned NULL") from None
        self.state = SlaveState.INSTANTIATED
        self.component = ctypes.c_void_p(self.fmu.component)
        dll: ctypes.CDLL = self.fmu.dll
        self.raw = RawCalls(
            get={t: _raw(dll, f"fmi2Get{t}") for t in TYPES},
            set={t: _raw(dll, f"fmi2Set{t}") for t in TYPES},
            do_step=_raw(dll, "fmi2DoStep"))

    def call_name(self, function: str) -> str:
        return call_name(function)

    def call(self, function: str, time: float, action: functools.partial[object] | object
             ) -> None:
        """Run one fmpy method; FmuFailure on Discard, Error or Fatal; a Warning is counted
        (the FMU's message, if it logged one, went to the log)."""
        try:
            result = action()  # type: ignore[operator]
        except FMICallException as exc:
            raise self.failure(function, exc.status, time) from None
        if isinstance(result, int) and result == Status.WARNING:
            self.warnings[function] += 1

    def step(self, t: float, h: float) -> None:
        self.check("fmi2DoStep", self.raw.do_step.function(
            self.component, ctypes.c_double(t), ctypes.c_double(h), C_TRUE), t)

    # -- what an FMU says about a step it did not complete ------------------------------------
    def terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated) (False when the FMU cannot say)."""
        try:
            return bool(self.fmu.getBooleanStatus(fmi2Terminated))
        except Exception:   # FMICallException, or no such function in the binary
            return False

    def last_successful_time(self) -> float | None:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime), None when the FMU does not provide it."""
        try:
            return float(self.fmu.getRealStatus(fmi2LastSuccessfulTime))
        except Exception:
            return None

    # -- FMU state (rollback of a discarded step) -------------------------------------------
    def get_state(self, handle: ctypes.c_void_p | None = None) -> ctypes.c_void_p:
        """fmi2GetFMUstate, into handle when given (the FMU reuses the state it holds)."""
        state = handle if handle is not None else ctypes.c_void_p()
        self.call("fmi2GetFMUstate", 0.0,
                  lambda: self.fmu.fmi2GetFMUstate(self.fmu.component, ctypes.byref(state)))
        return state

    def set_state(self, state: ctypes.c_void_p, time: float) -> None:
        self.call("fmi2SetFMUstate", time,
                  lambda: self.fmu.fmi2SetFMUstate(self.fmu.component, state))
        if self.state is SlaveState.DISCARDED:
            self.state = SlaveState.STEPPING

    def free_state(self, state: ctypes.c_void_p) -> None:
        with contextlib.suppress(FMICallException):
            self.fmu.fmi2FreeFMUstate(self.fmu.component, ctypes.byref(state))

    # -- life cycle (fmpy methods) -----------------------------------------------------------
    def setup(self, tolerance: float | None, start: float, stop: float) -> None:
        self.log.last_problem = None
        self.call("fmi2SetupExperiment", start,
                  lambda: self.fmu.setupExperiment(tolerance=tolerance, startTime=start,
                                                   stopTime=stop))

    def set_values(self, values: Sequence[tuple[Variable, object]], time: float) -> None:
        """Set parameters and start values: one call per type (Real, Integer, Boolean
        through the raw calls, so that their status is seen; String through fmpy)."""
        by_type: dict[str, list[tuple[int, object]]] = {}
        for var, value in values:
            by_type.setdefault(var.type, []).append((var.vr, value))
        for kind in TYPES:
            pairs = by_type.get(kind)
            if pairs:
                vrs = (ctypes.c_uint * len(pairs))(*(vr for vr, _ in pairs))
                vals: ctypes.Array[ctypes.c_double] | ctypes.Array[ctypes.c_int] = (
                    (ctypes.c_double * len(pairs))(*(float(v) for _, v in pairs))  # type: ignore[arg-type]
                    if kind == REAL else
                    (ctypes.c_int * len(pairs))(*(int(v) for _, v in pairs)))  # type: ignore[call-overload]
                call = self.raw.set[kind]
                self.check(call.name, call.function(
                    self.component, vrs, ctypes.c_size_t(len(pairs)), vals), time)
        pairs = by_type.get(STRING)
        if pairs:
            self.call("fmi2SetString", time, functools.partial(
                self.fmu.setString, [vr for vr, _ in pairs], [v for _, v in pairs]))

    def enter_initialization(self, time: float) -> None:
        self.call("fmi2EnterInitializationMode", time, self.fmu.enterInitializationMode)
        self.state = SlaveState.INITIALIZATION

    def exit_initialization(self, time: float) -> None:
        self.call("fmi2ExitInitializationMode", time, self.fmu.exitInitializationMode)
        self.state = SlaveState.STEPPING

    def terminate(self, time: float) -> None:
        if self.state in (SlaveState.STEPPING, SlaveState.DISCARDED):
            self.call("fmi2Terminate", time, self.fmu.terminate)
            self.state = SlaveState.TERMINATED

    def reset(self) -> None:
        """Back to the instantiated state (fmi2Reset), e.g. between runs of a sweep."""
        if self.state is SlaveState.INSTANTIATED:
            return
        if self.state is SlaveState.FATAL:
            raise FmuFailure(self.name, "fmi2Reset", Status.FATAL, 0.0,
                             "the instance returned Fatal before; it cannot be reset")
        self.call("fmi2Reset", 0.0, self.fmu.reset)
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


class Point(PointInstance):
    """An FMI 2.0 instance at operating points: FMU2Model (Model Exchange) or FMU2Slave."""

    def __init__(self, model: FmuModel, unzip_dir: Path, name: str, model_exchange: bool,
                 log: PointLog):
        self.model_exchange = model_exchange
        self.log = log

        def message(_env: object, _instance: bytes | None, status: int,
                    category: bytes | None, text: bytes | None) -> None:
            log.message(status, _decode(category), _decode(text))

        self._logger = fmi2CallbackLoggerTYPE(message)
        self._callbacks = callback_functions(self._logger)
        self.fmu = _load(model, unzip_dir, name, model_exchange)
        try:
            self.fmu.instantiate(visible=False, callbacks=self._callbacks, loggingOn=True)
        except Exception:
            self.fmu.freeLibrary()
            raise

    def call_name(self, function: str) -> str:
        return call_name(function)

    def reset(self) -> None:
        self.fmu.reset()

    def setup(self, start: float) -> None:
        self.fmu.setupExperiment(tolerance=None, startTime=start)

    def set_value(self, var: Variable, value: object) -> None:
        setters = {REAL: self.fmu.setReal, INTEGER: self.fmu.setInteger,
                   BOOLEAN: self.fmu.setBoolean, STRING: self.fmu.setString}
        setters[var.type]([var.vr], [value])

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        self.fmu.setReal(list(vrs), list(values))

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        return list(self.fmu.getReal(list(vrs)))

    def enter_initialization(self) -> None:
        self.fmu.enterInitializationMode()

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    def new_discrete_states(self) -> bool:
        """fmi2NewDiscreteStates: is another event iteration needed?"""
        assert isinstance(self.fmu, FMU2Model)
        needed, *_rest = self.fmu.newDiscreteStates()
        return bool(needed)

    def enter_continuous_time_mode(self) -> None:
        assert isinstance(self.fmu, FMU2Model)
        self.fmu.enterContinuousTimeMode()

    def set_time(self, time: float) -> None:
        assert isinstance(self.fmu, FMU2Model)
        self.fmu.setTime(time)

    def set_states(self, x: Sequence[float]) -> None:
        assert isinstance(self.fmu, FMU2Model)
        states = (ctypes.c_double * len(x))(*[float(v) for v in x])
        self.fmu.setContinuousStates(states, len(x))

    def derivatives(self, n: int) -> list[float]:
        assert isinstance(self.fmu, FMU2Model)
        buffer = (ctypes.c_double * n)()
        self.fmu.getDerivatives(buffer, n)
        return list(buffer[:])

    def directional_derivative(self, unknowns: Sequence[int], known: int) -> list[float]:
        return list(self.fmu.getDirectionalDerivative(list(unknowns), [known], [1.0]))

    def native(self) -> tuple[int, dict[str, int]]:
        if not isinstance(self.fmu, FMU2Model):
            raise NotImplementedError("compiled access needs a Model Exchange instance")
        names = {"set_time": "fmi2SetTime", "set_real": "fmi2SetReal",
                 "set_states": "fmi2SetContinuousStates",
                 "get_derivatives": "fmi2GetDerivatives",
                 "get_directional_derivative": "fmi2GetDirectionalDerivative",
                 "get_real": "fmi2GetReal"}
        addresses = {role: int(ctypes.cast(getattr(self.fmu.dll, name), ctypes.c_void_p).value
                               or 0) for role, name in names.items()}
        handle = self.fmu.component
        return int(handle.value if isinstance(handle, ctypes.c_void_p) else handle), addresses

    def free(self) -> None:
        try:
            self.fmu.freeInstance()
        except Exception:  # pragma: no cover - freeing never reports to the caller
            self.fmu.freeLibrary()
