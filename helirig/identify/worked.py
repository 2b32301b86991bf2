"""The whole path on one unknown rig (docs/identification.md): log the experiment, estimate
the parameters in both readings (orchestrate estimate, its documented estimate.json and
parameters.yaml), keep the reading with the lower cost, redesign the LQG on the identified
model, and run the three controllers on the rig."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from helirig import ROOT
from helirig.design import lqg
from helirig.design.scenario import phi_reference, theta_reference
from helirig.identify.experiment import (
    MAX_ITERATIONS,
    T_END,
    WINDOWS,
    estimation_file,
    log_experiment,
    plant_scenario,
    start_guess,
    write_data,
)
from helirig.identify.loop import BUILD, Log, closed_loop
from helirig.identify.rig import Rig
from helirig.identify.targets import log_figures

#: the take-off from rest of the LQG needs the prefilter restart closer to the arm than the
#: default 0.2 rad (docs/identification.md, "The LQG's take-off")
LQG_TAKEOFF = {"rotors_at_rest": True, "ereset_theta": 0.05}
PID_PRINTED: dict[str, Any] = {"rotors_at_rest": True}
LQG_PRINTED: dict[str, Any] = {"mode": 1, **LQG_TAKEOFF}


@dataclass
class Identified:
    """The estimates of one rig: per reading the estimate.json, the reading kept and its
    parameters (with `corrected`)."""

    results: dict[bool, dict[str, Any]]
    reading: bool
    parameters: dict[str, float | bool]
    parameters_file: Path


def run_estimate(file: Path, out: Path) -> dict[str, Any]:
    """orchestrate estimate FILE --out OUT --no-plot; its estimate.json (status failed when
    the command did not write one)."""
    done = subprocess.run([sys.executable, "-m", "orchestrate", "estimate", str(file),
                           "--out", str(out), "--no-plot"], cwd=ROOT, capture_output=True,
                          text=True)
    result = out / "estimate.json"
    if not result.is_file():
        return {"status": "failed", "message": (done.stderr or done.stdout).strip()}
    data: dict[str, Any] = json.loads(result.read_text(encoding="utf-8"))
    return data


def cost_of(result: dict[str, Any]) -> float:
    """An estimate's cost; infinite when it failed or did not converge."""
    if result.get("status") != "converged":
        return float("inf")
    return float(result["cost"])


def final_cost(result: dict[str, Any]) -> float:
    """Where a fit ended, converged or not (infinite when it failed): an upper bound of the
    reading's optimum, so a converged fit far above the noise does not win against one the
    evaluation limit stopped at it (the campaign's rule)."""
    if result.get("status") not in ("converged", "not converged"):
        return float("inf")
    return float(result["cost"])


def choose_reading(results: dict[bool, dict[str, Any]],
                   cost: Callable[[dict[str, Any]], float] = cost_of) -> bool | None:
    """The reading whose fit has the lower cost (None: both infinite); by default only
    converged fits count (cost_of)."""
    costs = {r: cost(res) for r, res in results.items()}
    best = min(costs, key=lambda r: costs[r])
    return None if costs[best] == float("inf") else best


def identified_values(results: dict[bool, dict[str, Any]],
                      reading: bool) -> dict[str, float | bool]:
    """The estimates of the reading kept, and the reading, as parameters.yaml holds them."""
    values: dict[str, float | bool] = {n: float(e["value"]) for n, e in
                                       results[reading]["parameters"].items()}
    values["corrected"] = reading
    return values


def fit_readings(folder: Path, log: Log, data: Path, build: Path = BUILD,
                 windows: Sequence[tuple[float, float]] = WINDOWS, multistart: int = 0,
                 max_iterations: int = MAX_ITERATIONS, tag: str = "") -> dict[bool, dict[str, Any]]:
    """Both readings estimated on the windows of the data file: per reading its plant
    scenario, estimation file and estimate.json in folder (names ending in tag)."""
    results: dict[bool, dict[str, Any]] = {}
    for reading in (False, True):
        name = ("corrected" if reading else "printed") + tag
        scenario = folder / f"plant_{name}.yaml"
        start = start_guess(log, windows[0][0])
        scenario.write_text(yaml.safe_dump(plant_scenario(reading, start, build),
                                           sort_keys=False), encoding="utf-8")
        file = folder / f"estimate_{name}.yaml"
        file.write_text(yaml.safe_dump(estimation_file(data, scenario, log, folder, windows,
                                                       multistart, max_iterations),
                                       sort_keys=False), encoding="utf-8")
        results[reading] = run_estimate(file, folder / f"estimate_{name}")
    return results


def identify(rig: Rig, folder: Path, build: Path = BUILD) -> Identified:
    """Log the rig's experiment into folder, estimate in both readings, keep the better."""
    folder.mkdir(parents=True, exist_ok=True)
    log = log_experiment(rig, build)
    data = write_data(log, folder / "data" / "experiment.csv")
    results = fit_readings(folder, log, data, build)
    reading = choose_reading(results)
    if reading is None:
        raise RuntimeError(f"{rig.name}: no estimate converged: "
                           + "; ".join(str(r.get("message", r.get("status")))
                                       for r in results.values()))
    values = identified_values(results, reading)
    path = folder / "parameters.yaml"
    path.write_text(yaml.safe_dump({"parameters": values}, sort_keys=False), encoding="utf-8")
    return Identified(results, reading, values, path)


def redesign(parameters: Path, out: Path, fmu: Path | None = None) -> dict[str, Any]:
    """The LQG designed on the identified model (python -m helirig.design lqg --parameters
    PARAMETERS --out OUT): Controller.fmu's parameters, its model's among them."""
    model = lqg.read_parameters(parameters)
    d = lqg.design_at(lqg.hover_model(fmu, parameters=model))
    out.write_text(lqg.parameter_yaml(d, f"python -m helirig.design lqg --parameters "
                                         f"{parameters} --out {out}", model),
                   encoding="utf-8")
    table: dict[str, Any] = yaml.safe_load(out.read_text(encoding="utf-8"))["parameters"]
    return table


def compare(rig: Rig, controllers: dict[str, dict[str, Any]], build: Path = BUILD,
            t_end: float = T_END) -> dict[str, dict[str, float]]:
    """The figures of each controller on the rig, from rest on the lower stop."""
    return {name: log_figures(closed_loop(rig, theta_reference, phi_reference, t_end, c,
                                          build=build))
            for name, c in controllers.items()}
