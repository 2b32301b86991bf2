"""A co-simulation master for FMI 2.0 and FMI 3.0 co-simulation FMUs, built on fmpy.

Its folders follow the data flow, each stage importing only the ones before it:
errors, paths < fmi < scenario < run < results < validation < control, sweep < cli.

From Python::

    from orchestrate import run_scenario
    result = run_scenario("scenarios/closed_loop.yaml")      # files + structured array
    result.data["heli.theta"]

For repeated runs on live instances (reset between runs)::

    from orchestrate import Instances, build_system, load_scenario, simulate
    system = build_system(load_scenario("scenarios/closed_loop.yaml"))
    with Instances(system) as live:
        for seed in range(10):
            run = simulate(system, live, overrides={"sensor.seed": seed})

The scenario format is documented in docs/scenario.md.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from orchestrate.errors import Location, UserError
    from orchestrate.fmi.names import FmuFailure
    from orchestrate.results.files import RunResult, run_scenario, run_system
    from orchestrate.run.runner import RunData, simulate
    from orchestrate.run.system import Instances, System, build_system
    from orchestrate.scenario.load import load_scenario
    from orchestrate.scenario.schema import Scenario, scenario_from_dict

# the public API, imported when first used (so that the command line, which imports
# orchestrate.cli, builds its parser without loading the library)
_HOMES = {
    "FmuFailure": "fmi.names", "Location": "errors", "UserError": "errors",
    "RunData": "run.runner", "RunResult": "results.files", "run_scenario": "results.files",
    "run_system": "results.files", "simulate": "run.runner",
    "Scenario": "scenario.schema", "scenario_from_dict": "scenario.schema",
    "load_scenario": "scenario.load",
    "Instances": "run.system", "System": "run.system", "build_system": "run.system",
}

__all__ = [
    "FmuFailure",
    "Instances",
    "Location",
    "RunData",
    "RunResult",
    "Scenario",
    "System",
    "UserError",
    "build_system",
    "load_scenario",
    "run_scenario",
    "run_system",
    "scenario_from_dict",
    "simulate",
]


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(importlib.import_module(f"orchestrate.{_HOMES[name]}"), name)
    raise AttributeError(f"module 'orchestrate' has no attribute {name!r}")
