"""The instance of a scenario that trim and linearize work on, and the point it starts from.

The scenario's parameters and start values of the instance are set before each
initialisation. The starting point: each state's start value (the scenario's ``start:``, else
the FMU's), each input's stimulus at the experiment's start time, else its start value (so a
connected input keeps its start value: the instance is taken out of its loop).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.control.evaluator import (
    EvaluationError,
    Evaluator,
    Interface,
    NotLinearizable,
    SetupError,
    interface,
)
from orchestrate.errors import Location, UserError, close_matches
from orchestrate.fmi.description import Variable
from orchestrate.run.checks import declared_variables
from orchestrate.run.system import InstanceDef, System, build_system
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.point import OperatingPoint
from orchestrate.scenario.schema import ScalarValue, Scenario
from orchestrate.scenario.stimuli import evaluate

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Target:
    """One instance of a validated scenario, with its interface and starting point."""

    system: System
    instance: str
    iface: Interface
    time: float
    x0: FloatArray
    u0: FloatArray

    @property
    def definition(self) -> InstanceDef:
        return self.system.instances[self.instance]

    @property
    def values(self) -> list[tuple[Variable, ScalarValue]]:
        return self.definition.values

    @property
    def fmu_name(self) -> str:
        return self.definition.model.path.name

    @property
    def where(self) -> Location:
        return self.system.scenario.where("fmus", self.instance, key=True)

    def evaluator(self) -> Evaluator:
        return Evaluator(self.definition.model, self.iface, self.values, self.time,
                         self.instance)

    def problem(self, exc: EvaluationError, what: str, where: Location, fix: str
                ) -> UserError:
        """The UserError for an evaluation that failed: at the instance's entry when the FMU
        rejected the scenario's values, else `what` at `where` with `fix`."""
        if isinstance(exc, SetupError):
            return UserError(f"{self.instance}: the FMU rejects the scenario's values: {exc}",
                             self.where, f"correct the value under fmus.{self.instance}."
                                         "parameters or start")
        return UserError(f"{what}: {exc}", where, fix)

    def unit(self, name: str) -> str:
        var = self.definition.model.variables.get(name)
        return var.unit or "" if var is not None else ""

    def bounds(self, name: str) -> tuple[float, float]:
        """The min and max the FMU declares for a variable, its own or its declared type's,
        as the checks before a run read them (checks.declared_variables; infinite when
        none)."""
        d = declared_variables(self.definition.model).get(name)
        if d is None:
            return -math.inf, math.inf
        return (-math.inf if d.min is None else d.min, math.inf if d.max is None else d.max)

    def parameters(self) -> dict[str, ScalarValue]:
        """The parameter values the scenario sets on the instance."""
        return {v.name: x for v, x in self.values if v.causality == "parameter"}

    def apply(self, point: OperatingPoint, file: Path | None) -> tuple[FloatArray, FloatArray]:
        """x0, u0 with the point's values; UserError for a name that is no state or input."""
        x, u = self.x0.copy(), self.u0.copy()
        states, inputs = self.iface.names("states"), self.iface.names("inputs")
        for table, names, vector, what in ((point.states, states, x, "state"),
                                           (point.inputs, inputs, u, "input")):
            for name, value in table.items():
                if name not in names:
                    hint = close_matches(name, names)
                    raise UserError(f"{name!r} is not {'an' if what == 'input' else 'a'} {what} "
                                    f"of {self.instance} ({self.fmu_name})", Location(file),
                                    (hint + " " if hint else "") + f"{what}s: "
                                    + ", ".join(names))
                vector[names.index(name)] = value
        return x, u


def _start(var: Variable, values: Mapping[str, ScalarValue]) -> float:
    value = values.get(var.name, var.start_value)
    return float(value) if isinstance(value, int | float) else 0.0


def target(scenario: Scenario | str | Path, instance: str | None,
           finite_differences: bool = False) -> Target:
    """The instance `instance` of a scenario (a Scenario or its file; None: its only
    instance), checked; UserError when it does not exist or its FMU cannot be evaluated at a
    point."""
    loaded = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return target_in_system(build_system(loaded, cosimulation=False), instance,
                            finite_differences)


def target_in_system(system: System, instance: str | None,
                     finite_differences: bool = False) -> Target:
    """The instance `instance` of a built system (its values as the system has them: a
    sweep's run sets its draw's values first, System.with_values); UserError as target()."""
    loaded = system.scenario
    names = list(system.instances)
    if instance is None:
        if len(names) != 1:
            raise UserError(f"the scenario has {len(names)} instances; say which one",
                            Location(loaded.file), "add --instance NAME, one of "
                                                   + ", ".join(names))
        instance = names[0]
    if instance not in system.instances:
        hint = close_matches(instance, names)
        raise UserError(f"--instance {instance!r}: the scenario has no such instance",
                        Location(loaded.file), (hint + " " if hint else "") + "instances: "
                        + ", ".join(names))
    definition = system.instances[instance]
    try:
        iface = interface(definition.model, finite_differences)
    except NotLinearizable as exc:
        raise UserError(f"instance {instance}: {exc.message}",
                        loaded.where("fmus", instance, "path"), exc.fix) from None
    values = {v.name: x for v, x in definition.values}
    x0 = np.array([_start(v, values) for v in iface.states], dtype=np.float64)
    u0 = np.array([_start(v, values) for v in iface.inputs], dtype=np.float64)
    t = np.array([system.start])
    for stimulus in system.stimuli:
        if stimulus.target.instance == instance and stimulus.variable in iface.inputs:
            u0[iface.inputs.index(stimulus.variable)] = float(
                evaluate(stimulus.spec, t, stimulus.table)[0])
    return Target(system=system, instance=instance, iface=iface, time=system.start,
                  x0=x0, u0=u0)
