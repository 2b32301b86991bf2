"""The interface of one FMU, read from its table in ``modelDescription/<Name>.toml``.

The table is the single source of truth: this module checks it and assigns value
references; ``model_description`` derives ``modelDescription.xml`` from it and ``c_variables``
the C files the FMU is compiled with. The continuous states named in the table's
``[model_exchange]`` get their ``der(<state>)`` variables here, after the table's own
variables.
"""

from __future__ import annotations

import hashlib
import re
import tomllib
import uuid
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

GENERATION_TOOL = "helicopter-fmu build_fmu.py"

# SI base-unit exponents of every unit an FMU may use (FMI 2.0 <BaseUnit> attributes).
UNITS: dict[str, dict[str, int]] = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s2": {"m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg.m2/s": {"kg": 1, "m": 2, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "V.s/rad": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1},
    "N.s2/rad2": {"kg": 1, "m": 1, "rad": -2},
    "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/s3": {"s": -3},
    "rad/s2": {"rad": 1, "s": -2},
    "V/rad": {"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1},
    "V/(rad.s)": {"kg": 1, "m": 2, "s": -4, "A": -1, "rad": -1},
    "1": {},
}

TYPES = ("Real", "Integer", "Boolean")
CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local")

# FMI 3.0-only tables (`[model] fmi_version = 3`: the framework's FMI 3.0 test FMUs, which
# have no FMI 2.0 variant) name their types as FMI 3.0 does; Float64, Int32 and Enumeration
# are the stored Real, Integer and Integer-with-items of the FMI 2.0 tables.
TYPES3 = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
          "UInt64", "Boolean", "String", "Binary", "Enumeration", "Clock")
_TYPE3_STORED = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Integer"}
# The integer types besides Integer (Int32), with their ranges.
INTEGER_RANGES: dict[str, tuple[int, int]] = {
    "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
    "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
    "Integer": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
    "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
}
# Capacity (bytes, terminating NUL included for a String) of the stored String and Binary
# values (FMU_STRING_CAPACITY, FMU_BINARY_CAPACITY of fmu_types.h).
STRING_CAPACITY = 256
# Arrays: stored flat in row-major order, with the product of their dimensions' capacities
# (a structural parameter's: its max); FmuVariable3 holds two structural sizes.
MAX_DIMENSIONS = 3
MAX_STRUCTURAL_DIMENSIONS = 2
BINARY_CAPACITY = 256
# The clocks the framework supports: time-based periodic input clocks of a constant interval,
# and output clocks (the FMU triggers them, e.g. at its own time events).
INTERVAL_VARIABILITIES = {"input": "constant", "output": "triggered"}
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")
CHECKS = ("finite", "positive", "nonnegative")

# FMI 2.0 default of `initial` per causality (section 2.2.7), for the combinations used here.
_DEFAULT_INITIAL = {
    "parameter": "exact",
    "calculatedParameter": "calculated",
    "input": None,
    "output": "calculated",
    "local": "calculated",
}
_LEGAL = {
    ("parameter", "fixed", "exact"),
    ("parameter", "tunable", "exact"),
    ("calculatedParameter", "fixed", "calculated"),
    ("calculatedParameter", "tunable", "calculated"),
    ("input", "continuous", None),
    ("input", "discrete", None),
    ("output", "continuous", "exact"),
    ("output", "continuous", "calculated"),
    ("output", "discrete", "exact"),
    ("output", "discrete", "calculated"),
    ("local", "continuous", "calculated"),
    ("local", "discrete", "calculated"),
}
_LEGAL3 = {
    *_LEGAL,
    ("structuralParameter", "fixed", "exact"),
    ("structuralParameter", "tunable", "exact"),
}

LOG_CATEGORIES: tuple[tuple[str, str], ...] = (
    ("logEvents", "Initialisation, sample instants, resets and other events"),
    ("logStatusWarning", "Messages with status fmi2Warning"),
    ("logStatusDiscard", "Messages with status fmi2Discard (a step that could not be completed)"),
    ("logStatusError", "Messages with status fmi2Error (always reported)"),
    ("logStatusFatal", "Messages with status fmi2Fatal (always reported)"),
    ("logAll", "All of the above"),
)

# The interface attributes a table may change in its [capabilities] table (the project's
# FMUs keep these defaults; the test FMUs under tests/fmus/ declare other ones), and
# `co_simulation = false`: the FMU declares Model Exchange only.
CAPABILITIES: dict[str, bool] = {
    "needsExecutionTool": False,
    "canHandleVariableCommunicationStepSize": True,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_RESERVED_PREFIXES = ("cse_", "fmu_", "FMU_", "VR_", "der_")

# Unit of d(x)/dt for the unit of a state x.
_PER_SECOND = {"rad": "rad/s", "rad/s": "rad/s2", "m": "m/s", "1": "1/s", "1/s": "1/s2",
               "1/s2": "1/s3"}


class InterfaceError(ValueError):
    """A mistake in an interface table; the message names the file and the variable."""


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU."""

    name: str
    type: str
    causality: str
    variability: str
    initial: str | None
    start: float | int | bool | None
    unit: str | None
    description: str
    check: str
    min: float | None
    max: float | None
    depends_on: tuple[str, ...]
    value_reference: int
    derivative_of: str | None = None   # der(x) variables: the name of the state x
    items: tuple[str, ...] = ()        # FMI 3.0: an Integer's enumeration items (value = index)
    # FMI 3.0-only tables: an array's dimensions (sizes, or names of the structuralParameters
    # that size it), the clock a clocked variable belongs to, and a
    # Clock's interval variability and interval
    dimensions: tuple[int | str, ...] = ()
    clocks: tuple[str, ...] = ()
    interval_variability: str | None = None
    interval: float | None = None
    capacity: int = 1                   # elements stored (an array sized by a structural
                                        # parameter: the parameter's max)

    @property
    def is_array(self) -> bool:
        return bool(self.dimensions)

    @property
    def c_name(self) -> str:
        """The field of the C struct ModelVariables: der(x) is der_x."""
        return self.name if self.derivative_of is None else f"der_{self.derivative_of}"

    @property
    def c_type(self) -> str:
        if self.type == "Clock":
            return "FmuBoolean"   # the clock's activation state
        return "Fmu" + self.type


@dataclass(frozen=True)
class DefaultExperiment:
    start: float
    stop: float
    step: float
    tolerance: float | None


@dataclass(frozen=True)
class ModelInterface:
    """An FMU's interface: model attributes, default experiment and variables in order."""

    name: str
    description: str
    version: str
    experiment: DefaultExperiment
    variables: tuple[Variable, ...]
    source: Path
    sha256: str = field(repr=False)
    states: tuple[str, ...] = ()            # continuous states, in the order of x
    dependencies: str | None = None         # file (in the model's source folder) of the
                                            # <ModelStructure> dependencies
    provides_directional_derivative: bool = False
    event_indicators: tuple[str, ...] = ()  # [model_exchange] event_indicators: the variables
                                            # whose values are the state events' indicators
    capabilities: tuple[tuple[str, bool], ...] = ()   # [capabilities] entries that differ
    co_simulation: bool = True                        # False: Model Exchange only
    # [build]: the source folders besides the framework, the shared components (`uses`)
    # then the model's own (`directory`, by default the model's name in snake case)
    folders: tuple[str, ...] = ()
    fmi_version: int = 2                              # 3: an FMI 3.0-only table
    model_exchange: bool = True                       # False: Co-Simulation only (FMI 3.0)

    def capability(self, name: str) -> bool:
        """An interface attribute of CAPABILITIES, as the table sets it."""
        return dict(self.capabilities).get(name, CAPABILITIES[name])

    @property
    def number_of_event_indicators(self) -> int:
        """FMI 2.0's numberOfEventIndicators, MODEL_NUMBER_OF_EVENT_INDICATORS of the C."""
        return len(self.event_indicators)

    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    sha256_fmi3: str = field(default="", repr=False)  # of the whole table

    @property
    def guid(self) -> str:
        """Deterministic GUID: it changes exactly when the interface table changes (apart from
        the FMI 3.0-only `items` lines, which the FMI 2.0 FMU does not use)."""
        return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"helicopter-fmu:{self.sha256}")) + "}"

    @property
    def instantiation_token(self) -> str:
        """The FMI 3.0 FMU's instantiationToken: like the GUID, from the whole table."""
        digest = self.sha256_fmi3 or self.sha256
        return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"helicopter-fmu:fmi3:{digest}")) + "}"


def _fail(path: Path, where: str, message: str) -> InterfaceError:
    return InterfaceError(f"{path}: {where}: {message}")


def _variable(path: Path, index: int, raw: dict[str, Any], names: set[str],
              fmi3: bool = False, earlier: dict[str, Variable] | None = None) -> Variable:
    if fmi3:
        return _variable3(path, index, raw, names, earlier or {})
    where = f"variable {index} ({raw.get('name', '?')!s})"
    allowed = {"name", "type", "causality", "variability", "initial", "start", "unit",
               "description", "check", "min", "max", "depends_on", "items"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise _fail(path, where, f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    name = raw.get("name")
    if not isinstance(name, str) or not _IDENT.match(name):
        raise _fail(path, where, "`name` must be a C identifier (letters, digits, _)")
    if name == "time":
        raise _fail(path, where, "`time` is the FMI 3.0 FMU's independent variable")
    if name.startswith(_RESERVED_PREFIXES):
        raise _fail(path, where, f"names may not start with {_RESERVED_PREFIXES}")
    if name in names:
        raise _fail(path, where, f"duplicate variable name {name!r}")
    vtype = raw.get("type")
    causality = raw.get("causality")
    variability = raw.get("variability")
    for key, value, choices in (("type", vtype, TYPES), ("causality", causality, CAUSALITIES),
                                ("variability", variability, VARIABILITIES)):
        if value not in choices:
            raise _fail(path, where, f"`{key}` must be one of {choices}, not {value!r}")
    initial = raw.get("initial", _DEFAULT_INITIAL[causality])
    if (causality, variability, initial) not in _LEGAL:
        raise _fail(path, where, f"causality={causality}, variability={variability}, "
                                 f"initial={initial} is not a combination this framework supports")
    if vtype != "Real" and variability == "continuous":
        raise _fail(path, where, f"a {vtype} variable cannot be continuous")
    start = raw.get("start")
    needs_start = initial in ("exact", "approx") or causality == "input"
    if needs_start and start is None:
        raise _fail(path, where, "needs a `start` value")
    if not needs_start and start is not None:
        raise _fail(path, where, "a calculated variable must not have a `start` value")
    if start is not None:
        ok = {"Real": isinstance(start, (int, float)) and not isinstance(start, bool),
              "Integer": isinstance(start, int) and not isinstance(start, bool),
              "Boolean": isinstance(start, bool)}[vtype]
        if not ok:
            raise _fail(path, where, f"`start` {start!r} does not fit type {vtype}")
        if vtype == "Real":
            start = float(start)
    unit = raw.get("unit")
    if unit is not None:
        if vtype != "Real":
            raise _fail(path, where, "only Real variables carry a unit")
        if unit not in UNITS:
            raise _fail(path, where, f"unknown unit {unit!r}; known: {sorted(UNITS)}")
    description = raw.get("description", "")
    if not isinstance(description, str) or not description.strip():
        raise _fail(path, where, "needs a `description`")
    check = raw.get("check", "finite")
    if check not in CHECKS:
        raise _fail(path, where, f"`check` must be one of {CHECKS}")
    if check != "finite" and vtype != "Real":
        raise _fail(path, where, "`check` applies to Real variables only")
    bounds: dict[str, float | None] = {}
    for key in ("min", "max"):
        value = raw.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise _fail(path, where, f"`{key}` must be a number")
        bounds[key] = None if value is None else float(value)
    if bounds["min"] is not None and bounds["max"] is not None and bounds["min"] > bounds["max"]:
        raise _fail(path, where, "`min` is larger than `max`")
    depends_on = raw.get("depends_on", [])
    if not isinstance(depends_on, list) or not all(isinstance(d, str) for d in depends_on):
        raise _fail(path, where, "`depends_on` must be a list of input names")
    if depends_on and causality != "output":
        raise _fail(path, where, "only outputs declare `depends_on`")
    items = raw.get("items", [])
    if items:
        if vtype != "Integer" or not isinstance(items, list) \
                or not all(isinstance(i, str) and _IDENT.match(i) for i in items):
            raise _fail(path, where, "`items` (FMI 3.0 enumeration items, value = position) "
                                     "must be a list of identifiers on an Integer variable")
        if bounds["min"] != 0.0 or bounds["max"] != float(len(items) - 1):
            raise _fail(path, where, f"`items` has {len(items)} entries: `min` must be 0 and "
                                     f"`max` {len(items) - 1}")
    return Variable(name=name, type=vtype, causality=causality, variability=variability,
                    initial=initial, start=start, unit=unit,
                    description=" ".join(description.split()),
                    check=check, min=bounds["min"], max=bounds["max"],
                    depends_on=tuple(depends_on), value_reference=index,
                    items=tuple(items))


def _variable3(path: Path, index: int, raw: dict[str, Any], names: set[str],
               earlier: dict[str, Variable]) -> Variable:
    """One variable of an FMI 3.0-only table: the checks of _variable for the stored types,
    and the FMI 3.0 types, arrays, structural parameters and clocks."""
    where = f"variable {index} ({raw.get('name', '?')!s})"
    extra = {"dimensions", "clocks", "interval", "interval_variability"}
    vtype = raw.get("type")
    if vtype not in TYPES3:
        raise _fail(path, where, f"`type` must be one of {TYPES3}, not {vtype!r}")
    causality = raw.get("causality")
    stored = _TYPE3_STORED.get(vtype, vtype)
    base = {k: v for k, v in raw.items() if k not in extra}
    base["type"] = "Real" if stored not in TYPES else stored
    if vtype == "Enumeration" and not raw.get("items"):
        raise _fail(path, where, "an Enumeration needs `items`")
    if vtype != "Enumeration" and raw.get("items"):
        raise _fail(path, where, "only an Enumeration has `items`")
    start = raw.get("start")
    dims = raw.get("dimensions", [])
    if not isinstance(dims, list) or len(dims) > MAX_DIMENSIONS or not all(
            (isinstance(d, int) and not isinstance(d, bool) and d > 0) or isinstance(d, str)
            for d in dims) or sum(isinstance(d, str) for d in dims) > MAX_STRUCTURAL_DIMENSIONS:
        raise _fail(path, where, f"`dimensions` lists at most {MAX_DIMENSIONS} sizes > 0 or "
                                 f"names of structuralParameters (at most "
                                 f"{MAX_STRUCTURAL_DIMENSIONS} of those)")
    capacity = 1
    if dims:
        if vtype not in ("Float32", "Float64") and vtype not in INTEGER_RANGES \
                and vtype not in ("Int32", "Boolean"):
            raise _fail(path, where, "arrays of numbers and Booleans only")
        for d in dims:
            if isinstance(d, str):
                size = earlier.get(d)
                if size is None or size.causality != "structuralParameter" or size.max is None:
                    raise _fail(path, where, f"dimension {d!r} must name an earlier "
                                             f"structuralParameter with a `max`")
                capacity *= int(size.max)
            else:
                capacity *= d
    if causality == "structuralParameter":
        if vtype != "UInt64" or raw.get("min") is None or raw.get("max") is None or dims:
            raise _fail(path, where, "a structuralParameter is a scalar UInt64 with `min` and "
                                     "`max` (its max is the capacity of the arrays it sizes)")
        base["causality"] = "parameter"
    if vtype == "Clock":
        if causality not in INTERVAL_VARIABILITIES or raw.get("variability") != "discrete" \
                or start is not None or dims:
            raise _fail(path, where, "a Clock is a discrete input or output, without `start`")
        if raw.get("interval_variability") != INTERVAL_VARIABILITIES[causality]:
            raise _fail(path, where, f"a {causality} Clock has interval_variability = "
                                     f"{INTERVAL_VARIABILITIES[causality]!r}")
        interval = raw.get("interval")
        if causality == "input" and (isinstance(interval, bool)
                                     or not isinstance(interval, (int, float))
                                     or not interval > 0):
            raise _fail(path, where, "an input Clock needs its `interval` > 0")
        if causality == "output" and interval is not None:
            raise _fail(path, where, "an output Clock has no `interval`")
        base["type"] = "Boolean"
        base["initial"] = None if causality == "input" else "calculated"
    elif "interval" in raw or "interval_variability" in raw:
        raise _fail(path, where, "only a Clock has `interval` and `interval_variability`")
    clocks = raw.get("clocks", [])
    if not isinstance(clocks, list) or len(clocks) > 1:
        raise _fail(path, where, "`clocks` must name one Clock")
    for c in clocks:
        clock = earlier.get(c)
        if clock is None or clock.type != "Clock" or causality not in ("input", "output") \
                or raw.get("variability") != "discrete" \
                or (causality == "input" and clock.causality != "input"):
            raise _fail(path, where, f"`clocks` must name an earlier Clock {c!r} (clocked "
                                     f"discrete inputs of input clocks, and outputs)")
    # the checks of the stored form, on a scalar stand-in for arrays, Strings and Binaries
    probe = dict(base)
    if vtype == "Clock" and causality == "input":
        probe["start"] = False
    elif start is not None and stored not in ("Real", "Integer", "Boolean"):
        probe["start"] = 0.0
    elif isinstance(start, list):
        probe["start"] = start[0] if start else None
    if (stored in INTEGER_RANGES and stored != "Integer") or causality == "structuralParameter":
        probe.pop("min", None)   # checked below, as integers of the type's range
        probe.pop("max", None)
    v = _variable(path, index, probe, names)
    if causality == "structuralParameter" or stored in INTEGER_RANGES:
        v = _with(v, min=None if raw.get("min") is None else float(raw["min"]),
                  max=None if raw.get("max") is None else float(raw["max"]))
    start = _start3(path, where, vtype, start, dims, capacity, v)
    if vtype in INTEGER_RANGES or vtype == "Int32":
        lo, hi = INTEGER_RANGES["Integer" if vtype == "Int32" else vtype]
        for key in ("min", "max"):
            bound = raw.get(key)
            if bound is not None and not (isinstance(bound, int) and lo <= bound <= hi):
                raise _fail(path, where, f"`{key}` must be an integer in [{lo}, {hi}]")
    return _with(v, type=stored, causality=causality, start=start, dimensions=tuple(dims),
                 clocks=tuple(clocks), capacity=capacity,
                 interval_variability=raw.get("interval_variability"),
                 interval=None if raw.get("interval") is None else float(raw["interval"]))


def _with(v: Variable, **changes: Any) -> Variable:
    return replace(v, **changes)


def _start3(path: Path, where: str, vtype: str, start: Any, dims: list[int | str],
            capacity: int, v: Variable) -> Any:
    """The start value of an FMI 3.0-only variable in its stored form: a tuple for a fixed
    array (one value per element, or one for all), a str for a String, bytes for a Binary
    (written as hex digits in the table)."""
    if start is None:
        return None
    values = start if isinstance(start, list) else [start]
    if dims:
        if any(isinstance(d, str) for d in dims) and len(values) != 1:
            raise _fail(path, where, "an array sized by a structural parameter has one start "
                                     "value (for every element)")
        if all(isinstance(d, int) for d in dims) and len(values) not in (1, capacity):
            raise _fail(path, where, f"`start` needs 1 or {capacity} values (row-major)")
    elif isinstance(start, list):
        raise _fail(path, where, "a scalar has one `start` value")
    out: list[Any] = []
    for value in values:
        if vtype == "String":
            if not isinstance(value, str) or len(value.encode("utf-8")) >= STRING_CAPACITY:
                raise _fail(path, where, f"a String start is text of < {STRING_CAPACITY} bytes")
            out.append(value)
        elif vtype == "Binary":
            try:
                data = bytes.fromhex(value) if isinstance(value, str) else None
            except ValueError:
                data = None
            if data is None or len(data) > BINARY_CAPACITY:
                raise _fail(path, where, f"a Binary start is hex digits (<= {BINARY_CAPACITY} "
                                         f"bytes)")
            out.append(data)
        elif vtype in ("Float32", "Float64"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise _fail(path, where, f"`start` {value!r} does not fit type {vtype}")
            out.append(float(value))
        elif vtype == "Boolean":
            if not isinstance(value, bool):
                raise _fail(path, where, f"`start` {value!r} does not fit type {vtype}")
            out.append(value)
        else:
            lo, hi = INTEGER_RANGES["Integer" if vtype in ("Int32", "Enumeration") else vtype]
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi \
                    or (v.min is not None and value < v.min) \
                    or (v.max is not None and value > v.max):
                raise _fail(path, where, f"`start` {value!r} does not fit type {vtype} and its "
                                         f"range")
            out.append(value)
    return tuple(out) if dims else out[0]


def _state_derivatives(path: Path, raw: Any, variables: list[Variable]) -> list[Variable]:
    """The der(x) variables of the continuous states listed in [model_exchange] states."""
    if not isinstance(raw, list) or not all(isinstance(n, str) for n in raw):
        raise _fail(path, "[model_exchange]", "`states` must be a list of variable names")
    by_name = {v.name: v for v in variables}
    derivatives = []
    for name in raw:
        state = by_name.get(name)
        if state is None or state.type != "Real" or state.variability != "continuous" \
                or state.causality not in ("output", "local"):
            raise _fail(path, "[model_exchange]", f"state {name!r} must be a continuous Real "
                                                  f"output or local variable of the table")
        if state.unit is not None and state.unit not in _PER_SECOND:
            raise _fail(path, "[model_exchange]", f"no unit for der({name}) of a state in "
                                                  f"{state.unit!r}; known: {sorted(_PER_SECOND)}")
        derivatives.append(Variable(
            name=f"der({name})", type="Real", causality="local", variability="continuous",
            initial="calculated", start=None,
            unit=None if state.unit is None else _PER_SECOND[state.unit],
            description=f"Time derivative of {name} (Model Exchange: fmi2GetDerivatives)",
            check="finite", min=None, max=None, depends_on=(),
            value_reference=len(variables) + len(derivatives) + 1, derivative_of=name))
    if len(set(raw)) != len(raw):
        raise _fail(path, "[model_exchange]", "`states` lists a variable twice")
    return derivatives


def _event_indicators(path: Path, raw: Any, variables: list[Variable]) -> tuple[str, ...]:
    """[model_exchange] event_indicators: the names of the variables that are the event
    indicators, in the order of fmi2/fmi3GetEventIndicators (FMI 3.0 <EventIndicator>
    elements name them; FMI 2.0 counts them). Each is a continuous Real output or local
    variable the model calculates (model_calculate)."""
    if not isinstance(raw, list) or not all(isinstance(n, str) for n in raw):
        raise _fail(path, "[model_exchange]", f"`event_indicators` must be a list of variable "
                                              f"names, not {raw!r}")
    by_name = {v.name: v for v in variables}
    for name in raw:
        v = by_name.get(name)
        if v is None or v.type != "Real" or v.variability != "continuous" \
                or v.causality not in ("output", "local") or v.initial != "calculated":
            raise _fail(path, "[model_exchange]", f"event indicator {name!r} must be a "
                                                  f"calculated continuous Real output or local "
                                                  f"variable of the table")
    if len(set(raw)) != len(raw):
        raise _fail(path, "[model_exchange]", "`event_indicators` lists a variable twice")
    return tuple(raw)


# FMI 3.0-only keys: one line each, left out of the FMI 2.0 GUID's hash so that adding them
# leaves the FMI 2.0 FMU unchanged.
_FMI3_ONLY_LINE = re.compile(rb"^items[ \t]*=[^\n]*\n", re.MULTILINE)


def _fmi2_bytes(path: Path, data: bytes, doc: dict[str, Any]) -> bytes:
    """The table without its FMI 3.0-only lines (checked to be exactly those keys)."""
    stripped = _FMI3_ONLY_LINE.sub(b"", data)
    expected = {**doc, "variables": [{k: v for k, v in raw.items() if k != "items"}
                                     for raw in doc.get("variables", [])]}
    try:
        same = tomllib.loads(stripped.decode("utf-8")) == expected
    except tomllib.TOMLDecodeError:
        same = False
    if not same:
        raise _fail(path, "items", "write each `items = [...]` on one line of its own")
    return stripped


def load_interface(path: Path) -> ModelInterface:
    """Read and check one interface table; raise InterfaceError naming file and place."""
    data = path.read_bytes()
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InterfaceError(f"{path}: {exc}") from None
    fmi2_data = _fmi2_bytes(path, data, doc)
    tables = {"model", "default_experiment", "variables", "build", "model_exchange",
              "capabilities"}
    extra = sorted(set(doc) - tables)
    if extra:
        raise _fail(path, "top level", f"unknown table(s) {extra}; allowed: "
                                       f"{', '.join(sorted(tables))}")
    caps = dict(doc.get("capabilities", {}))
    co_simulation = caps.pop("co_simulation", True)
    model_exchange = caps.pop("model_exchange", True)
    for key in caps:
        if key not in CAPABILITIES:
            raise _fail(path, "[capabilities]", f"unknown key {key!r}; allowed: co_simulation, "
                                                f"{', '.join(CAPABILITIES)}")
    for key, value in (("co_simulation", co_simulation), ("model_exchange", model_exchange),
                       *caps.items()):
        if not isinstance(value, bool):
            raise _fail(path, "[capabilities]", f"`{key}` must be true or false")
    model = doc.get("model", {})
    name = model.get("name")
    if not isinstance(name, str) or not _IDENT.match(name):
        raise _fail(path, "[model]", "`name` must be a C identifier")
    if path.stem != name:
        raise _fail(path, "[model]", f"`name` {name!r} must match the file name {path.stem!r}")
    exp = doc.get("default_experiment", {})
    try:
        experiment = DefaultExperiment(start=float(exp.get("start", 0.0)),
                                       stop=float(exp["stop"]), step=float(exp["step"]),
                                       tolerance=(float(exp["tolerance"])
                                                  if "tolerance" in exp else None))
    except (KeyError, TypeError, ValueError) as exc:
        raise _fail(path, "[default_experiment]", f"needs numeric stop and step ({exc})") from None
    fmi_version = model.get("fmi_version", 2)
    if fmi_version not in (2, 3):
        raise _fail(path, "[model]", "`fmi_version` is 2 (both versions, the default) or 3 "
                                     "(an FMI 3.0-only table)")
    if fmi_version == 2 and not model_exchange:
        raise _fail(path, "[capabilities]", "`model_exchange = false` needs fmi_version = 3")
    if not (model_exchange or co_simulation):
        raise _fail(path, "[capabilities]", "an FMU needs an interface")
    names: set[str] = set()
    variables: list[Variable] = []
    for index, raw in enumerate(doc.get("variables", []), start=1):
        var = _variable(path, index, raw, names, fmi_version == 3,
                        {v.name: v for v in variables})
        names.add(var.name)
        variables.append(var)
    by_name = {v.name: v for v in variables}
    for v in variables:
        for dep in v.depends_on:
            if dep not in by_name or by_name[dep].causality != "input":
                raise _fail(path, f"variable {v.value_reference} ({v.name})",
                            f"`depends_on` names {dep!r}, which is not an input")
    if not variables:
        raise _fail(path, "[[variables]]", "an FMU needs variables")
    me = doc.get("model_exchange", {})
    unknown = sorted(set(me) - {"states", "dependencies", "event_indicators"})
    if unknown:
        raise _fail(path, "[model_exchange]", f"unknown key(s) {unknown}; allowed: "
                                              f"dependencies, event_indicators, states")
    event_indicators = _event_indicators(path, me.get("event_indicators", []), variables)
    derivatives = _state_derivatives(path, me.get("states", []), variables)
    dependencies = me.get("dependencies")
    if derivatives and not isinstance(dependencies, str):
        raise _fail(path, "[model_exchange]", "an FMU with states needs `dependencies`, the "
                                              "file of its generated dependency lists")
    provides = model.get("provides_directional_derivative", False)
    if not isinstance(provides, bool):
        raise _fail(path, "[model]", "`provides_directional_derivative` must be true or false")
    build = doc.get("build", {})
    summary = " ".join(str(model.get("description", "")).split())
    return ModelInterface(name=name, description=summary,
                          version=str(model.get("version", "1.0.0")), experiment=experiment,
                          variables=(*variables, *derivatives), source=path,
                          sha256=hashlib.sha256(fmi2_data).hexdigest(),
                          sha256_fmi3=hashlib.sha256(data).hexdigest(),
                          states=tuple(v.derivative_of for v in derivatives
                                       if v.derivative_of is not None),
                          dependencies=dependencies if derivatives else None,
                          provides_directional_derivative=provides,
                          event_indicators=event_indicators,
                          capabilities=tuple((k, v) for k, v in caps.items()
                                             if v != CAPABILITIES[k]),
                          co_simulation=co_simulation,
                          fmi_version=fmi_version, model_exchange=model_exchange,
                          folders=(*build.get("uses", []),
                                   build.get("directory", _snake(name))))
