"""A co-simulation master for FMI 2.0 co-simulation FMUs, built on fmpy.

From Python::

    from orchestrate import run_scenario
    result = run_scenario("scenarios/closed_loop.yaml")      # files + structured array
    result.data["heli.theta"]

For repeated runs on live instances (fmi2Reset between runs)::

    from orchestrate import Instances, build_system, load_scenario, simulate
    system = build_system(load_scenario("scenarios/closed_loop.yaml"))
    with Instances(system) as live:
        for seed in range(10):
            run = simulate(system, live, overrides={"sensor.seed": seed})

The scenario format is documented in docs/scenario.md.
"""

from orchestrate.errors import FmuFailure, Location, UserError
from orchestrate.runner import RunData, RunResult, run_scenario, run_system, simulate
from orchestrate.scenario import Scenario, load_scenario, scenario_from_dict
from orchestrate.system import Instances, System, build_system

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
