"""The scenario's FMUs read for a system: each instance's model from its path (read once per
file, its mistakes at the scenario's place), and sized by the structural parameters the
instance's parameters set (FMI 3.0 arrays: docs/scenario.md, "FMI 3.0")."""

from __future__ import annotations

from pathlib import Path

from orchestrate.errors import UserError
from orchestrate.fmi.description import FmuFileError, FmuModel, read_model, structural_range
from orchestrate.run.graph import VarRef
from orchestrate.scenario.schema import Scenario


def fmu_path(scenario: Scenario, name: str) -> Path:
    return (scenario.base_dir / scenario.fmus[name].path).resolve()


def load_model(scenario: Scenario, name: str, cache: dict[Path, FmuModel],
               cosimulation: bool = True) -> FmuModel:
    """The model of the instance's FMU, read once per file (cache), its mistakes at the
    scenario's fmus.<name>.path."""
    path = fmu_path(scenario, name)
    if path in cache:
        return cache[path]
    where = scenario.where("fmus", name, "path")
    written = scenario.fmus[name].path
    try:
        model = read_model(path, cosimulation)
    except FmuFileError as exc:
        if exc.message == "not found" and "build" in Path(written).parts:
            raise UserError(f"FMU {written} ({path}) not found; build the FMUs first: "
                            "python build_fmu.py", where,
                            "run python build_fmu.py in the repository root") from None
        fix = exc.fix
        if exc.message == "not found":
            fix = f"check the path; it is relative to the scenario's folder {scenario.base_dir}"
        raise UserError(f"FMU {written} ({path}) {exc.message}", where, fix) from None
    cache[path] = model
    return model


def sized_model(scenario: Scenario, name: str, model: FmuModel,
                sized: dict[tuple[Path, tuple[tuple[str, int], ...]], FmuModel],
                cosimulation: bool) -> FmuModel:
    """The model with its arrays sized by the structural parameters the instance's
    parameters set (docs/scenario.md, "FMI 3.0", arrays); the model itself without any."""
    entry = scenario.fmus[name]
    sizes: list[tuple[str, int]] = []
    for var_name in sorted(model.structural & set(entry.parameters)):
        value = entry.parameters[var_name]
        where = scenario.where("fmus", name, "parameters", var_name)
        ref = VarRef(name, var_name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise UserError(f"{ref} is a structural parameter: it takes an integer, not "
                            f"{value!r}", where, "write the size as an integer")
        low, high = structural_range(model, var_name)
        if not low <= value <= high:
            raise UserError(f"{ref} = {value!r} is outside the range the FMU declares, "
                            f"[{low}, {high}]", where, f"choose a size in [{low}, {high}]")
        sizes.append((var_name, value))
    if not sizes:
        return model
    key = (model.path, tuple(sizes))
    if key not in sized:
        sized[key] = read_model(model.path, cosimulation, dict(sizes))
    return sized[key]
