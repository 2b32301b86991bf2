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
from dataclasses import dataclass, field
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

    @property
    def c_name(self) -> str:
        """The field of the C struct ModelVariables: der(x) is der_x."""
        return self.name if self.derivative_of is None else f"der_{self.derivative_of}"

    @property
    def c_type(self) -> str:
        return {"Real": "FmuReal", "Integer": "FmuInteger", "Boolean": "FmuBoolean"}[self.type]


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


def _variable(path: Path, index: int, raw: dict[str, Any], names: set[str]) -> Variable:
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
    for key in caps:
        if key not in CAPABILITIES:
            raise _fail(path, "[capabilities]", f"unknown key {key!r}; allowed: co_simulation, "
                                                f"{', '.join(CAPABILITIES)}")
    for key, value in (("co_simulation", co_simulation), *caps.items()):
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
    names: set[str] = set()
    variables: list[Variable] = []
    for index, raw in enumerate(doc.get("variables", []), start=1):
        var = _variable(path, index, raw, names)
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
                          folders=(*build.get("uses", []),
                                   build.get("directory", _snake(name))))
