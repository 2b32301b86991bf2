"""The scenario file: its schema (pydantic) and a YAML loader that remembers where every
node is, so that each message can say ``scenario.yaml:12:5``.

The schema checks structure, types and ranges. Checks that need the FMUs (variables,
causality, units, the connection graph) are made by :mod:`orchestrate.system`, which reports
its findings at the positions this module recorded. docs/scenario.md documents every key.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
)
from pydantic.fields import FieldInfo

from orchestrate.errors import Location, UserError

Position = tuple[int, int]
NodePath = tuple[str | int, ...]


@dataclass
class Source:
    """Where a scenario came from: file, folder for relative paths, node positions."""

    file: Path | None
    base_dir: Path
    name: str
    values: dict[NodePath, Position] = field(default_factory=dict)
    keys: dict[NodePath, Position] = field(default_factory=dict)

    def where(self, path: Sequence[str | int], key: bool = False) -> Location:
        found: NodePath = ()
        for element in path:
            if (*found, element) in self.values:
                found = (*found, element)
        table = self.keys if key and found in self.keys and len(found) == len(path) else None
        pos = (table or self.values).get(found)
        if pos is None:
            return Location(self.file)
        return Location(self.file, pos[0], pos[1])


# ---- schema ---------------------------------------------------------------------------------

INSTANCE_NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"
CONNECTION_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\.(\S+)\s*->\s*"
                           r"([A-Za-z_][A-Za-z0-9_]*)\.(\S+)\s*$")

ScalarValue = StrictBool | StrictInt | StrictFloat | StrictStr


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class FmuEntry(_Strict):
    path: str = Field(description="path of the .fmu file, relative to the scenario file")
    parameters: dict[str, ScalarValue] = Field(
        default_factory=dict,
        description="values of variables with causality parameter, set before initialisation "
                    "(Real: number, Integer: integer, Boolean: true/false, String: text)")
    start: dict[str, ScalarValue] = Field(
        default_factory=dict,
        description="start values of inputs and of variables with initial exact or approx "
                    "(e.g. the initial state), set before initialisation")
    step_multiple: int = Field(
        1, ge=1, description="an integer n >= 1: the instance steps with n * step every n "
                             "communication steps")


class Experiment(_Strict):
    start: float = Field(0.0, description="start time in seconds (a number)")
    stop: float = Field(description="stop time in seconds (a number greater than start)")
    step: float = Field(gt=0, description="communication step in seconds (a number > 0)")
    tolerance: float | None = Field(
        None, gt=0, lt=1, description="relative tolerance passed to fmi2SetupExperiment "
                                      "(a number in (0, 1); omit to let each FMU choose)")


class Output(_Strict):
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


class Tolerance(_Strict):
    abs: float = Field(0.0, ge=0, description="absolute tolerance in the signal's unit")
    rel: float = Field(0.0, ge=0, description="relative tolerance: |y - ref| <= abs + "
                                              "rel * |ref| at every reference point")


class Tube(_Strict):
    num: int | None = Field(None, ge=2, description="samples of the band (fmpy's "
                                                    "validate_signal; default: as many as "
                                                    "the reference has, so no peak is "
                                                    "lost to resampling)")
    dx: int = Field(20, ge=1, description="horizontal half-width of the band in samples")
    dy: float = Field(0.1, gt=0, description="vertical width of the band as a fraction of "
                                             "the reference's range")


class Validation(_Strict):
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


class ConstantStimulus(_Strict):
    type: Literal["constant"]
    value: float = Field(description="the value (a number)")


class StepStimulus(_Strict):
    type: Literal["step"]
    time: float = Field(description="switching time in seconds")
    before: float = Field(0.0, description="value before the switching time")
    after: float = Field(description="value from the switching time on")


class RampStimulus(_Strict):
    type: Literal["ramp"]
    time: float = Field(description="time the ramp starts, in seconds")
    duration: float = Field(gt=0, description="duration of the ramp in seconds (> 0)")
    before: float = Field(0.0, description="value up to the start of the ramp")
    after: float = Field(description="value from the end of the ramp on")


class SquareStimulus(_Strict):
    type: Literal["square"]
    period: float = Field(gt=0, description="period in seconds (> 0)")
    first: float = Field(description="value in the first part of each period")
    second: float = Field(description="value in the second part of each period")
    duty: float = Field(0.5, gt=0, lt=1, description="fraction of the period spent at "
                                                     "`first` (in (0, 1))")
    time: float = Field(0.0, description="time the first period starts; `first` before it")


class SineStimulus(_Strict):
    type: Literal["sine"]
    amplitude: float = Field(description="amplitude")
    frequency: float = Field(gt=0, description="frequency in Hz (> 0)")
    phase: float = Field(0.0, description="phase in rad at `time`")
    offset: float = Field(0.0, description="offset added to the sine")
    time: float = Field(0.0, description="start time; the value is `offset` before it")


class TableStimulus(_Strict):
    type: Literal["table"]
    file: str = Field(description="CSV file (header row, then numbers), relative to the "
                                  "scenario file")
    column: str | None = Field(None, description="name of the value column (default: the "
                                                 "only column besides time)")
    time_column: str | None = Field(None, description="name of the time column (default: "
                                                      "the first column)")
    interpolation: Literal["hold", "linear"] = Field(
        "linear", description="'hold' (value of the last row at or before t) or 'linear'")


def _short_stimulus(value: object) -> object:
    """A bare number is a constant stimulus."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"type": "constant", "value": value}
    return value


Stimulus = Annotated[
    ConstantStimulus | StepStimulus | RampStimulus | SquareStimulus | SineStimulus
    | TableStimulus,
    Field(discriminator="type"),
    BeforeValidator(_short_stimulus),
]
STIMULUS_TYPES = ("constant", "step", "ramp", "square", "sine", "table")


class Scenario(_Strict):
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
                           description="{dir, interval, record, plot}")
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


# ---- YAML with positions ---------------------------------------------------------------------


class _Resolver(yaml.resolver.BaseResolver):
    """YAML 1.2 core schema: true/false only, 1e-10 is a number, no yes/no/on/off."""


_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
    list("tTfF"))
_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"))
_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))
_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""])


class _Loader(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser,
              yaml.composer.Composer, _Resolver):
    def __init__(self, stream: str):
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        yaml.composer.Composer.__init__(self)
        _Resolver.__init__(self)


def _mark(node: yaml.Node) -> Position:
    return node.start_mark.line + 1, node.start_mark.column + 1


def _scalar(node: yaml.ScalarNode, file: Path | None) -> object:
    tag, text = node.tag, node.value
    if tag == "tag:yaml.org,2002:str":
        return text
    if tag == "tag:yaml.org,2002:null":
        return None
    if tag == "tag:yaml.org,2002:bool":
        return text.lower() == "true"
    try:
        if tag == "tag:yaml.org,2002:int":
            return int(text, 0) if text[:2] in ("0o", "0x") else int(text)
        if tag == "tag:yaml.org,2002:float":
            low = text.lower()
            if low.endswith(".inf"):
                return -math.inf if low.startswith("-") else math.inf
            return math.nan if low == ".nan" else float(text)
    except ValueError:
        raise UserError(f"{text!r} is not a valid {tag.rsplit(':', 1)[-1]}",
                        Location(file, *_mark(node))) from None
    raise UserError(f"unsupported YAML tag {tag}", Location(file, *_mark(node)),
                    "remove the tag; scenario files hold plain mappings, lists, numbers, "
                    "true/false and text")


def _to_python(node: yaml.Node, path: NodePath, src: Source) -> object:
    src.values[path] = _mark(node)
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, object] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise UserError("a mapping key must be a plain word or number",
                                Location(src.file, *_mark(key_node)))
            key = _scalar(key_node, src.file)
            if not isinstance(key, str):
                key = key_node.value  # numbers or true/false as keys: keep the text
            if key in out:
                first = src.keys[(*path, key)]
                raise UserError(f"duplicate key {key!r} (first at line {first[0]})",
                                Location(src.file, *_mark(key_node)),
                                "keep one of the two entries")
            src.keys[(*path, key)] = _mark(key_node)
            out[key] = _to_python(value_node, (*path, key), src)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_to_python(item, (*path, i), src) for i, item in enumerate(node.value)]
    assert isinstance(node, yaml.ScalarNode)
    return _scalar(node, src.file)


def parse_yaml(text: str, file: Path | None) -> tuple[object, Source]:
    """Parse YAML text into plain Python values plus the positions of every node."""
    base = file.parent if file is not None else Path.cwd()
    src = Source(file=file, base_dir=base, name=file.stem if file is not None else "scenario")
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = Location(file, mark.line + 1, mark.column + 1) if mark else Location(file)
        problem = str(exc.problem or exc.context or "invalid YAML")
        raise UserError(f"YAML syntax error: {problem}", where,
                        "check indentation, colons and quotes near this place") from None
    except yaml.YAMLError as exc:
        raise UserError(f"YAML error: {exc}", Location(file)) from None
    if node is None:
        return None, src
    return _to_python(node, (), src), src


# ---- turning validation errors into one message -----------------------------------------------


def close_matches(word: str, choices: Sequence[str]) -> str:
    """' (did you mean 'x'?)'-style hint, or ''."""
    found = difflib.get_close_matches(word, list(choices), n=3, cutoff=0.6)
    if not found:
        return ""
    return "did you mean " + " or ".join(repr(f) for f in found) + "?"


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


def src_keys(src: Source, path: Sequence[str | int]) -> set[str]:
    """Keys present in the mapping at path."""
    n = len(path)
    return {str(k[n]) for k in src.keys if len(k) == n + 1 and tuple(k[:n]) == tuple(path)}


def dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for element in loc:
        if isinstance(element, int):
            out += f"[{element}]"
        elif element in STIMULUS_TYPES and out.startswith("stimuli"):
            continue  # the union tag pydantic adds
        elif re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", element):
            out += ("." if out else "") + element
        else:
            out += f"[{element!r}]"
    return out or "the scenario"


_SCALAR_TAGS = ("bool", "int", "float", "str")


def _is_value_tag(loc: Sequence[str | int]) -> bool:
    """loc ends with the member pydantic names when a parameter/start value fits no type."""
    return (len(loc) == 5 and loc[0] == "fmus" and loc[2] in ("parameters", "start")
            and loc[4] in _SCALAR_TAGS)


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


def _message(err: Mapping[str, Any], src: Source) -> UserError:
    raw_loc: tuple[str | int, ...] = tuple(err["loc"])
    loc = _strip_tags(raw_loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        parent_type, _, _ = _walk(raw_loc[:-1])
        allowed = list(parent_type.model_fields) if isinstance(parent_type, type) and issubclass(
            parent_type, BaseModel) else []
        key = str(loc[-1])
        hint = close_matches(key, allowed)
        missing = [str(e) for e in allowed if e not in src_keys(src, loc[:-1])
                   and parent_type.model_fields[e].is_required()]
        keys = (hint + " " if hint else "") + "allowed keys here: " + ", ".join(allowed)
        if missing:
            keys += "; missing: " + ", ".join(missing)
        return UserError(f"unknown key {key!r} in {dotted(loc[:-1])}",
                         src.where(loc, key=True), keys)
    if kind == "missing":
        _, info, _ = _walk(raw_loc)
        what = f" ({info.description})" if info is not None and info.description else ""
        return UserError(f"missing key {loc[-1]!r} in {dotted(loc[:-1])}", src.where(loc[:-1]),
                         f"add {loc[-1]}: ...{what}")
    if kind == "union_tag_invalid":
        tag = str(err.get("ctx", {}).get("tag", "?"))
        hint = close_matches(tag, STIMULUS_TYPES)
        return UserError(f"{dotted(loc)}: unknown stimulus type {tag!r}",
                         src.where((*loc, "type")),
                         (hint + " " if hint else "") + "use one of " + ", ".join(STIMULUS_TYPES))
    if kind == "union_tag_not_found":
        return UserError(f"{dotted(loc)}: a stimulus needs a 'type' key (or is a plain number)",
                         src.where(loc), "add type: one of " + ", ".join(STIMULUS_TYPES))
    _, info, field_name = _walk(raw_loc)
    if kind == "string_pattern_mismatch" and len(loc) == 3 and loc[0] == "fmus":
        return UserError(f"instance name {loc[1]!r} is not a plain name",
                         src.where(loc[:2], key=True),
                         "use letters, digits and _ only, starting with a letter or _")
    got = err.get("input")
    shown = f" (got {got!r})" if not isinstance(got, dict | list) else ""
    fix = f"{field_name}: {info.description}" if info is not None and info.description else None
    if _is_value_tag(raw_loc):
        return UserError(f"{dotted(loc)}: a value must be a number, an integer, true/false "
                         f"or text{shown}", src.where(loc), fix)
    text = re.sub(r" or (instance of \w+|object to extract fields from)", "", err["msg"])
    return UserError(f"{dotted(loc)}: {text}{shown}", src.where(loc), fix)


def validate(data: object, src: Source) -> Scenario:
    """Validate parsed YAML against the schema; raise the first problem as a UserError."""
    if data is None:
        raise UserError("the scenario is empty", Location(src.file),
                        "start from scenarios/open_loop.yaml")
    if not isinstance(data, dict):
        raise UserError("the scenario must be a mapping (key: value lines) at the top level",
                        src.where(()), "start from scenarios/open_loop.yaml")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise _message(_first_error(exc, src), src) from None
    scenario._source = src
    check_connection_syntax(scenario)
    return scenario


def _order_key(err: Mapping[str, Any], src: Source) -> tuple[int, int]:
    where = src.where(_strip_tags(tuple(err["loc"])), key=err["type"] == "extra_forbidden")
    return (where.line or 0, where.col or 0)


def _first_error(exc: ValidationError, src: Source) -> Mapping[str, Any]:
    """The first problem in document order; an unknown key wins over a missing key of the
    same mapping (it is usually the missing key misspelt)."""
    errors = sorted(exc.errors(), key=lambda e: _order_key(e, src))
    first = errors[0]
    if first["type"] == "missing":
        parent = tuple(first["loc"][:-1])
        for err in errors:
            if err["type"] == "extra_forbidden" and tuple(err["loc"][:-1]) == parent:
                return err
    return first


def check_connection_syntax(scenario: Scenario) -> None:
    for i, text in enumerate(scenario.connections):
        if CONNECTION_RE.match(text) is None:
            raise UserError(f"connection {text!r} is not of the form "
                            "'instance.output -> instance.input'",
                            scenario.where("connections", i),
                            "write e.g. heli.theta -> sensor.theta")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (an .ssp package: orchestrate.ssp.load_ssp)."""
    file = Path(path)
    if file.suffix.lower() == ".ssp":
        from orchestrate.ssp import load_ssp

        return load_ssp(file)
    data, src = parse_yaml(read_input_file(file, "scenario"), file)
    return validate(data, src)


def read_input_file(file: Path, what: str) -> str:
    """The text of a user's input file; a missing or unreadable file is a UserError."""
    try:
        return file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{what} file not found", Location(file),
                        "check the path (it is relative to the current directory)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read the {what} file: {exc}", Location(file)) from None


def scenario_from_dict(data: Mapping[str, object], base_dir: str | Path | None = None,
                       name: str = "scenario") -> Scenario:
    """Validate a scenario given as Python data (FMU paths relative to base_dir)."""
    src = Source(file=None, base_dir=Path(base_dir) if base_dir else Path.cwd(), name=name)
    return validate(dict(data), src)
