"""Parameter files (what ``orchestrate estimate`` writes as parameters.yaml) and a scenario's
``fmus.<name>.parameters_from``: a YAML mapping ``parameters: {NAME: value}`` whose values
become the instance's parameter values (the scenario's own ``parameters:`` entries win):
numbers for Real parameters, true/false for Boolean ones (helirig.identify adds the
reading it chose, ``corrected``)."""

from __future__ import annotations

import math
from pathlib import Path

from orchestrate.errors import Location, UserError, close_matches
from orchestrate.fmi.description import FmuModel, Variable
from orchestrate.scenario.source import parse_yaml, read_input_file


def parameter_values(file: Path, model: FmuModel, instance: str, where: Location
                     ) -> list[tuple[Variable, float | bool]]:
    """The file's parameters as (variable, value) of the instance's FMU; UserError (at the
    file's place, or at `where` for a missing file) when it is not one."""
    if not file.is_file():
        raise UserError(f"parameters_from: parameter file {file} not found", where,
                        "the path is relative to the scenario file; write the file with "
                        "orchestrate estimate")
    data, src = parse_yaml(read_input_file(file, "parameter"), file)
    table = data.get("parameters") if isinstance(data, dict) else None
    if not isinstance(table, dict):
        raise UserError("not a parameter file: expected 'parameters:' with NAME: value lines",
                        Location(file, 1, 1), "write the file with orchestrate estimate")
    out: list[tuple[Variable, float | bool]] = []
    for name, value in table.items():
        at = src.where(("parameters", name), key=True)
        var = model.variables.get(name)
        if var is None or var.causality != "parameter":
            params = [v.name for v in model.variables.values() if v.causality == "parameter"]
            hint = close_matches(name, params)
            raise UserError(f"{name} is not a parameter of {instance} ({model.path.name})", at,
                            hint or "use a parameter file written for this FMU")
        if var.type == "Boolean" and isinstance(value, bool):   # e.g. the model's reading
            out.append((var, value))
            continue
        if var.type != "Real" or isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise UserError(f"{name}: {value!r} is not a finite number for a Real parameter",
                            src.where(("parameters", name)), "write a number")
        out.append((var, float(value)))
    return out
