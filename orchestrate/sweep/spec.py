"""The sweep file: its schema (pydantic), its part of the error messages (the shared
translation is orchestrate.scenario.schema_errors; errors say ``sweep.yaml:12:5``, like scenario
files) and the expansion into runs (grid x samples). docs/sweeps.md documents every key.

Runs are drawn here, once, on the client: the grid is a full factorial in file order (the
last parameter varies fastest); samples come from numpy's Generator, one stream per
parameter seeded with (seed, CRC-32 of the parameter's name), so adding or removing a
sampled parameter leaves the draws of the others unchanged. With both a grid and samples
every grid point is combined with every sample: run = grid_point * count + sample.
"""

from __future__ import annotations

import itertools
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    Tag,
)

from orchestrate.errors import UserError, close_matches
from orchestrate.scenario.schema import ScalarValue
from orchestrate.scenario.schema_errors import (
    SCALAR_TAGS,
    ErrorDict,
    FileSchema,
    Loc,
    Strict,
    dotted,
    shown_input,
)
from orchestrate.scenario.schema_errors import description as field_description
from orchestrate.scenario.source import Source

NAME_RE = r"^[A-Za-z_][A-Za-z0-9_]*$"

# ---- distributions ------------------------------------------------------------------------

Pair = Annotated[list[float], Field(min_length=2, max_length=2)]


class Uniform(Strict):
    uniform: Pair = Field(description="[low, high]: uniform on [low, high)")


class LogUniform(Strict):
    loguniform: Pair = Field(description="[low, high] with 0 < low < high: log-uniform")


class Normal(Strict):
    normal: Pair = Field(description="[mean, standard deviation]")


class Integers(Strict):
    integers: Annotated[list[StrictInt], Field(min_length=2, max_length=2)] = Field(
        description="[low, high]: integers low <= n < high, uniformly (for Integer "
                    "parameters such as seeds)")


class Choice(Strict):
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


class Samples(Strict):
    count: int = Field(ge=1, description="number of random samples (an integer >= 1)")
    seed: int = Field(ge=0, description="seed of the random draws (an integer >= 0)")
    parameters: dict[str, Distribution] = Field(
        min_length=1, description="mapping instance.variable -> distribution, e.g. "
                                  "{uniform: [low, high]}, {normal: [mean, std]}, "
                                  "{integers: [low, high]}, {loguniform: [low, high]}, "
                                  "{choice: [a, b, ...]}")


# ---- metrics ------------------------------------------------------------------------------

MetricName = Annotated[str, Field(pattern=NAME_RE)]


class _Metric(Strict):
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


class ExtremeMetric(_Window):
    kind: Literal["min", "max"]


class StdMetric(_Window):
    kind: Literal["std"]


class SaturationMetric(_Metric):
    kind: Literal["saturation_time"]
    low: float = Field(description="lower limit of the signal")
    high: float = Field(description="upper limit of the signal")


class FinalValueMetric(_Metric):
    kind: Literal["final_value"]


# the metric types, listed once
MetricSpec = (RmsErrorMetric | StepMetric | PeakAbsMetric | PeakDeviationMetric
              | ExtremeMetric | StdMetric | SaturationMetric | FinalValueMetric)
Metric = Annotated[MetricSpec, Field(discriminator="kind")]
METRIC_CLASSES: dict[str, type[BaseModel]] = {
    kind: member for member in get_args(MetricSpec)
    for kind in get_args(member.model_fields["kind"].annotation)}
METRIC_KINDS = tuple(METRIC_CLASSES)


# ---- the file -----------------------------------------------------------------------------


class SweepOutput(Strict):
    dir: str | None = Field(None, description="folder for the results, relative to the sweep "
                                              "file (default: results/<sweep name>/ in the "
                                              "current directory)")
    parquet: bool = Field(True, description="also write the table as Parquet (needs "
                                            "pyarrow; true/false)")
    plot: bool = Field(True, description="write the summary PNG (true/false)")


class TrimStart(Strict):
    instance: str = Field(description="the instance trimmed per run, e.g. heli")
    fix: dict[str, float] = Field(default_factory=dict,
                                  description="state or input -> value held by the trim "
                                              "(orchestrate trim's --fix)")
    free: Annotated[list[str], Field(min_length=1)] = Field(
        description="the states or inputs solved for (orchestrate trim's --free)")
    bound: dict[str, Pair] = Field(default_factory=dict,
                                   description="free unknown -> [low, high] allowed "
                                               "(orchestrate trim's --bound)")
    tolerance: float = Field(1e-9, gt=0, description="largest |dx/dt| accepted (default "
                                                     "1e-9)")


class RestStart(Strict):
    instance: str = Field(description="the instance that starts at rest on its lower stop, "
                                      "e.g. heli")


class SweepFile(Strict):
    description: str | None = Field(None, description="free text")
    base: str = Field(description="the base scenario file, relative to the sweep file")
    stop: float | None = Field(None, gt=0, description="replaces experiment.stop of the base "
                                                       "scenario (a number of seconds)")
    grid: dict[str, Annotated[list[ScalarValue], Field(min_length=1)]] | None = Field(
        None, description="mapping instance.variable -> list of values; every combination "
                          "is run")
    samples: Samples | None = Field(None, description="{count, seed, parameters}")
    start_from: Literal["trim", "rest"] | None = Field(
        None, description="where every run starts: trim (each run at its own trim point, "
                          "the trim: key) or rest (on the lower end stop with the rotors "
                          "still, the rest: key); default the base scenario's start values")
    trim: TrimStart | None = Field(None, description="{instance, fix, free, bound, "
                                                     "tolerance}: the trim of every run "
                                                     "(with start_from: trim)")
    rest: RestStart | None = Field(None, description="{instance}: the instance at rest "
                                                     "(with start_from: rest)")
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
        if i == 2 and loc[0] == "grid" and element in SCALAR_TAGS:
            continue
        out.append(element)
    return tuple(out)


def _model_at(loc: Sequence[str | int], raw: Any) -> Any:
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
    if loc[0] == "trim" and len(loc) == 1:
        return TrimStart
    if loc[0] == "rest" and len(loc) == 1:
        return RestStart
    if loc[0] == "metrics" and len(loc) == 2 and isinstance(loc[1], int):
        try:
            kind = raw["metrics"][loc[1]].get("kind")
        except (AttributeError, IndexError, KeyError, TypeError):
            return None
        return METRIC_CLASSES.get(str(kind))
    return None



def _dotted(loc: Sequence[str | int]) -> str:
    return dotted(loc, "the sweep")


def _special(err: ErrorDict, loc: Loc, src: Source, raw: Any) -> UserError | None:
    kind = err["type"]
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
    if loc[:1] == ("grid",) and len(loc) == 3:
        return UserError(f"{_dotted(loc)}: a grid value must be a number, an integer, "
                         f"true/false or text{shown_input(err)}", src.where(loc),
                         _field_fix(tuple(err["loc"]), loc, raw))
    return None


def _field_fix(raw_loc: Loc, loc: Loc, raw: Any) -> str | None:
    model = _model_at(loc[:-1], raw) if loc else None
    what = field_description(model, loc[-1] if loc else None)
    return f"{loc[-1]}: {what}" if what else None


SCHEMA: FileSchema[SweepFile] = FileSchema(
    model=SweepFile, what="sweep file", whole="the sweep", example="scenarios/sweep_lw.yaml",
    strip=_strip, model_at=lambda raw_loc, loc, raw: _model_at(loc, raw),
    field_fix=_field_fix, special=_special)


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
