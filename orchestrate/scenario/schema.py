"""The scenario file's schema (pydantic): every key, its type, range and description, and
the scenario's own part of the error messages (stimulus and value tags). Reading the file is
:mod:`orchestrate.scenario.source`, the shared error translation
:mod:`orchestrate.scenario.schema_errors`, and picking YAML or SSP :mod:`orchestrate.scenario.load`.

The schema checks structure, types and ranges. Checks that need the FMUs (variables,
causality, units, the connection graph) are made by :mod:`orchestrate.run.system`, which reports
its findings at the positions the source recorded. docs/scenario.md documents every key.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
)
from pydantic.fields import FieldInfo

from orchestrate.errors import Location, UserError, close_matches
from orchestrate.scenario.schema_errors import (
    SCALAR_TAGS,
    ErrorDict,
    FileSchema,
    Loc,
    Strict,
    dotted,
    shown_input,
)
from orchestrate.scenario.source import Source
from orchestrate.scenario.stimuli import STIMULUS_TYPES, Stimulus

# ---- schema ---------------------------------------------------------------------------------

INSTANCE_NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"
CONNECTION_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\.(\S+)\s*->\s*"
                           r"([A-Za-z_][A-Za-z0-9_]*)\.(\S+)\s*$")

ScalarValue = StrictBool | StrictInt | StrictFloat | StrictStr


class HexValue(Strict):
    """The bytes of an FMI 3.0 Binary value, written as hex digits."""

    hex: StrictStr = Field(description="the bytes as hex digits, two per byte (e.g. 00ff)")


EntryValue = ScalarValue | list[ScalarValue] | HexValue
"""A value under parameters: or start:: a scalar, a list (an FMI 3.0 array, every element),
or {hex: ...} (an FMI 3.0 Binary)."""


class FmuEntry(Strict):
    path: str = Field(description="path of the .fmu file, relative to the scenario file")
    parameters: dict[str, EntryValue] = Field(
        default_factory=dict,
        description="values of variables with causality parameter, set before initialisation "
                    "(Real: number, Integer: integer, Boolean: true/false, String: text; an "
                    "FMI 3.0 array: a list of all its elements; Binary: {hex: 00ff} or text)")
    start: dict[str, EntryValue] = Field(
        default_factory=dict,
        description="start values of inputs and of variables with initial exact or approx "
                    "(e.g. the initial state), set before initialisation")
    step_multiple: int = Field(
        1, ge=1, description="an integer n >= 1: the instance steps with n * step every n "
                             "communication steps")
    start_from: str | None = Field(
        None, description="operating-point JSON file (orchestrate trim --out), relative to "
                          "the scenario file: its states become start values, its inputs "
                          "constant stimuli; start: entries, stimuli and connections win")
    parameters_from: str | None = Field(
        None, description="parameter file (orchestrate estimate's parameters.yaml), relative "
                          "to the scenario file: its values become parameter values; "
                          "parameters: entries win")


class Experiment(Strict):
    start: float = Field(0.0, description="start time in seconds (a number)")
    stop: float = Field(description="stop time in seconds (a number greater than start)")
    step: float = Field(gt=0, description="communication step in seconds (a number > 0)")
    tolerance: float | None = Field(
        None, gt=0, lt=1, description="relative tolerance passed to every FMU's "
                                      "experiment setup (a number in (0, 1); omit to let "
                                      "each FMU choose)")


ResultFormat = Literal["csv", "parquet", "mat"]


class Plot(Strict):
    title: str = Field(description="the panel's title")
    signals: list[str] = Field(min_length=1, description="instance.variable names (a "
                                                         "connection's destination stands for "
                                                         "its source) or differences 'a - b'")
    ylim: list[float] | None = Field(None, min_length=2, max_length=2,
                                     description="[low, high] of the axis (default: from the "
                                                 "data)")
    limits: list[float] = Field(default_factory=list,
                                description="values drawn as dashed lines (e.g. actuator "
                                            "limits)")


class Output(Strict):
    dir: str | None = Field(None, description="folder for the results, relative to the "
                                              "scenario file (default: results/<scenario "
                                              "name>/ in the current directory)")
    interval: float | None = Field(None, gt=0, description="output interval in seconds, a "
                                                           "multiple of the step (default: "
                                                           "the step)")
    record: list[str] | None = Field(None, description="list of instance.variable names to "
                                                       "record; '*' wildcards allowed "
                                                       "(default: every output and every "
                                                       "input set by the master)")
    plot: bool = Field(True, description="write a PNG plot of the recorded signals "
                                         "(true/false)")
    format: ResultFormat | list[ResultFormat] = Field(
        "csv", description="the result file format: csv, parquet or mat, or a list of them "
                           "(default: csv)")
    plots: list[Plot] | None = Field(
        None, description="the panels of the plot, top to bottom: a list of {title, signals, "
                          "ylim, limits} (default: signals grouped by meaning)")

    @property
    def formats(self) -> list[str]:
        """The result formats, each once, in the order given."""
        listed = [self.format] if isinstance(self.format, str) else self.format
        return list(dict.fromkeys(listed))


class Tolerance(Strict):
    abs: float = Field(0.0, ge=0, description="absolute tolerance in the signal's unit")
    rel: float = Field(0.0, ge=0, description="relative tolerance: |y - ref| <= abs + "
                                              "rel * |ref| at every reference point")


class Tube(Strict):
    num: int | None = Field(None, ge=2, description="samples of the band (fmpy's "
                                                    "validate_signal; default: as many as "
                                                    "the reference has, so no peak is "
                                                    "lost to resampling)")
    dx: int = Field(20, ge=1, description="horizontal half-width of the band in samples")
    dy: float = Field(0.1, gt=0, description="vertical width of the band as a fraction of "
                                             "the reference's range")


class Validation(Strict):
    reference: str = Field(description="reference CSV in the cross-check layout (time "
                                       "first), relative to the scenario file")
    instance: str | None = Field(None, description="instance whose variables the reference "
                                                   "columns name (columns already named "
                                                   "'instance.variable' need none)")
    signals: list[str] | None = Field(None, description="reference columns to compare "
                                                        "(default: all but time)")
    tolerance: Tolerance = Field(Tolerance.model_validate({"abs": 1e-6, "rel": 1e-6}),
                                 description="{abs, rel} for every signal")
    tolerances: dict[str, Tolerance] = Field(default_factory=dict,
                                             description="per-signal {abs, rel} overrides")
    tube: Tube | None = Field(Tube.model_validate({}),
                              description="the cross-check tube test {num, dx, dy}; null to "
                                          "skip it")
    allow_early_termination: bool = Field(
        False, description="an FMU may end the run before the stop time (requested "
                           "termination): compare up to that time (default false: the "
                           "reference rows after it fail)")



class Scenario(Strict):
    description: str | None = Field(None, description="free text")
    fmus: dict[Annotated[str, Field(pattern=INSTANCE_NAME)], FmuEntry] = Field(
        min_length=1, description="mapping from instance name (letters, digits, _) to "
                                  "{path, parameters, start, step_multiple}")
    connections: list[str] = Field(
        default_factory=list, description="list of 'instance.output -> instance.input'")
    experiment: Experiment = Field(description="{start, stop, step, tolerance}")
    algorithm: Literal["gauss-seidel", "jacobi"] = Field(
        "gauss-seidel", description="'gauss-seidel' or 'jacobi'")
    order: list[str] | None = Field(
        None, description="every instance name once: the Gauss-Seidel order (default: "
                          "derived from the connections)")
    stimuli: dict[str, Stimulus] = Field(
        default_factory=dict, description="mapping from 'instance.input' to a stimulus "
                                          "{type: constant|step|ramp|square|sine|table, ...}")
    output: Output = Field(Output.model_validate({}),
                           description="{dir, interval, record, plot, format, plots}")
    validation: Validation | None = Field(None, description="{reference, instance, signals, "
                                                            "tolerance, tolerances, tube}: "
                                                            "what 'orchestrate validate' "
                                                            "compares with")

    _source: Source | None = PrivateAttr(default=None)

    # -- where things are ----------------------------------------------------------------------
    @property
    def source(self) -> Source:
        if self._source is None:
            self._source = Source(file=None, base_dir=Path.cwd(), name="scenario")
        return self._source

    @property
    def file(self) -> Path | None:
        return self.source.file

    @property
    def base_dir(self) -> Path:
        return self.source.base_dir

    @property
    def name(self) -> str:
        return self.source.name

    def where(self, *path: str | int, key: bool = False) -> Location:
        """Location of the YAML node at path (of its key with key=True), or of the nearest
        enclosing node that exists."""
        return self.source.where(path, key=key)

    def connection_parts(self, index: int) -> tuple[str, str, str, str]:
        match = CONNECTION_RE.match(self.connections[index])
        if match is None:  # pragma: no cover - checked by check_connection_syntax
            raise ValueError(self.connections[index])
        a, b, c, d = match.groups()
        return a, b, c, d


# ---- the scenario's part of the error messages ------------------------------------------------


def _unwrap(tp: Any) -> Any:
    while True:
        origin = get_origin(tp)
        if origin is Annotated:
            tp = get_args(tp)[0]
        elif origin in (Union, UnionType):
            args = [a for a in get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def _walk(loc: Sequence[str | int]) -> tuple[Any, FieldInfo | None, str]:
    """The type found at loc in the Scenario schema, the field that declares it and the
    field's name."""
    tp: Any = Scenario
    info: FieldInfo | None = None
    name = ""
    for element in loc:
        tp = _unwrap(tp)
        origin = get_origin(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            if isinstance(element, str) and element in tp.model_fields:
                info = tp.model_fields[element]
                name = element
                tp = info.annotation
            continue
        if origin is dict:
            tp = get_args(tp)[1]
        elif origin is list:
            tp = get_args(tp)[0]
        elif origin in (Union, UnionType):
            members = [m for m in get_args(tp) if isinstance(m, type)
                       and issubclass(m, BaseModel) and "type" in m.model_fields
                       and get_args(m.model_fields["type"].annotation) == (element,)]
            if members:
                tp = members[0]
    return _unwrap(tp), info, name




def _model_at(raw_loc: Loc, loc: Loc, data: Any) -> Any:
    return _walk(raw_loc)[0]


def _field_fix(raw_loc: Loc, loc: Loc, data: Any) -> str | None:
    _, info, field_name = _walk(raw_loc)
    return f"{field_name}: {info.description}" if info is not None and info.description else None


def _is_value_tag(loc: Sequence[str | int]) -> bool:
    """loc ends with the member pydantic names when a parameter/start value fits no type."""
    return (len(loc) == 5 and loc[0] == "fmus" and loc[2] in ("parameters", "start")
            and loc[4] in SCALAR_TAGS)


def _strip_tags(loc: Sequence[str | int]) -> tuple[str | int, ...]:
    """Drop the union tags pydantic inserts (stimulus types, value types)."""
    out: list[str | int] = []
    for i, element in enumerate(loc):
        if i == 2 and loc[0] == "stimuli" and element in STIMULUS_TYPES:
            continue
        if i == 4 and _is_value_tag(loc):
            continue
        out.append(element)
    return tuple(out)



def _special(err: ErrorDict, loc: Loc, src: Source, data: Any) -> UserError | None:
    kind = err["type"]
    if kind == "union_tag_invalid":
        tag = str(err.get("ctx", {}).get("tag", "?"))
        hint = close_matches(tag, STIMULUS_TYPES)
        return UserError(f"{_dotted(loc)}: unknown stimulus type {tag!r}",
                         src.where((*loc, "type")),
                         (hint + " " if hint else "") + "use one of " + ", ".join(STIMULUS_TYPES))
    if kind == "union_tag_not_found":
        return UserError(f"{_dotted(loc)}: a stimulus needs a 'type' key (or is a plain number)",
                         src.where(loc), "add type: one of " + ", ".join(STIMULUS_TYPES))
    if kind == "string_pattern_mismatch" and len(loc) == 3 and loc[0] == "fmus":
        return UserError(f"instance name {loc[1]!r} is not a plain name",
                         src.where(loc[:2], key=True),
                         "use letters, digits and _ only, starting with a letter or _")
    if _is_value_tag(tuple(err["loc"])):
        return UserError(f"{_dotted(loc)}: a value must be a number, an integer, true/false, "
                         f"text, a list of them (an array) or {{hex: ...}} (a Binary)"
                         f"{shown_input(err)}", src.where(loc),
                         _field_fix(tuple(err["loc"]), loc, data))
    return None


def _dotted(loc: Sequence[str | int]) -> str:
    return dotted(loc, "the scenario")


SCHEMA: FileSchema[Scenario] = FileSchema(
    model=Scenario, what="scenario", whole="the scenario", example="scenarios/open_loop.yaml",
    strip=_strip_tags, model_at=_model_at, field_fix=_field_fix, special=_special)


def validate(data: object, src: Source) -> Scenario:
    """Validate parsed YAML against the schema; raise the first problem as a UserError."""
    scenario = SCHEMA.validate(data, src)
    scenario._source = src
    check_connection_syntax(scenario)
    return scenario


def check_connection_syntax(scenario: Scenario) -> None:
    for i, text in enumerate(scenario.connections):
        if CONNECTION_RE.match(text) is None:
            raise UserError(f"connection {text!r} is not of the form "
                            "'instance.output -> instance.input'",
                            scenario.where("connections", i),
                            "write e.g. heli.theta -> sensor.theta")



def scenario_from_dict(data: Mapping[str, object], base_dir: str | Path | None = None,
                       name: str = "scenario") -> Scenario:
    """Validate a scenario given as Python data (FMU paths relative to base_dir)."""
    return validate(dict(data), Source.of_data(base_dir, name))
