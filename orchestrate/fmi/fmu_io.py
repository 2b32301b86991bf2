"""Loading FMUs with fmpy: the model description, extraction, instances, prepared calls.

What fmpy offers and how it is used:

* ``fmpy.read_model_description`` and ``fmpy.extract`` read and unpack the FMU.
* ``fmpy.fmi2.FMU2Slave`` loads the binary and is used for every call outside the step loop
  (instantiate, setupExperiment, initialisation, parameters, terminate, reset, free); its
  methods raise ``fmpy.fmi1.FMICallException`` on Discard, Error and Fatal.
* In the step loop the master calls the FMU's C functions itself, through ctypes function
  objects taken from the library fmpy loaded (``FMU2Slave.dll``) with all arguments prepared
  as ctypes objects once: fmpy's per-call wrappers convert their arguments on every call and
  cost about three times the call itself. ``FMU2Slave.dll`` and ``FMU2Slave.component`` are
  not documented fmpy API; tests/orchestrate/fmi/test_fmu_io.py pins them for the installed fmpy.
* FMU log messages: one ctypes logger callback for every instance (``componentEnvironment``
  tells the instances apart), behind fmpy's native proxy ``fmpy.logging.addLoggerProxy``
  that formats the variadic message; forwarded to Python logging as ``orchestrate.fmu``.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import itertools
import logging
import shutil
import tempfile
import zipfile
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from fmpy.model_description import ModelDescription

from orchestrate.errors import close_matches
from orchestrate.fmi import archive, binary
from orchestrate.fmi.names import (
    BOOLEAN,
    INTEGER,
    REAL,
    STRING,
    FmuFailure,
    SlaveState,
    Status,
    as_status,
)

FMU_LOG = logging.getLogger("orchestrate.fmu")

class FmuFileError(Exception):
    """The file is missing or is no usable FMI 2.0 co-simulation FMU."""

    def __init__(self, message: str, fix: str | None = None):
        super().__init__(message)
        self.message = message
        self.fix = fix


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU, as its modelDescription.xml states it."""

    name: str
    vr: int
    type: str            # Real, Integer, Boolean, String (Enumeration is handled as Integer)
    causality: str
    variability: str
    initial: str | None
    start: str | None
    unit: str | None
    description: str | None

    @property
    def settable_before_init(self) -> bool:
        """May a value be set in the instantiated state (FMI 2.0, 4.2.4)?"""
        return (self.causality in ("parameter", "input")
                or (self.initial in ("exact", "approx") and self.causality != "independent")
                or (self.initial is None and self.start is not None
                    and self.causality not in ("calculatedParameter", "independent")))

    @property
    def start_value(self) -> float | int | bool | None:
        """The start attribute as a number (None for String or when absent)."""
        if self.start is None or self.type == STRING:
            return None
        try:
            if self.type == REAL:
                return float(self.start)
            if self.type == BOOLEAN:
                return self.start.strip() in ("true", "1")
            return int(self.start)
        except ValueError:
            return None


@dataclass
class FmuModel:
    """The static facts of one FMU file."""

    path: Path
    description: ModelDescription
    variables: dict[str, Variable]
    depends: dict[str, tuple[str, ...]]   # output -> inputs it depends on directly
    model_identifier: str
    guid: str
    once_per_process: bool

    @property
    def model_name(self) -> str:
        return str(self.description.modelName)

    def of_causality(self, causality: str) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == causality]

    def feedthrough_inputs(self) -> set[str]:
        """Inputs some output depends on directly."""
        return {name for deps in self.depends.values() for name in deps}


def _type_name(mv: object) -> str:
    kind = str(getattr(mv, "type", ""))
    return INTEGER if kind == "Enumeration" else kind


def _unit(mv: object) -> str | None:
    unit = getattr(mv, "unit", None)
    declared = getattr(mv, "declaredType", None)
    if not unit and declared is not None:
        unit = getattr(declared, "unit", None)
    return str(unit) if unit else None


def read_model(path: Path, cosimulation: bool = True) -> FmuModel:
    """Read an FMU's model description; FmuFileError when it is missing or no FMI 2.0
    co-simulation FMU for this platform (cosimulation=False: Model Exchange also does, for
    orchestrate trim and linearize)."""
    if not path.is_file():
        raise FmuFileError("not found" if not path.exists() else "is not a file")
    if not zipfile.is_zipfile(path):
        raise FmuFileError("is not an FMU (not a ZIP archive)",
                           "point path at a .fmu file")
    try:
        archive.check(path, "FMU")
    except archive.ArchiveError as exc:
        raise FmuFileError(exc.message, exc.fix) from None
    try:
        md = fmpy.read_model_description(str(path), validate=True)
    except KeyError:
        raise FmuFileError("is not an FMU (no modelDescription.xml inside)",
                           "point path at a .fmu file") from None
    except Exception as exc:  # fmpy raises plain Exceptions for invalid descriptions
        raise FmuFileError(f"is not a valid FMU: {exc}", "rebuild or replace the FMU") from None
    if md.fmiVersion != "2.0":
        raise FmuFileError(f"is an FMI {md.fmiVersion} FMU; the orchestrator runs FMI 2.0",
                           "use an FMI 2.0 co-simulation FMU")
    if md.coSimulation is None and (cosimulation or md.modelExchange is None):
        if md.modelExchange is not None:
            raise FmuFileError("declares Model Exchange only (no <CoSimulation>); orchestrate "
                               "runs co-simulation FMUs and does not integrate Model Exchange "
                               "FMUs itself (yet)",
                               "export the FMU for co-simulation (with its own solver)")
        raise FmuFileError("does not support co-simulation", "export the FMU for co-simulation")
    platforms = fmpy.supported_platforms(str(path))
    if fmpy.platform not in platforms:
        raise FmuFileError(f"has no binary for {fmpy.platform} (it has: "
                           f"{', '.join(platforms) or 'none'})",
                           "rebuild the FMU for this platform")
    variables: dict[str, Variable] = {}
    for mv in md.modelVariables:
        variables[mv.name] = Variable(
            name=mv.name, vr=int(mv.valueReference), type=_type_name(mv),
            causality=str(mv.causality), variability=str(mv.variability),
            initial=mv.initial, start=None if mv.start is None else str(mv.start),
            unit=_unit(mv), description=mv.description)
    inputs = tuple(v.name for v in variables.values() if v.causality == "input")
    depends: dict[str, tuple[str, ...]] = {v.name: inputs for v in variables.values()
                                           if v.causality == "output"}
    for unknown in md.outputs:
        if unknown.variable is None:
            continue
        if unknown.dependencies is not None:  # absent attribute: depends on every input
            depends[unknown.variable.name] = tuple(
                d.name for d in unknown.dependencies if d.causality == "input")
    kind = md.coSimulation or md.modelExchange
    return FmuModel(path=path, description=md, variables=variables, depends=depends,
                    model_identifier=kind.modelIdentifier, guid=md.guid,
                    once_per_process=bool(kind.canBeInstantiatedOnlyOncePerProcess))


def extract(model: FmuModel) -> Path:
    """Unpack what a run needs of the FMU (model description, the binary for this platform,
    resources) into a new temporary folder, checked (fmi/archive.py), and check its library
    before fmpy loads it (fmi/binary.py): a UserError naming the FMU otherwise."""
    folder = Path(tempfile.mkdtemp(prefix="orchestrate-fmu-"))
    needed = ("modelDescription.xml", f"binaries/{fmpy.platform}/", "resources/")
    try:
        archive.extract(model.path, folder, "FMU", lambda name: name.startswith(needed))
        binary.check_library(model.path, folder, model.model_identifier,
                             model.description.coSimulation is not None)
    except BaseException:
        remove_extracted(folder)
        raise
    return folder


def remove_extracted(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)


# ---- FMU log messages ---------------------------------------------------------------------------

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


_TARGETS: dict[int, InstanceLog] = {}
_ENV_IDS = itertools.count(1)


def _decode(raw: bytes | None) -> str:
    return raw.decode("utf-8", errors="replace") if raw else ""


def _dispatch(env: int | None, instance: bytes | None, status: int, category: bytes | None,
              message: bytes | None) -> None:
    try:
        target = _TARGETS.get(env or 0)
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

RawFunction = Callable[..., int]
_C_TRUE = ctypes.c_int(1)


@dataclass(frozen=True)
class RawCalls:
    """The FMU's C functions of the step loop, without fmpy's per-call argument conversion:
    every argument must be a prepared ctypes object (c_void_p, c_size_t, c_double, arrays)."""

    get: dict[str, RawFunction]
    set: dict[str, RawFunction]
    do_step: RawFunction


def _raw(dll: ctypes.CDLL, name: str) -> RawFunction:
    function = dll[name]   # a new function object; fmpy's own (with argtypes) stays untouched
    function.restype = ctypes.c_int
    function.argtypes = None  # type: ignore[assignment]  # ctypes: no conversion at all
    return function


class Slave:
    """One FMU instance: fmpy's FMU2Slave plus prepared raw calls and its log."""

    def __init__(self, model: FmuModel, name: str, unzip_dir: Path):
        self.model = model
        self.name = name
        self.log = InstanceLog(name)
        self.env = next(_ENV_IDS)
        self.state = SlaveState.CREATED
        self.warnings: Counter[str] = Counter()   # function -> calls that returned Warning
        _TARGETS[self.env] = self.log
        self.fmu = FMU2Slave(guid=model.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=model.model_identifier, instanceName=name)
        try:
            self.fmu.instantiate(visible=False, loggingOn=True,
                                 callbacks=callback_functions(_LOGGER_CALLBACK, self.env))
        except Exception:
            self.fmu.freeLibrary()
            del _TARGETS[self.env]
            raise FmuFailure(name, "fmi2Instantiate", Status.ERROR, 0.0,
                             self.log.last_problem or "fmi2Instantiate returned NULL") from None
        self.state = SlaveState.INSTANTIATED
        self.component = ctypes.c_void_p(self.fmu.component)
        dll: ctypes.CDLL = self.fmu.dll
        self.raw = RawCalls(
            get={t: _raw(dll, f"fmi2Get{t}") for t in (REAL, INTEGER, BOOLEAN)},
            set={t: _raw(dll, f"fmi2Set{t}") for t in (REAL, INTEGER, BOOLEAN)},
            do_step=_raw(dll, "fmi2DoStep"))

    def failure(self, function: str, status: int, time: float) -> FmuFailure:
        """The failure of a call that returned status (Discard, Error or Fatal); the
        instance's state follows it."""
        self.state = SlaveState.after(status) or self.state
        return FmuFailure(self.name, function, as_status(status), time, self.log.last_problem)

    def call(self, function: str, time: float, action: Callable[[], object]) -> None:
        """Run one fmpy method; FmuFailure on Discard, Error or Fatal; a Warning is counted
        (the FMU's message, if it logged one, went to the log)."""
        try:
            result = action()
        except FMICallException as exc:
            raise self.failure(function, exc.status, time) from None
        if isinstance(result, int) and result == Status.WARNING:
            self.warnings[function] += 1

    def check(self, function: str, status: int, time: float) -> None:
        """The status of a raw call: FmuFailure on Discard, Error, Fatal (or Pending); a
        Warning is counted."""
        if status > Status.WARNING:
            raise self.failure(function, status, time)
        if status == Status.WARNING:
            self.warnings[function] += 1

    # -- what an FMU says about a step it did not complete ------------------------------------
    def terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated): did the FMU end the simulation? (False when
        the FMU cannot say.)"""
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
        for kind in (REAL, INTEGER, BOOLEAN):
            pairs = by_type.get(kind)
            if pairs:
                vrs = (ctypes.c_uint * len(pairs))(*(vr for vr, _ in pairs))
                vals: ctypes.Array[ctypes.c_double] | ctypes.Array[ctypes.c_int] = (
                    (ctypes.c_double * len(pairs))(*(float(v) for _, v in pairs))
                    if kind == REAL else
                    (ctypes.c_int * len(pairs))(*(int(v) for _, v in pairs)))
                self.check(f"fmi2Set{kind}", self.raw.set[kind](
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
            _TARGETS.pop(self.env, None)


C_TRUE = _C_TRUE


def variable_hint(word: str, model: FmuModel, preferred: Sequence[str], what: str) -> str:
    """The fix for an unknown variable name: "did you mean 'x'? <what>: a, b" (the names
    preferred first, then any variable of the model)."""
    hint = close_matches(word, preferred) or close_matches(word, list(model.variables))
    return (hint + " " if hint else "") + f"{what}: " + (", ".join(preferred) or "none")
