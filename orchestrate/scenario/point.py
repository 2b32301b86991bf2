"""Operating points and their JSON files (what ``orchestrate trim --out`` writes and
``orchestrate linearize --at`` and a scenario's ``start_from`` read).

The file is one JSON object::

    {"instance": "heli",
     "states":  {"phi": 0.0, ..., "omega1": 279.26, ...},   # continuous states
     "inputs":  {"u1": 2.7926, "u2": -3.9833},              # constant input values
     "outputs": {"F1": 1.95, ...},                          # Real outputs there
     "residual": 1.1e-15,                                   # max |dx/dt| there
     ...}                                                   # what trim adds: method, ...

Only "states" and "inputs" are read back; every other key is information. A scenario's
``fmus.<name>.start_from: POINT.json`` makes the states start values and the inputs constant
stimuli (:func:`start_values`; orchestrate.run.system applies them).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrate.errors import Location, UserError, close_matches
from orchestrate.fmi.description import FmuModel, Variable


@dataclass
class OperatingPoint:
    """Values of an instance's states and inputs (and what is known there)."""

    instance: str
    states: dict[str, float]
    inputs: dict[str, float]
    outputs: dict[str, float] = field(default_factory=dict)
    residual: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"instance": self.instance, "states": dict(self.states),
                "inputs": dict(self.inputs), "outputs": dict(self.outputs),
                "residual": self.residual, **self.extra}


def write_point(point: OperatingPoint, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(point.to_json(), indent=2) + "\n", encoding="utf-8")


def _numbers(data: Mapping[str, Any], key: str, file: Path) -> dict[str, float]:
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise UserError(f"{key!r} must be an object of name: number", Location(file),
                        f'write e.g. "{key}": {{"theta": 0.0}}')
    out: dict[str, float] = {}
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise UserError(f"{key}.{name} = {value!r} is not a finite number", Location(file),
                            "write the value as a JSON number")
        out[name] = float(value)
    return out


def read_point(path: Path) -> OperatingPoint:
    """Read an operating-point file; UserError naming the file and the fix when it is not
    one."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError("operating-point file not found", Location(path),
                        "check the path, or write the file with orchestrate trim --out") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read the operating-point file: {exc}", Location(path)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UserError(f"not valid JSON: {exc.msg}", Location(path, exc.lineno, exc.colno),
                        "write the file with orchestrate trim --out") from None
    if not isinstance(data, dict) or ("states" not in data and "inputs" not in data):
        raise UserError("not an operating point: expected a JSON object with \"states\" and "
                        "\"inputs\"", Location(path), "write the file with orchestrate trim --out")
    instance = data.get("instance")
    return OperatingPoint(instance=str(instance) if instance is not None else "",
                          states=_numbers(data, "states", path),
                          inputs=_numbers(data, "inputs", path))


def start_values(file: Path, model: FmuModel, instance: str, where: Location
                 ) -> list[tuple[Variable, float]]:
    """The point's states and inputs as (variable, value) of the instance's FMU, for
    ``start_from``; UserError (at `where`, the scenario's start_from) for a missing file or a
    name the FMU has not or cannot start from."""
    if not file.is_file():
        raise UserError(f"start_from: operating-point file {file} not found", where,
                        "the path is relative to the scenario file; write the file with "
                        "orchestrate trim --out")
    point = read_point(file)
    out: list[tuple[Variable, float]] = []
    for table, what in ((point.states, "state"), (point.inputs, "input")):
        for name, value in table.items():
            var = model.variables.get(name)
            if var is None:
                hint = close_matches(name, list(model.variables))
                raise UserError(f"start_from: {file.name} names {what} {name!r}, which "
                                f"{instance} ({model.path.name}) does not have", where,
                                hint or "use a point written for this FMU")
            if var.type != "Real" or not (var.causality == "input" or (
                    var.settable_before_init and var.causality != "parameter")):
                raise UserError(f"start_from: {file.name} sets {name}, which is no Real input "
                                f"or state of {instance} with a start value", where,
                                "use a point written by orchestrate trim for this FMU")
            out.append((var, value))
    return out
