"""A sweep checked against its base scenario's FMUs: the base system (recording only what
the metrics and trajectories need), every swept name and value, the metrics and the
distributions; loading a sweep file."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from orchestrate.errors import Location, UserError
from orchestrate.run.system import System, VarRef, build_system, models_of, resolve
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.schema import Output, ScalarValue, Scenario
from orchestrate.scenario.source import Source, parse_yaml, read_input_file
from orchestrate.sweep.spec import (
    SCHEMA,
    Integers,
    LogUniform,
    Normal,
    RmsErrorMetric,
    Run,
    SaturationMetric,
    StepMetric,
    SweepFile,
    Uniform,
    draw,
    expand,
    parameter_stream,
)
from orchestrate.sweep.start import StartFrom, check_start

RESERVED_COLUMNS = ("run", "status", "error")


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
    start: StartFrom | None = None               # start_from (orchestrate.sweep.start)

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
    resolve(text, models_of(system.instances), where, role, recordable=True)
    return text


def _check_name(system: System, name: str, where: Location, role: str) -> None:
    """instance.variable names a variable of the system."""
    resolve(name, models_of(system.instances), where, role, ("parameter",))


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
    spec = SCHEMA.validate(data, src)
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
    sweep.start = check_start(spec, system, src)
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
    return sweep_from_data(dict(data), Source.of_data(base_dir, name))
