"""The estimation file: its schema (pydantic) and its part of the error messages (the shared
translation is orchestrate.scenario.schema_errors; errors say ``fit.yaml:12:5`` like scenario
files). docs/estimation.md documents every key. Checks that need the FMU or the data files are
made by orchestrate.estimate.problem and orchestrate.estimate.data at the positions the source
recorded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field

from orchestrate.errors import UserError
from orchestrate.scenario.schema_errors import FileSchema, Loc, Strict
from orchestrate.scenario.schema_errors import description as field_description
from orchestrate.scenario.source import Source, parse_yaml, read_input_file


class ParameterSpec(Strict):
    start: float = Field(description="the first guess (a number between min and max)")
    min: float = Field(description="lower bound (a finite number below max)")
    max: float = Field(description="upper bound (a finite number above min)")


class ExperimentSpec(Strict):
    name: str = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*$",
                      description="the experiment's name (letters, digits, _ and -)")
    data: str = Field(description="CSV file, relative to the estimation file: a 'time' column "
                                  "and one column per signal, named in the header")
    inputs: dict[str, str] = Field(
        default_factory=dict, description="instance.input: data column driving it (held from "
                                          "each sample to the next)")
    outputs: dict[str, str] = Field(min_length=1, description="instance.output: data column "
                                                               "to fit")
    sigma: dict[str, float] = Field(description="instance.output: the measurement noise's "
                                                "standard deviation (a number > 0)")
    start: dict[str, float] = Field(default_factory=dict,
                                    description="state: known initial value")
    free_start: list[str] = Field(default_factory=list,
                                  description="states whose initial values are estimated for "
                                              "this experiment")
    window: list[float] | None = Field(None, min_length=2, max_length=2,
                                       description="[t0, t1]: only the samples in this time "
                                                   "window (default: all)")


class Method(Strict):
    shooting: Literal["single", "multiple"] = Field(
        "single", description="single: one simulation per experiment; multiple: segments of "
                              "`segment` seconds with free initial states and continuity "
                              "residuals")
    segment: float | None = Field(None, gt=0, description="multiple shooting: the segments' "
                                                          "length in seconds (a number > 0)")
    horizon: Literal["growing", "full"] = Field(
        "growing", description="growing: fit the first 2.5 s, 5 s, ... of the data before "
                               "all of it (each from the last); full: all at once")
    horizon_start: float | None = Field(
        None, gt=0, description="growing: the first window in seconds (default 2.5, or a "
                                "fifth of the longest experiment when that is shorter)")
    jacobian: Literal["auto", "sensitivities", "finite-differences"] = Field(
        "auto", description="auto: sensitivities for a Model Exchange FMU, else finite "
                            "differences of whole Co-Simulation runs")
    multistart: int = Field(0, ge=0, le=1000, description="further starts spread over the "
                                                         "bounds (Latin hypercube), 0: none")
    seed: int = Field(0, ge=0, description="seed of the multistart's Latin hypercube")
    tolerance: float = Field(1e-10, gt=0, lt=1e-3, description="relative and absolute "
                                                              "tolerance of the integration")
    max_iterations: int = Field(100, ge=1, description="most trust-region iterations per start")


class CandidateSpec(Strict):
    name: str = Field(pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*$",
                      description="the candidate's name (letters, digits, _ and -)")
    scenario: str = Field(description="the experiment as a scenario, relative to this file: "
                                      "an open loop with stimuli or a closed loop, holding the "
                                      "estimated instance; run once at the start values")
    outputs: list[str] = Field(min_length=1, description="instance.output signals that "
                                                         "would be measured")
    sigma: dict[str, float] = Field(description="instance.output: the measurement noise's "
                                                "standard deviation (a number > 0)")
    free_start: list[str] = Field(default_factory=list,
                                  description="states whose initial values would be "
                                              "estimated too")
    window: list[float] | None = Field(None, min_length=2, max_length=2,
                                       description="[t0, t1]: the part that would be fitted "
                                                   "(default: all)")
    segment: float | None = Field(None, gt=0, description="multiple shooting's segments "
                                                          "[s]: each with all its initial "
                                                          "states free (default: one)")


class EstimationFile(Strict):
    description: str = Field("", description="one line saying what is fitted")
    scenario: str = Field(description="the scenario (FMUs, fixed parameters), relative to "
                                      "this file")
    instance: str = Field(description="the instance whose parameters are estimated")
    parameters: dict[str, ParameterSpec] = Field(
        min_length=1, description="the free parameters: NAME: {start, min, max}")
    experiments: list[ExperimentSpec] = Field(default_factory=list,
                                              description="the experiments (data files)")
    candidates: list[CandidateSpec] = Field(
        default_factory=list, description="experiments to compare before any is run "
                                          "(--design): {name, scenario, outputs, sigma, "
                                          "free_start, window}")
    limits: dict[str, Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        default_factory=dict, description="instance.variable: [low, high] the rig allows "
                                          "(--design flags a candidate that leaves them)")
    validation: list[str] = Field(default_factory=list,
                                  description="names of experiments only predicted, not fitted")
    method: Method = Field(default_factory=Method,
                           description="{multistart: N, seed: S, tolerance: T}")


def _model_at(loc: Sequence[str | int]) -> Any:
    if not loc:
        return EstimationFile
    if loc[0] == "parameters" and len(loc) == 2:
        return ParameterSpec
    if loc[0] == "experiments" and len(loc) == 2:
        return ExperimentSpec
    if loc[0] == "method" and len(loc) == 1:
        return Method
    if loc[0] == "candidates" and len(loc) == 2:
        return CandidateSpec
    return None


def _field_fix(raw_loc: Loc, loc: Loc, raw: Any) -> str | None:
    model = _model_at(loc[:-1]) if loc else None
    if model is None and len(loc) >= 2:
        model = _model_at(loc[:-2])
        what = field_description(model, loc[-2])
        return f"{loc[-2]}: {what}" if what else None
    what = field_description(model, loc[-1] if loc else None)
    return f"{loc[-1]}: {what}" if what else None


SCHEMA: FileSchema[EstimationFile] = FileSchema(
    model=EstimationFile, what="estimation file", whole="the estimation file",
    example="scenarios/estimation/swing.yaml", strip=tuple,
    model_at=lambda raw_loc, loc, raw: _model_at(loc), field_fix=_field_fix,
    special=lambda err, loc, src, raw: None)


def _check(spec: EstimationFile, src: Source) -> None:
    """What the schema cannot say: bounds with room, positive sigmas, names that exist."""
    for name, p in spec.parameters.items():
        where = src.where(("parameters", name))
        if not (math.isfinite(p.min) and math.isfinite(p.max) and p.min < p.max):
            raise UserError(f"parameter {name}: min {p.min:g} and max {p.max:g} leave no room",
                            where, "give finite bounds with min < max")
        if not (math.isfinite(p.start) and p.min <= p.start <= p.max):
            raise UserError(f"parameter {name}: start {p.start:g} is not within "
                            f"[{p.min:g}, {p.max:g}]", src.where(("parameters", name, "start")),
                            "choose a start between min and max")
    if not spec.experiments and not spec.candidates:
        raise UserError("the file has neither experiments nor candidates", src.where(()),
                        "add experiments: [{name, data, inputs, outputs, sigma}] to fit, or "
                        "candidates: [{name, scenario, outputs, sigma}] to compare (--design)")
    _check_candidates(spec, src)
    names = [e.name for e in spec.experiments]
    for i, e in enumerate(spec.experiments):
        if names.index(e.name) != i:
            raise UserError(f"experiment name {e.name!r} is used twice",
                            src.where(("experiments", i, "name")), "give each a unique name")
        for signal, s in e.sigma.items():
            if not (math.isfinite(s) and s > 0):
                raise UserError(f"sigma of {signal} is {s:g}: it must be a number > 0",
                                src.where(("experiments", i, "sigma", signal)),
                                "give the measurement noise's standard deviation")
            if signal not in e.outputs:
                raise UserError(f"sigma names {signal}, which is not among the outputs",
                                src.where(("experiments", i, "sigma", signal), key=True),
                                "outputs: " + ", ".join(e.outputs))
        for signal in e.outputs:
            if signal not in e.sigma:
                raise UserError(f"output {signal} has no sigma",
                                src.where(("experiments", i, "sigma")),
                                f"add {signal}: <standard deviation> under sigma")
        if e.window is not None and not e.window[0] < e.window[1]:
            raise UserError(f"window {e.window} is empty",
                            src.where(("experiments", i, "window")), "write [t0, t1], t0 < t1")
    m = spec.method
    if m.shooting == "multiple" and m.segment is None:
        raise UserError("multiple shooting needs the segments' length",
                        src.where(("method", "shooting")), "add segment: <seconds> to method")
    if m.shooting == "single" and m.segment is not None:
        raise UserError("segment is for multiple shooting", src.where(("method", "segment")),
                        "add shooting: multiple, or remove segment")
    for i, name in enumerate(spec.validation):
        if name not in names:
            raise UserError(f"validation names {name!r}, which is no experiment",
                            src.where(("validation", i)), "experiments: " + ", ".join(names))
    if spec.experiments and all(e.name in spec.validation for e in spec.experiments):
        raise UserError("every experiment is a validation experiment: nothing to fit",
                        src.where(("validation",)), "leave at least one experiment to fit")


def _check_candidates(spec: EstimationFile, src: Source) -> None:
    names = [c.name for c in spec.candidates]
    for i, c in enumerate(spec.candidates):
        at = ("candidates", i)
        if names.index(c.name) != i:
            raise UserError(f"candidate name {c.name!r} is used twice", src.where((*at, "name")),
                            "give each a unique name")
        for signal in c.outputs:
            if signal not in c.sigma:
                raise UserError(f"output {signal} has no sigma", src.where((*at, "sigma")),
                                f"add {signal}: <standard deviation> under sigma")
        for signal, value in c.sigma.items():
            if signal not in c.outputs:
                raise UserError(f"sigma names {signal}, which is not among the outputs",
                                src.where((*at, "sigma", signal), key=True),
                                "outputs: " + ", ".join(c.outputs))
            if not (math.isfinite(value) and value > 0):
                raise UserError(f"sigma of {signal} is {value:g}: it must be a number > 0",
                                src.where((*at, "sigma", signal)),
                                "give the measurement noise's standard deviation")
        if c.window is not None and not c.window[0] < c.window[1]:
            raise UserError(f"window {c.window} is empty", src.where((*at, "window")),
                            "write [t0, t1], t0 < t1")
    for signal, (lo, hi) in spec.limits.items():
        if not lo < hi:
            raise UserError(f"limits of {signal}: [{lo:g}, {hi:g}] is empty",
                            src.where(("limits", signal)), "write [low, high], low < high")


def load_estimation(file: Path) -> tuple[EstimationFile, Source]:
    """Read and check an estimation file; UserError (file:line:col and the fix) when wrong."""
    data, src = parse_yaml(read_input_file(file, "estimation"), file)
    spec = SCHEMA.validate(data, src)
    _check(spec, src)
    return spec, src


