"""The sweep file: its schema (pydantic), loading with node positions (errors say
``sweep.yaml:12:5``, like scenario files), the expansion into runs (grid x samples) and the
checks against the base scenario's FMUs. docs/sweeps.md documents every key.

Runs are drawn here, once, on the client: the grid is a full factorial in file order (the
last parameter varies fastest); samples come from numpy's Generator, one stream per
parameter seeded with (seed, CRC-32 of the parameter's name), so adding or removing a
sampled parameter leaves the draws of the others unchanged. With both a grid and samples
every grid point is combined with every sample: run = grid_point * count + sample.
"""

from __future__ import annotations

import itertools
import math
import re
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    Tag,
    ValidationError,
)

from orchestrate.errors import Location, UserError
from orchestrate.scenario import (
    Output,
    ScalarValue,
    Scenario,
    Source,
    close_matches,
    load_scenario,
    parse_yaml,
    read_input_file,
    src_keys,
)
from orchestrate.system import System, VarRef, build_system

NAME_RE = r"^[A-Za-z_][A-Za-z0-9_]*$"
RESERVED_COLUMNS = ("run", "status", "error")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


# ---- distributions ------------------------------------------------------------------------

Pair = Annotated[list[float], Field(min_length=2, max_length=2)]


class Uniform(_Strict):
    uniform: Pair = Field(description="[low, high]: uniform on [low, high)")


class LogUniform(_Strict):
    loguniform: Pair = Field(description="[low, high] with 0 < low < high: log-uniform")


class Normal(_Strict):
    normal: Pair = Field(description="[mean, standard deviation]")


class Integers(_Strict):
    integers: Annotated[list[StrictInt], Field(min_length=2, max_length=2)] = Field(
        description="[low, high]: integers low <= n < high, uniformly (for Integer "
                    "parameters such as seeds)")


class Choice(_Strict):
    choice: Annotated[list[StrictBool | StrictInt | StrictFloat | StrictStr],
                      Field(min_length=1)] = Field(
        description="a list of values, each drawn with equal probability")


DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")


def _distribution_tag(value: Any) -> str | None:
    if isinstance(value, Mapping) and len(value) == 1:
        key = next(iter(value))
        return key if key in DISTRIBUTIONS else None
    if isinstance(value, BaseModel):
        return next(iter(type(value).model_fields))
    return None


Distribution = Annotated[
    Annotated[Uniform, Tag("uniform")] | Annotated[LogUniform, Tag("loguniform")]
    | Annotated[Normal, Tag("normal")] | Annotated[Integers, Tag("integers")]
    | Annotated[Choice, Tag("choice")],
    Discriminator(_distribution_tag),
]


class Samples(_Strict):
    count: int = Field(ge=1, description="number of random samples (an integer >= 1)")
    seed: int = Field(ge=0, description="seed of the random draws (an integer >= 0)")
    parameters: dict[str, Distribution] = Field(
        min_length=1, description="mapping instance.variable -> distribution, e.g. "
                                  "{uniform: [low, high]}, {normal: [mean, std]}, "
                                  "{integers: [low, high]}, {loguniform: [low, high]}, "
                                  "{choice: [a, b, ...]}")


# ---- metrics ------------------------------------------------------------------------------

MetricName = Annotated[str, Field(pattern=NAME_RE)]


class _Metric(_Strict):
    name: MetricName = Field(description="column name of the metric in the table (letters, "
                                         "digits and _)")
    signal: str = Field(description="instance.variable the metric is computed on")


class _Window(_Metric):
    start: float | None = Field(None, description="window start [s] (default: the "
                                                  "experiment's start)")
    end: float | None = Field(None, description="window end [s] (default: the experiment's "
                                                "stop)")


class RmsErrorMetric(_Window):
    kind: Literal["rms_error"]
    reference: str | float = Field(0.0, description="instance.variable or a number the "
                                                    "signal is compared with (default 0)")


class StepMetric(_Metric):
    kind: Literal["overshoot", "rise_time", "settling_time"]
    time: float = Field(description="time of the reference step [s]")
    before: float = Field(description="reference value before the step")
    after: float = Field(description="reference value after the step")
    end: float | None = Field(None, description="end of the evaluation window [s] (default: "
                                                "the experiment's stop)")
    band: float = Field(0.02, gt=0, lt=1, description="settling band, a fraction of the "
                                                      "step size (default 0.02)")


class PeakAbsMetric(_Window):
    kind: Literal["peak_abs"]


class PeakDeviationMetric(_Window):
    kind: Literal["peak_deviation"]
    around: float = Field(description="the value deviations are measured from")


class SaturationMetric(_Metric):
    kind: Literal["saturation_time"]
    low: float = Field(description="lower limit of the signal")
    high: float = Field(description="upper limit of the signal")


class FinalValueMetric(_Metric):
    kind: Literal["final_value"]


Metric = Annotated[
    RmsErrorMetric | StepMetric | PeakAbsMetric | PeakDeviationMetric | SaturationMetric
    | FinalValueMetric,
    Field(discriminator="kind"),
]
METRIC_KINDS = ("rms_error", "overshoot", "rise_time", "settling_time", "peak_abs",
                "peak_deviation", "saturation_time", "final_value")


# ---- the file -----------------------------------------------------------------------------


class SweepOutput(_Strict):
    dir: str | None = Field(None, description="folder for the results, relative to the sweep "
                                              "file (default: results/<sweep name>/ in the "
                                              "current directory)")
    parquet: bool = Field(True, description="also write the table as Parquet (needs "
                                            "pyarrow; true/false)")
    plot: bool = Field(True, description="write the summary PNG (true/false)")


class SweepFile(_Strict):
    description: str | None = Field(None, description="free text")
    base: str = Field(description="the base scenario file, relative to the sweep file")
    stop: float | None = Field(None, gt=0, description="replaces experiment.stop of the base "
                                                       "scenario (a number of seconds)")
    grid: dict[str, Annotated[list[ScalarValue], Field(min_length=1)]] | None = Field(
        None, description="mapping instance.variable -> list of values; every combination "
                          "is run")
    samples: Samples | None = Field(None, description="{count, seed, parameters}")
    metrics: list[Metric] = Field(default_factory=list,
                                  description="list of {name, kind, signal, ...}")
    trajectories: list[str] = Field(default_factory=list,
                                    description="instance.variable signals stored per run "
                                                "for the envelope plot")
    output: SweepOutput = Field(SweepOutput.model_validate({}),
                                description="{dir, parquet, plot}")


# ---- validation messages -----------------------------------------------------------------


def _strip(loc: Sequence[str | int]) -> tuple[str | int, ...]:
    """Drop the tags pydantic inserts for unions (metric kinds are real keys: drop the
    tag after a list index; distribution tags after a sampled parameter's name)."""
    out: list[str | int] = []
    for i, element in enumerate(loc):
        previous = loc[i - 1] if i else None
        if isinstance(previous, int) and loc[:1] == ("metrics",) and element in METRIC_KINDS:
            continue
        if (i == 3 and loc[:2] == ("samples", "parameters") and element in DISTRIBUTIONS):
            continue
        if i == 2 and loc[0] == "grid" and element in ("bool", "int", "float", "str"):
            continue
        out.append(element)
    return tuple(out)


def _model_at(loc: Sequence[str | int], raw: dict[str, Any]) -> Any:
    """The schema class of the mapping at loc (for the list of allowed keys)."""
    if not loc:
        return SweepFile
    if loc[0] == "samples":
        if len(loc) == 1:
            return Samples
        if len(loc) == 3 and loc[1] == "parameters":
            tag = _distribution_tag(raw.get("samples", {}).get("parameters", {}).get(loc[2]))
            return {"uniform": Uniform, "loguniform": LogUniform, "normal": Normal,
                    "integers": Integers, "choice": Choice}.get(tag or "")
    if loc[0] == "output" and len(loc) == 1:
        return SweepOutput
    if loc[0] == "metrics" and len(loc) == 2 and isinstance(loc[1], int):
        try:
            kind = raw["metrics"][loc[1]].get("kind")
        except (AttributeError, IndexError, KeyError, TypeError):
            return None
        return {"rms_error": RmsErrorMetric, "overshoot": StepMetric,
                "rise_time": StepMetric, "settling_time": StepMetric,
                "peak_abs": PeakAbsMetric, "peak_deviation": PeakDeviationMetric,
                "saturation_time": SaturationMetric,
                "final_value": FinalValueMetric}.get(str(kind))
    return None


def _dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for element in loc:
        if isinstance(element, int):
            out += f"[{element}]"
        elif re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", element):
            out += ("." if out else "") + element
        else:
            out += f"[{element!r}]"
    return out or "the sweep"


def _field_description(model: type[BaseModel] | None, name: object) -> str | None:
    if model is None or not isinstance(name, str) or name not in model.model_fields:
        return None
    return model.model_fields[name].description


def _message(err: Mapping[str, Any], src: Source, raw: dict[str, Any]) -> UserError:
    raw_loc = tuple(err["loc"])
    loc = _strip(raw_loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1], raw)
        allowed = list(model.model_fields) if model is not None else []
        key = str(loc[-1])
        hint = close_matches(key, allowed)
        missing = [k for k in allowed if k not in src_keys(src, loc[:-1])
                   and model is not None and model.model_fields[k].is_required()]
        fix = (hint + " " if hint else "") + "allowed keys here: " + ", ".join(allowed)
        if missing:
            fix += "; missing: " + ", ".join(missing)
        return UserError(f"unknown key {key!r} in {_dotted(loc[:-1])}",
                         src.where(loc, key=True), fix)
    if kind == "missing":
        model = _model_at(loc[:-1], raw)
        what = _field_description(model, loc[-1])
        return UserError(f"missing key {loc[-1]!r} in {_dotted(loc[:-1])}",
                         src.where(loc[:-1]), f"add {loc[-1]}: ..." + (f" ({what})"
                                                                      if what else ""))
    if kind in ("union_tag_invalid", "union_tag_not_found") and loc[:1] == ("metrics",):
        tag = str(err.get("ctx", {}).get("tag", ""))
        hint = close_matches(tag, METRIC_KINDS) if tag else ""
        what = f"unknown metric kind {tag!r}" if tag else "a metric needs a 'kind' key"
        return UserError(f"{_dotted(loc)}: {what}", src.where((*loc, "kind")),
                         (hint + " " if hint else "") + "kinds: " + ", ".join(METRIC_KINDS))
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        value = raw.get("samples", {}).get("parameters", {}).get(loc[-1]) if len(loc) == 3 \
            else None
        keys = list(value) if isinstance(value, Mapping) else []
        hint = close_matches(str(keys[0]), DISTRIBUTIONS) if len(keys) == 1 else ""
        shown = (f"unknown distribution {keys[0]!r}" if len(keys) == 1
                 else "a distribution is a mapping with one key, e.g. {uniform: [0, 1]}")
        return UserError(f"{_dotted(loc)}: {shown}", src.where(loc),
                         (hint + " " if hint else "") + "distributions: "
                         + ", ".join(DISTRIBUTIONS))
    got = err.get("input")
    shown = f" (got {got!r})" if not isinstance(got, dict | list) else ""
    model = _model_at(loc[:-1], raw) if loc else None
    what = _field_description(model, loc[-1] if loc else None)
    if loc[:1] == ("grid",) and len(loc) == 3:
        text = "a grid value must be a number, an integer, true/false or text"
    else:
        text = re.sub(r" or (instance of \w+|object to extract fields from)", "", err["msg"])
    return UserError(f"{_dotted(loc)}: {text}{shown}", src.where(loc),
                     f"{loc[-1]}: {what}" if what else None)


def _first_error(exc: ValidationError, src: Source) -> Mapping[str, Any]:
    def order(err: Mapping[str, Any]) -> tuple[int, int]:
        where = src.where(_strip(tuple(err["loc"])), key=err["type"] == "extra_forbidden")
        return (where.line or 0, where.col or 0)

    errors = sorted(exc.errors(), key=order)
    first = errors[0]
    if first["type"] == "missing":
        for err in errors:
            if err["type"] == "extra_forbidden" and tuple(err["loc"][:-1]) == tuple(
                    first["loc"][:-1]):
                return err
    return first


def _validate(data: object, src: Source) -> SweepFile:
    if data is None:
        raise UserError("the sweep file is empty", Location(src.file),
                        "start from scenarios/sweep_lw.yaml")
    if not isinstance(data, dict):
        raise UserError("the sweep file must be a mapping (key: value lines) at the top level",
                        src.where(()), "start from scenarios/sweep_lw.yaml")
    try:
        return SweepFile.model_validate(data)
    except ValidationError as exc:
        raise _message(_first_error(exc, src), src, data) from None


# ---- expansion ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """One run of the sweep: its index (the table's row) and its parameter values."""

    index: int
    values: dict[str, ScalarValue]


def _py(value: Any) -> ScalarValue:
    """numpy scalars -> plain Python values (for overrides, the table and pickling)."""
    if hasattr(value, "item"):
        value = value.item()
    return value  # type: ignore[no-any-return]


def draw(dist: BaseModel, rng: Any, count: int) -> list[ScalarValue]:
    """count values of one distribution from the Generator rng."""
    import numpy as np

    if isinstance(dist, Uniform):
        values = rng.uniform(dist.uniform[0], dist.uniform[1], count)
    elif isinstance(dist, LogUniform):
        lo, hi = dist.loguniform
        values = np.exp(rng.uniform(math.log(lo), math.log(hi), count))
    elif isinstance(dist, Normal):
        values = rng.normal(dist.normal[0], dist.normal[1], count)
    elif isinstance(dist, Integers):
        values = rng.integers(dist.integers[0], dist.integers[1], count, dtype=np.int64)
    elif isinstance(dist, Choice):
        picks = rng.integers(0, len(dist.choice), count)
        return [dist.choice[int(i)] for i in picks]
    else:  # pragma: no cover - the schema admits no other
        raise TypeError(type(dist).__name__)
    return [_py(v) for v in values]


def parameter_stream(seed: int, name: str) -> Any:
    """The Generator of one sampled parameter: (seed, CRC-32 of its name)."""
    import numpy as np

    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(name.encode())]))


def expand(spec: SweepFile) -> tuple[list[str], list[Run]]:
    """(parameter names in column order, runs in index order)."""
    grid = spec.grid or {}
    grid_names = list(grid)
    points = list(itertools.product(*(grid[n] for n in grid_names))) if grid else [()]
    sample_names: list[str] = []
    samples: list[tuple[ScalarValue, ...]] = [()]
    if spec.samples is not None:
        sample_names = list(spec.samples.parameters)
        columns = [draw(dist, parameter_stream(spec.samples.seed, name), spec.samples.count)
                   for name, dist in spec.samples.parameters.items()]
        samples = list(zip(*columns, strict=True))
    runs: list[Run] = []
    for point in points:
        for sample in samples:
            values = dict(zip(grid_names, point, strict=True))
            values.update(zip(sample_names, sample, strict=True))
            runs.append(Run(len(runs), values))
    return grid_names + sample_names, runs


# ---- the sweep, checked against the base scenario --------------------------------------------


@dataclass
class Sweep:
    """A validated sweep: the base system (recording what the metrics need) and the runs."""

    spec: SweepFile
    source: Source
    scenario: Scenario
    system: System
    parameters: list[str]
    runs: list[Run]
    record: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.source.name

    @property
    def file(self) -> Path | None:
        return self.source.file

    def where(self, *path: str | int, key: bool = False) -> Location:
        return self.source.where(path, key=key)

    def out_dir(self, out: str | Path | None = None) -> Path:
        """--out (relative to the current directory) > output.dir (relative to the sweep
        file) > results/<sweep name>/ in the current directory."""
        if out is not None:
            return Path(out).resolve()
        if self.spec.output.dir is not None:
            return (self.source.base_dir / self.spec.output.dir).resolve()
        return (Path.cwd() / "results" / self.name).resolve()


def _signal(system: System, text: str, where: Location, role: str) -> str:
    """Check that instance.variable names a recordable variable of the system."""
    names = list(system.instances)
    if "." not in text:
        raise UserError(f"{role}: {text!r} is not of the form instance.variable", where,
                        "write e.g. heli.theta")
    inst, var = text.split(".", 1)
    if inst not in system.instances:
        hint = close_matches(inst, names)
        raise UserError(f"{role}: unknown instance {inst!r} in {text!r}", where,
                        (hint + " " if hint else "") + "instances: " + ", ".join(names))
    variables = system.instances[inst].model.variables
    if var not in variables or variables[var].type == "String":
        hint = close_matches(var, list(variables))
        raise UserError(f"{role}: instance {inst!r} ({system.instances[inst].model.path.name})"
                        f" has no {'Real, Integer or Boolean ' if var in variables else ''}"
                        f"variable {var!r}", where,
                        hint or "see python orchestrate info on the FMU for its variables")
    return text


def _check_name(system: System, name: str, where: Location, role: str) -> None:
    """instance.variable names a variable of the system."""
    names = list(system.instances)
    inst, _, var = name.partition(".")
    if not var:
        raise UserError(f"{role}: {name!r} is not of the form instance.variable", where,
                        "write e.g. heli.l_w")
    if inst not in system.instances:
        hint = close_matches(inst, names)
        raise UserError(f"{role}: unknown instance {inst!r} in {name!r}", where,
                        (hint + " " if hint else "") + "instances: " + ", ".join(names))
    model = system.instances[inst].model
    if var not in model.variables:
        params = [v.name for v in model.of_causality("parameter")]
        hint = close_matches(var, params) or close_matches(var, list(model.variables))
        raise UserError(f"{role}: instance {inst!r} ({model.path.name}) has no variable "
                        f"{var!r}", where,
                        (hint + " " if hint else "") + f"parameters of {inst}: "
                        + ", ".join(params))


def _check_parameters(sweep: Sweep) -> None:
    """Every swept name is a settable variable, and every value has its type."""
    spec, system = sweep.spec, sweep.system
    grid = spec.grid or {}
    sampled = spec.samples.parameters if spec.samples is not None else {}
    for name in sampled:
        if name in grid:
            raise UserError(f"{name} is both in the grid and sampled",
                            sweep.where("samples", "parameters", name, key=True),
                            "sweep each parameter one way: remove it from grid or samples")
    checks: list[tuple[str, tuple[str, ...], list[tuple[ScalarValue, Location]]]] = []
    for name, grid_values in grid.items():
        checks.append((name, ("grid", name),
                       [(v, sweep.where("grid", name, i)) for i, v in enumerate(grid_values)]))
    for name, dist in sampled.items():
        sample_path = ("samples", "parameters", name)
        first = draw(dist, parameter_stream(0, name), 1)[0]
        checks.append((name, sample_path, [(first, sweep.where(*sample_path))]))
    for name, path, located in checks:
        role = path[0]
        key_where = sweep.where(*path, key=True)
        _check_name(system, name, key_where, role)
        for value, where in located:
            try:
                system.with_values({name: value})
            except UserError as exc:
                typed = "variable;" in exc.message
                fix = exc.fix
                if role == "samples" and typed:
                    fix = ("use {integers: [low, high]} for an Integer parameter"
                           if "Integer variable" in exc.message else
                           "use {choice: [...]} with values of the variable's type")
                raise UserError(f"{role}: {exc.message}", where if typed else key_where,
                                fix) from None


def _check_metrics(sweep: Sweep) -> list[str]:
    """Metric names unique and not clashing with other columns; signals exist. Returns
    the signals to record, in order."""
    spec, system = sweep.spec, sweep.system
    record: list[str] = []
    seen: dict[str, int] = {}
    for i, metric in enumerate(spec.metrics):
        if metric.name in seen or metric.name in RESERVED_COLUMNS:
            what = (f"is used by metric {seen[metric.name]}" if metric.name in seen
                    else "is a column of every table")
            raise UserError(f"metric name {metric.name!r} {what}",
                            sweep.where("metrics", i, "name"), "give every metric its own name")
        if metric.name in sweep.parameters:
            raise UserError(f"metric name {metric.name!r} is also a swept parameter",
                            sweep.where("metrics", i, "name"), "rename the metric")
        seen[metric.name] = i
        record.append(_signal(system, metric.signal,
                              sweep.where("metrics", i, "signal"), f"metrics[{i}].signal"))
        if isinstance(metric, RmsErrorMetric) and isinstance(metric.reference, str):
            record.append(_signal(system, metric.reference,
                                  sweep.where("metrics", i, "reference"),
                                  f"metrics[{i}].reference"))
        if isinstance(metric, StepMetric) and metric.before == metric.after:
            raise UserError(f"metrics[{i}]: a step needs before != after",
                            sweep.where("metrics", i, "after"), "give the step's two levels")
        if isinstance(metric, SaturationMetric) and metric.low >= metric.high:
            raise UserError(f"metrics[{i}]: low = {metric.low!r} is not below high = "
                            f"{metric.high!r}", sweep.where("metrics", i, "high"))
    for i, text in enumerate(spec.trajectories):
        record.append(_signal(system, text, sweep.where("trajectories", i),
                              "trajectories"))
    return list(dict.fromkeys(record))


def _arguments(dist: BaseModel) -> list[Any]:
    return list(getattr(dist, next(iter(type(dist).model_fields))))


def _check_distributions(sweep: Sweep) -> None:
    if sweep.spec.samples is None:
        return
    for name, dist in sweep.spec.samples.parameters.items():
        where = sweep.where("samples", "parameters", name)
        args = _arguments(dist)
        role = f"samples.parameters[{name!r}]"
        if any(isinstance(v, float) and not math.isfinite(v) for v in args):
            raise UserError(f"{role}: the arguments must be finite numbers", where)
        if isinstance(dist, Uniform | Integers) and not args[0] < args[1]:
            raise UserError(f"{role}: low = {args[0]!r} is not below high = {args[1]!r}",
                            where, "write [low, high] with low < high")
        if isinstance(dist, LogUniform) and not 0 < args[0] < args[1]:
            raise UserError(f"{role}: loguniform needs 0 < low < high (got {args})", where)
        if isinstance(dist, Normal) and args[1] < 0:
            raise UserError(f"{role}: the standard deviation {args[1]!r} is negative", where)


def sweep_from_data(data: object, src: Source) -> Sweep:
    spec = _validate(data, src)
    if spec.grid is None and spec.samples is None:
        raise UserError("the sweep has neither grid nor samples", src.where(()),
                        "add grid: {instance.variable: [values]} and/or samples: "
                        "{count, seed, parameters}")
    base_path = (src.base_dir / spec.base)
    if not base_path.is_file():
        raise UserError(f"base scenario {spec.base} ({base_path.resolve()}) not found",
                        src.where(("base",)),
                        f"the path is relative to the sweep file's folder {src.base_dir}")
    base = load_scenario(base_path)
    parameters, runs = expand(spec)
    try:
        system = build_system(_adjusted(base, spec, None, src))
    except UserError as exc:
        if spec.stop is None or "stop" not in exc.message:
            raise
        raise UserError(f"stop: {exc.message}", src.where(("stop",)), exc.fix) from None
    sweep = Sweep(spec, src, base, system, parameters, runs)
    _check_distributions(sweep)
    _check_parameters(sweep)
    record = _check_metrics(sweep)
    # record only what the metrics and trajectories need (the checks above made sure that
    # every name exists, so the system's recording is replaced without building it again)
    sweep.runs = [Run(r.index, {k: _typed(system, k, v) for k, v in r.values.items()})
                  for r in runs]
    sweep.scenario = _adjusted(base, spec, record, src)
    sweep.system = replace(system, scenario=sweep.scenario,
                           record=[VarRef(*name.split(".", 1)) for name in record])
    sweep.record = record
    return sweep


def variable_type(system: System, name: str) -> str:
    inst, var = name.split(".", 1)
    return system.instances[inst].model.variables[var].type


def _typed(system: System, name: str, value: ScalarValue) -> ScalarValue:
    """Real parameters as floats (a grid may say 0 for 0.0), so that columns have one type."""
    if variable_type(system, name) == "Real" and not isinstance(value, bool):
        return float(value)
    return value


def _adjusted(base: Scenario, spec: SweepFile, record: list[str] | None,
              src: Source) -> Scenario:
    """The base scenario with the sweep's stop time and (when given) the recorded signals."""
    update: dict[str, object] = {}
    if spec.stop is not None:
        update["experiment"] = base.experiment.model_copy(update={"stop": spec.stop})
    if record is not None:
        update["output"] = Output.model_validate(
            {"interval": base.output.interval, "record": record, "plot": False})
    scenario = base.model_copy(update=update) if update else base
    if spec.stop is not None and spec.stop <= base.experiment.start:
        raise UserError(f"stop = {spec.stop!r} is not after the base scenario's start "
                        f"{base.experiment.start!r}", src.where(("stop",)))
    return scenario


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file, its base scenario and its FMUs; draw the runs."""
    file = Path(path)
    data, src = parse_yaml(read_input_file(file, "sweep"), file)
    return sweep_from_data(data, src)


def sweep_from_dict(data: Mapping[str, object], base_dir: str | Path | None = None,
                    name: str = "sweep") -> Sweep:
    """Validate a sweep given as Python data (base relative to base_dir)."""
    src = Source(file=None, base_dir=Path(base_dir) if base_dir else Path.cwd(), name=name)
    return sweep_from_data(dict(data), src)
