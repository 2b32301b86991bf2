"""The version-free description of an FMU: what its modelDescription.xml says, in the terms the
master uses whatever the FMI version (variables with causality, variability, type, unit and
declared range; capability flags; the default experiment; direct dependencies of outputs).

``read_model`` reads it with fmpy's parser (``fmpy.read_model_description``, one parser and
one ``ModelDescription`` class for every FMI version) and refuses what the master cannot run:
no FMU, an FMI version no version module serves (``VERSIONS``), Model Exchange only (unless
asked for), no binary for this platform, FMI 3.0 clocks that are not time-based periodic.
What fmpy does not keep (a <Clock>'s intervalDecimal and shiftDecimal, the clocks attribute of
clocked variables) is read from the XML with lxml.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrate.errors import close_matches
from orchestrate.fmi import archive
from orchestrate.fmi.names import BOOLEAN, ENUMERATION, INTEGER, REAL, STRING

VERSIONS = ("2.0", "3.0")
"""The FMI versions a version module serves (orchestrate.fmi.v2, orchestrate.fmi.v3)."""

# FMI 3.0 type -> the master's type: Float64 and Float32 travel as Real, Int32, Int8, UInt8,
# Int16 and UInt16 as Integer, Boolean as Boolean (the narrower ones and Boolean converted at
# their get and set, Variable.fmi_type), an Enumeration as Integer (its items' values on
# the Integer bus, got and set as Int64); UInt32, Int64, UInt64 and Binary keep their FMI 3.0
# names: the three integer types travel on a bus of their own, 64 bits wide (WIDE_RANGES),
# Binary is set as parameters and start values only
_TYPES_3 = {"Float64": REAL, "Float32": REAL, "Int32": INTEGER, "Int8": INTEGER,
            "UInt8": INTEGER, "Int16": INTEGER, "UInt16": INTEGER, "Boolean": BOOLEAN,
            "String": STRING, ENUMERATION: INTEGER}
_DEFAULT_3 = {REAL: "Float64", INTEGER: "Int32"}
INT_RANGES = {"Int8": (-128, 127), "UInt8": (0, 255), "Int16": (-32768, 32767),
              "UInt16": (0, 65535), "Int32": (-2**31, 2**31 - 1),
              ENUMERATION: (-2**31, 2**31 - 1)}
WIDE_RANGES = {"UInt32": (0, 2**32 - 1), "Int64": (-2**63, 2**63 - 1),
               "UInt64": (0, 2**64 - 1)}
"""FMI 3.0 integer types wider than the Integer bus (int32): recorded, connected and
stimulated on the wide bus (int64; a UInt64 as its 64 bits, orchestrate.run.plan), set
exactly as parameters and start values (their ranges kept as exact integers)."""
FLOAT32_MAX = 3.4028234663852886e38
MOVED_2 = frozenset({REAL, INTEGER, BOOLEAN})
MOVED_3 = frozenset({REAL, INTEGER, BOOLEAN, *WIDE_RANGES})
SETTABLE = frozenset({REAL, INTEGER, BOOLEAN, STRING, "Binary", *WIDE_RANGES})


class FmuFileError(Exception):
    """The file is missing or is no FMU the master can run."""

    def __init__(self, message: str, fix: str | None = None):
        super().__init__(message)
        self.message = message
        self.fix = fix


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU, as its modelDescription.xml states it."""

    name: str
    vr: int
    type: str            # Real, Integer, Boolean, String (2.0 Enumeration: Integer); FMI 3.0
    causality: str       # Float64, Int32: Real, Integer; other 3.0 types: their own names
    variability: str
    initial: str | None
    start: str | None
    unit: str | None
    description: str | None
    fmi_type: str | None = None   # FMI 3.0 Float32, Int8, UInt8, Int16, UInt16 (else None)
    array: str | None = None      # an element of this FMI 3.0 array variable ...
    element: int = 0              # ... at this flat (row-major) position
    clocks: tuple[str, ...] = ()  # FMI 3.0: the clocks the variable is clocked by (names)

    @property
    def settable_before_init(self) -> bool:
        """May a value be set before initialisation (in the instantiated state)?"""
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


@dataclass(frozen=True)
class Clock:
    """An FMI 3.0 clock (``<Clock>``): a time-based periodic one with its interval and shift
    [s] as the model description states them (intervalDecimal, shiftDecimal), or a
    triggered output clock (interval and shift 0: the FMU ticks it, the master reads it with
    fmi3GetClock in every Event Mode)."""

    name: str
    vr: int
    causality: str                 # input (the master activates it) or output
    interval_variability: str      # constant, fixed, tunable, or triggered (output only)
    interval: float
    shift: float = 0.0

    @property
    def triggered(self) -> bool:
        """A triggered output clock (the FMU ticks it; no schedule)?"""
        return self.interval_variability == "triggered"


@dataclass(frozen=True)
class Declared:
    """What a model description declares about the values of one variable."""

    type: str                              # Real, Integer, Boolean, String, Enumeration
    min: float | None = None
    max: float | None = None
    type_name: str | None = None           # the declared type (Enumeration: its name)
    items: tuple[tuple[str, int], ...] = ()   # Enumeration: (item name, value)


@dataclass(frozen=True)
class Capabilities:
    """The capability flags of the interface the master uses (Co-Simulation, or Model
    Exchange for trim and linearize), of any FMI version."""

    interface: str                         # "CoSimulation" or "ModelExchange"
    model_identifier: str
    can_handle_variable_step: bool = False
    can_get_and_set_state: bool = False
    once_per_process: bool = False
    needs_execution_tool: bool = False
    provides_directional_derivative: bool = False      # DIRECTIONAL[version] = "true"
    has_event_mode: bool = False                       # FMI 3.0 Co-Simulation
    might_return_early: bool = False                   # FMI 3.0 mightReturnEarlyFromDoStep


@dataclass(frozen=True)
class DefaultExperiment:
    start: float | None = None
    stop: float | None = None
    step: float | None = None
    tolerance: float | None = None


@dataclass
class FmuModel:
    """The static facts of one FMU file."""

    path: Path
    description: Any                      # the parsed XML (fmpy's ModelDescription)
    variables: dict[str, Variable]
    depends: dict[str, tuple[str, ...]]   # output -> inputs it depends on directly
    model_identifier: str
    guid: str
    once_per_process: bool
    fmi_version: str = "2.0"
    capabilities: Capabilities | None = None          # of the interface the master uses
    model_exchange: Capabilities | None = None        # None: no Model Exchange interface
    co_simulation: Capabilities | None = None         # None: no Co-Simulation interface
    default_experiment: DefaultExperiment | None = None
    declared: dict[str, Declared] = field(default_factory=dict)
    generation_tool: str | None = None
    states: tuple[tuple[str, str], ...] = ()          # (state, its derivative) names
    moved: frozenset[str] = MOVED_2      # the types the master records, connects, stimulates
    arrays: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """FMI 3.0 array variable -> its elements' names (a[1], a[2]; m[1,1], m[1,2], ...), which
    are the variables the master uses (its sizes: the dimensions' start values)."""
    structural: frozenset[str] = frozenset()   # parameters that size an array
    clocks: tuple[Clock, ...] = ()             # FMI 3.0 time-based periodic clocks

    @property
    def model_name(self) -> str:
        return str(self.description.modelName)

    @property
    def unit_definitions(self) -> list[Any]:
        """The units the FMU defines (fmpy's Unit, with BaseUnit)."""
        return list(self.description.unitDefinitions)

    def moves(self, var: Variable) -> bool:
        """Does the master record, connect and stimulate this variable?"""
        return var.type in self.moved

    def not_moved(self, var: Variable) -> str:
        """Why the master does not record, connect or stimulate var (for the message)."""
        if var.type == STRING:
            return "a String variable; String variables are never recorded or connected"
        moved = (", ".join(sorted(self.moved)) if self.fmi_version == "2.0"
                 else "Float64, Float32, Int32, Int8, UInt8, Int16, UInt16, UInt32, Int64, "
                      "UInt64 and Boolean")
        return (f"a {var.type} variable of an FMI {self.fmi_version} FMU; orchestrate records, "
                f"connects and stimulates {moved} variables of FMI {self.fmi_version} FMUs")

    def settable(self, var: Variable) -> bool:
        """May the scenario set var as a parameter or start value?"""
        return var.type in SETTABLE and var.name not in self.structural

    def of_causality(self, causality: str) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == causality]

    def feedthrough_inputs(self) -> set[str]:
        """Inputs some output depends on directly."""
        return {name for deps in self.depends.values() for name in deps}


def structural_range(model: FmuModel, name: str) -> tuple[int, int]:
    """The sizes a structural parameter may take: its declared min (at least 1) and max
    (read from the XML: fmpy keeps no min and max of a UInt64)."""
    attributes = _variable_attributes(model.path).get(name, {})
    low = max(1, int(attributes["min"])) if "min" in attributes else 1
    high = int(attributes["max"]) if "max" in attributes else 2**64 - 1
    return low, high


def integer_range(var: Variable) -> tuple[int, int] | None:
    """The values an integer variable's type holds (Integer of FMI 2.0: Int32; Enumeration:
    Int32; FMI 3.0 Int8 ... UInt64); None for a variable of another type."""
    if var.type == INTEGER:
        return INT_RANGES[var.fmi_type or "Int32"]
    return WIDE_RANGES.get(var.type)


def type_label(var: Variable) -> str:
    """The variable's type as a message names it: Float32, Int8, UInt64, ...; Real and
    Integer as Float64 and Int32."""
    return var.fmi_type or {REAL: "Float64", INTEGER: "Int32"}.get(var.type, var.type)


def holds(target: Variable, source: Variable) -> bool:
    """Can target hold every value of source (a connection loses nothing)? Integers of any
    width: the target's type holds the source type's range (Int32 -> Int64, UInt32 -> Int64,
    UInt8 -> UInt64; not UInt64 -> Int64, Int64 -> Int32); otherwise the types are equal
    (Real, Boolean) and Float32 holds no Float64."""
    source_range, target_range = integer_range(source), integer_range(target)
    if source_range is not None and target_range is not None:
        return target_range[0] <= source_range[0] and source_range[1] <= target_range[1]
    if source.type != target.type:
        return False
    if source.type == REAL:
        return target.fmi_type is None or source.fmi_type == target.fmi_type
    return True


def _fmi_type(mv: object, version: str) -> str | None:
    kind = str(getattr(mv, "type", ""))
    if version == "2.0" or kind not in _TYPES_3 or _DEFAULT_3.get(_TYPES_3[kind]) == kind:
        return None
    return kind if _TYPES_3[kind] in (REAL, INTEGER) else None


def _type_name(mv: object, version: str) -> str:
    kind = str(getattr(mv, "type", ""))
    if version != "2.0":
        return _TYPES_3.get(kind, kind)
    return INTEGER if kind == ENUMERATION else kind


def _unit(mv: object) -> str | None:
    unit = getattr(mv, "unit", None)
    declared = getattr(mv, "declaredType", None)
    if not unit and declared is not None:
        unit = getattr(declared, "unit", None)
    return str(unit) if unit else None


def _number(text: object) -> float | None:
    if text is None or text == "":
        return None
    try:
        return float(str(text))
    except ValueError:
        return None


def _integer(text: object) -> int | None:
    try:
        return None if text is None or text == "" else int(str(text))
    except ValueError:
        return None


def _declared(md: Any) -> dict[str, Declared]:
    """Name -> declared type, range and Enumeration items of every variable (FMI 3.0 Int8 ...
    UInt16 and Float32: the type's own range where none is declared)."""
    out: dict[str, Declared] = {}
    for mv in md.modelVariables:
        kind = fmi_type = str(mv.type)
        if md.fmiVersion != "2.0" and kind != ENUMERATION:
            kind = _TYPES_3.get(kind, kind)
        dtype = getattr(mv, "declaredType", None)
        lo = _number(getattr(mv, "min", None))
        hi = _number(getattr(mv, "max", None))
        if dtype is not None:
            lo = _number(getattr(dtype, "min", None)) if lo is None else lo
            hi = _number(getattr(dtype, "max", None)) if hi is None else hi
        if md.fmiVersion != "2.0" and fmi_type in INT_RANGES:
            lo = float(INT_RANGES[fmi_type][0]) if lo is None else lo
            hi = float(INT_RANGES[fmi_type][1]) if hi is None else hi
        elif md.fmiVersion != "2.0" and fmi_type in WIDE_RANGES:   # exact, not as floats
            declared_lo, declared_hi = (_integer(getattr(mv, "min", None)),
                                        _integer(getattr(mv, "max", None)))
            lo = WIDE_RANGES[fmi_type][0] if declared_lo is None else declared_lo
            hi = WIDE_RANGES[fmi_type][1] if declared_hi is None else declared_hi
        elif md.fmiVersion != "2.0" and fmi_type == "Float32":
            lo = -FLOAT32_MAX if lo is None else lo
            hi = FLOAT32_MAX if hi is None else hi
        items: tuple[tuple[str, int], ...] = ()
        if kind == ENUMERATION and dtype is not None:
            items = tuple((str(item.name), int(item.value)) for item in dtype.items)
        out[str(mv.name)] = Declared(kind, lo, hi, None if dtype is None else str(dtype.name),
                                     items)
    return out


DIRECTIONAL = {"2.0": "providesDirectionalDerivative", "3.0": "providesDirectionalDerivatives"}
"""The attribute of an interface element that says it provides directional derivatives."""


def _interface_attributes(path: Path) -> dict[str, dict[str, str]]:
    """The attributes of <ModelExchange> and <CoSimulation> as written (fmpy drops FMI 3.0's
    providesDirectionalDerivatives, which its 2.0 field name does not match)."""
    from lxml import etree

    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("modelDescription.xml"))
    return {str(e.tag): {str(k): str(v) for k, v in e.attrib.items()} for e in root
            if e.tag in ("ModelExchange", "CoSimulation")}


def _capabilities(kind: Any, interface: str, written: dict[str, str] | None = None
                  ) -> Capabilities | None:
    """The flags of an interface; written: its attributes as in the file (FMI 3.0)."""
    if kind is None:
        return None
    directional = (bool(kind.providesDirectionalDerivative) if written is None
                   else written.get(DIRECTIONAL["3.0"]) in ("true", "1"))
    return Capabilities(
        interface=interface, model_identifier=str(kind.modelIdentifier),
        can_handle_variable_step=bool(getattr(kind, "canHandleVariableCommunicationStepSize",
                                              False)),
        can_get_and_set_state=bool(kind.canGetAndSetFMUstate),
        once_per_process=bool(kind.canBeInstantiatedOnlyOncePerProcess),
        needs_execution_tool=bool(kind.needsExecutionTool),
        provides_directional_derivative=directional,
        has_event_mode=bool(getattr(kind, "hasEventMode", False)),
        might_return_early=bool(getattr(kind, "mightReturnEarlyFromDoStep", False)))


def _default_experiment(md: Any) -> DefaultExperiment | None:
    exp = md.defaultExperiment
    if exp is None:
        return None
    return DefaultExperiment(_number(exp.startTime), _number(exp.stopTime),
                             _number(exp.stepSize), _number(exp.tolerance))


def _states(md: Any) -> tuple[tuple[str, str], ...]:
    pairs: list[tuple[str, str]] = []
    for unknown in md.derivatives:
        der = unknown.variable
        state = getattr(der, "derivative", None)
        if der is not None and state is not None:
            pairs.append((str(state.name), str(der.name)))
    return tuple(pairs)


def _shape(mv: Any, sizes: Mapping[str, int]) -> tuple[int, ...]:
    """An array's sizes: each dimension's fixed start, or its structural parameter's value
    (the one in sizes, else its start value)."""
    shape: list[int] = []
    for d in mv.dimensions:
        if d.variable is None:
            shape.append(int(d.start))
        else:
            shape.append(int(sizes.get(str(d.variable.name), int(d.variable.start))))
    return tuple(shape)


def _elements(array: Variable, shape: tuple[int, ...]) -> list[Variable]:
    """The elements of an array variable, row-major, named a[i] or a[i,j] (from 1), each
    with its start value when the array has one per element (or one for all)."""
    import itertools
    from dataclasses import replace

    starts = (array.start or "").split()
    size = 1
    for n in shape:
        size *= n
    out: list[Variable] = []
    for flat, index in enumerate(itertools.product(*(range(1, n + 1) for n in shape))):
        start = (starts[flat] if len(starts) == size else starts[0] if len(starts) == 1
                 else None)
        out.append(replace(array, name=f"{array.name}[{','.join(map(str, index))}]",
                           start=start, array=array.name, element=flat))
    return out


_PERIODIC = ("constant", "fixed", "tunable")


def _variable_attributes(path: Path) -> dict[str, dict[str, str]]:
    """Name -> the attributes of every variable of the FMU's modelDescription.xml (fmpy does
    not keep a <Clock>'s intervalDecimal and shiftDecimal, nor the clocks attribute); the
    element's name under the key "tag"."""
    from lxml import etree

    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("modelDescription.xml"))
    variables = root.find("ModelVariables")
    if variables is None:
        return {}
    return {str(e.get("name")): {"tag": str(e.tag), **{str(k): str(v)
                                                      for k, v in e.attrib.items()}}
            for e in variables if isinstance(e.tag, str)}


def _clocked_by(attributes: dict[str, dict[str, str]]) -> dict[str, tuple[str, ...]]:
    """Variable -> the names of the clocks its clocks attribute names (by value reference)."""
    names = {a.get("valueReference"): name for name, a in attributes.items()
             if a["tag"] == "Clock"}
    return {name: tuple(names.get(vr, vr) for vr in a["clocks"].split())
            for name, a in attributes.items() if a.get("clocks")}


def _clocks(md: Any, attributes: dict[str, dict[str, str]]) -> tuple[Clock, ...]:
    """The FMU's clocks; FmuFileError for one the master cannot handle (docs/scenario.md,
    "FMI 3.0", clocks): neither time-based periodic nor a triggered output clock, no
    intervalDecimal, no event mode."""
    if md.fmiVersion == "2.0" or not any(str(mv.type) == "Clock" for mv in md.modelVariables):
        return ()
    fix = ("export the FMU with time-based periodic input clocks (intervalVariability "
           "constant, fixed or tunable, with intervalDecimal) and triggered output clocks, or "
           "run it in an importer that supports its clocks")
    cs = md.coSimulation
    if cs is None or not getattr(cs, "hasEventMode", False):
        raise FmuFileError("declares clocks but no event mode (hasEventMode); orchestrate "
                           "activates clocks in Event Mode", "export the FMU with event mode")
    out: list[Clock] = []
    for name, a in attributes.items():
        if a["tag"] != "Clock":
            continue
        kind = a.get("intervalVariability", "")
        causality = a.get("causality", "local")
        if kind == "triggered" and causality == "output":   # the FMU ticks it
            out.append(Clock(name, int(a.get("valueReference", "0")), causality, kind, 0.0))
            continue
        if kind == "triggered":
            raise FmuFileError(f"declares the {causality} clock {name} with "
                               f"intervalVariability \"triggered\"; orchestrate activates "
                               f"time-based periodic input clocks only (constant, fixed, "
                               f"tunable) and reads triggered output clocks: a triggered "
                               f"{causality} clock is not supported", fix)
        if kind not in _PERIODIC:
            raise FmuFileError(f"declares the clock {name} with intervalVariability "
                               f"\"{kind}\"; orchestrate activates time-based periodic clocks "
                               f"only (constant, fixed, tunable): triggered, changing and "
                               f"countdown clocks are not supported", fix)
        interval = _number(a.get("intervalDecimal"))
        shift = _number(a.get("shiftDecimal")) or 0.0
        if interval is None or interval <= 0.0 or shift < 0.0:
            raise FmuFileError(f"declares the periodic clock {name} without a positive "
                               f"intervalDecimal (and shiftDecimal >= 0); orchestrate needs "
                               f"the clock's ticks before the run", fix)
        out.append(Clock(name, int(a.get("valueReference", "0")), causality, kind, interval,
                         shift))
    return tuple(out)


def read_model(path: Path, cosimulation: bool = True,
               sizes: Mapping[str, int] | None = None) -> FmuModel:
    """Read an FMU's model description; FmuFileError when it is missing or no co-simulation
    FMU of a version in VERSIONS for this platform (cosimulation=False: Model Exchange also
    does, for orchestrate trim and linearize). sizes: structural parameter -> the value the
    master sets (in Configuration Mode), which sizes the arrays it dimensions instead of its
    start value."""
    import fmpy  # the parser; loaded when the first FMU is read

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
    if md.fmiVersion not in VERSIONS:
        raise FmuFileError(f"is an FMI {md.fmiVersion} FMU; the orchestrator runs FMI "
                           f"{', '.join(VERSIONS)}",
                           f"use an FMI {VERSIONS[-1]} co-simulation FMU")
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
    has_clocks = md.fmiVersion != "2.0" and any(str(mv.type) == "Clock"
                                                for mv in md.modelVariables)
    attributes = _variable_attributes(path) if has_clocks else {}
    clocks = _clocks(md, attributes)
    clocked = _clocked_by(attributes)
    variables: dict[str, Variable] = {}
    arrays: dict[str, tuple[str, ...]] = {}
    declared = _declared(md)
    for mv in md.modelVariables:
        if str(mv.type) == "Clock":     # activated by the master, not moved (FmuModel.clocks)
            continue
        one = Variable(
            name=mv.name, vr=int(mv.valueReference), type=_type_name(mv, md.fmiVersion),
            causality=str(mv.causality), variability=str(mv.variability),
            initial=mv.initial, start=None if mv.start is None else str(mv.start),
            unit=_unit(mv), description=mv.description,
            fmi_type=_fmi_type(mv, md.fmiVersion), clocks=clocked.get(str(mv.name), ()))
        if not getattr(mv, "dimensions", None):
            variables[mv.name] = one
            continue
        elements = _elements(one, _shape(mv, sizes or {}))
        arrays[mv.name] = tuple(e.name for e in elements)
        for e in elements:
            variables[e.name] = e
            declared[e.name] = declared[mv.name]
    structural = frozenset(str(d.variable.name) for mv in md.modelVariables
                           for d in getattr(mv, "dimensions", None) or ()
                           if d.variable is not None)

    def names(refs: object) -> tuple[str, ...]:   # an array stands for its elements
        return tuple(n for v in refs for n in arrays.get(v, (v,)))  # type: ignore[attr-defined]

    inputs = tuple(v.name for v in variables.values() if v.causality == "input")
    depends: dict[str, tuple[str, ...]] = {v.name: inputs for v in variables.values()
                                           if v.causality == "output"}
    for unknown in md.outputs:
        if unknown.variable is None or str(unknown.variable.type) == "Clock":
            continue
        if unknown.dependencies is not None:  # absent attribute: depends on every input
            deps = names([d.name for d in unknown.dependencies
                          if d.causality == "input" and str(d.type) != "Clock"])
            for output in names([unknown.variable.name]):
                depends[output] = deps
    written = _interface_attributes(path) if md.fmiVersion != "2.0" else None
    cs = _capabilities(md.coSimulation, "CoSimulation",
                       None if written is None else written.get("CoSimulation", {}))
    me = _capabilities(md.modelExchange, "ModelExchange",
                       None if written is None else written.get("ModelExchange", {}))
    used = cs or me
    assert used is not None
    return FmuModel(path=path, description=md, variables=variables, depends=depends,
                    model_identifier=used.model_identifier, guid=md.guid,
                    once_per_process=used.once_per_process, fmi_version=str(md.fmiVersion),
                    capabilities=used, model_exchange=me, co_simulation=cs,
                    default_experiment=_default_experiment(md), declared=declared,
                    generation_tool=md.generationTool, states=_states(md),
                    moved=MOVED_2 if md.fmiVersion == "2.0" else MOVED_3,
                    arrays=arrays, structural=structural, clocks=clocks)


def variable_hint(word: str, model: FmuModel, preferred: Sequence[str], what: str) -> str:
    """The fix for an unknown variable name: "did you mean 'x'? <what>: a, b" (the names
    preferred first, then any variable of the model)."""
    hint = close_matches(word, preferred) or close_matches(word, list(model.variables))
    return (hint + " " if hint else "") + f"{what}: " + (", ".join(preferred) or "none")
