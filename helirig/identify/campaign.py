"""The campaign of unknown rigs (docs/identification.md): every rig of the robustness
campaign's draws (helirig.identify.rig.campaign_rigs, both readings), each identified from
its own logged experiment, its LQG redesigned, and the identified LQG and the printed-model
LQG run on it from rest on the lower stop; on dask (a LocalCluster, or a scheduler).

For speed the rigs here are Helicopter.fmu with the rig's parameters and end stops on, in
orchestrate's loop with SensorNoise.fmu (the rig's seed) and Controller.fmu: the loop
around the reference model equals it to 1e-9 rad (tests/helirig/test_identify.py), far below
the sensors' noise, and costs 100 times more."""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from helirig import ROOT
from helirig.design.closed_loop_figures import figures
from helirig.identify.experiment import (
    T_END,
    WINDOWS,
    estimation_file,
    plant_scenario,
    start_guess,
    write_data,
)
from helirig.identify.loop import BUILD, Log
from helirig.identify.rig import UNCERTAIN, Rig
from helirig.identify.targets import meets_all
from helirig.identify.worked import (
    LQG_PRINTED,
    LQG_TAKEOFF,
    PID_PRINTED,
    choose_reading,
    cost_of,
    identified_values,
    redesign,
    run_estimate,
)
from orchestrate import run_scenario, scenario_from_dict

#: the short version's record (CI): one window level (theta = 0, the phi step) and two at
#: theta = -0.5 rad after the first theta step, where the readings' lever arms differ
SHORT_WINDOWS = ((3.0, 5.5), (15.5, 18.0), (18.0, 20.5))


#: further starts of every fit (Latin hypercube over the bounds): rigs far from Table 1 leave
#: the fit from Table 1 in a valley (docs/identification.md, the campaign's status)
MULTISTART = 2


@dataclass(frozen=True)
class RigResult:
    """One rig of the campaign: its truth, what was identified, the figures of both LQGs."""

    rig: Rig
    reading: bool | None                    # the reading kept (None: no estimate converged)
    estimates: dict[str, float]
    costs: dict[bool, float]
    identified: dict[str, float]            # figures of the identified LQG
    printed: dict[str, float]               # figures of the printed-model LQG
    error: str = ""

    @property
    def identified_ok(self) -> bool:
        return not self.error and meets_all(self.identified)

    @property
    def printed_ok(self) -> bool:
        return meets_all(self.printed)


def rig_scenario(rig: Rig, controller: dict[str, Any], out: Path, build: Path = BUILD,
                 t_end: float = T_END) -> dict[str, Any]:
    """scenarios/closed_loop.yaml on the rig: its parameters and reading, end stops on, at
    rest on the lower stop with the rotors still, its noise seed; the controller's
    parameters."""
    doc: dict[str, Any] = yaml.safe_load((ROOT / "scenarios" / "closed_loop.yaml")
                                         .read_text(encoding="utf-8"))
    for entry in doc["fmus"].values():
        entry["path"] = str((build / Path(entry["path"]).name).resolve())
    p = rig.plant
    doc["fmus"]["heli"]["parameters"] = {**{n: float(getattr(p, n)) for n in UNCERTAIN},
                                         "corrected": bool(p.corrected), "end_stops": True,
                                         "theta_min": rig.stops.theta_min,
                                         "theta_max": rig.stops.theta_max}
    doc["fmus"]["heli"]["start"] = {"phi": 0.0, "dphi": 0.0, "theta": rig.stops.theta_min,
                                    "dtheta": 0.0, "omega1": 0.0, "omega2": 0.0}
    doc["fmus"]["sensor"]["parameters"]["seed"] = rig.seed
    doc["fmus"]["ctrl"]["parameters"] = {"Ts": 0.01, **controller}
    doc["experiment"]["stop"] = t_end
    doc["output"] = {"interval": 0.01, "dir": str(out), "plot": False}
    return doc


def run_on_rig(rig: Rig, controller: dict[str, Any], out: Path,
               build: Path = BUILD) -> np.ndarray:
    result = run_scenario(scenario_from_dict(rig_scenario(rig, controller, out, build),
                                             name=rig.name), plot=False)
    if not result.ok:
        raise RuntimeError(f"{rig.name}: the run failed: {result.failure}")
    return result.data


def logged(data: np.ndarray) -> Log:
    """The run's record as the rig logs it (voltages sent, angles measured)."""
    t = np.asarray(data["time"])
    x = np.column_stack([data[f"heli.{n}"] for n in
                         ("phi", "dphi", "theta", "dtheta", "omega1", "omega2")])
    return Log(t, x, np.column_stack([data["ctrl.u1"], data["ctrl.u2"]]),
               np.column_stack([data["sensor.theta_meas"], data["sensor.phi_meas"]]),
               np.column_stack([data["ctrl.theta_ref"], data["ctrl.phi_ref"]]),
               np.zeros(t.size, dtype=np.int64))


def one_rig(rig: Rig, build: Path = BUILD,
            windows: Sequence[tuple[float, float]] = WINDOWS) -> RigResult:
    """Everything for one rig, in a temporary folder (a dask task)."""
    with tempfile.TemporaryDirectory(prefix=f"identify-{rig.name}-") as tmp:
        folder = Path(tmp)
        printed = figures(run_on_rig(rig, LQG_PRINTED, folder / "printed", build))
        log = logged(run_on_rig(rig, PID_PRINTED, folder / "experiment", build))
        data = write_data(log, folder / "experiment.csv", windows)
        results = {}
        for reading in (False, True):
            name = "corrected" if reading else "printed"
            scenario = folder / f"plant_{name}.yaml"
            scenario.write_text(yaml.safe_dump(plant_scenario(
                reading, start_guess(log, windows[0][0]), build)))
            file = folder / f"estimate_{name}.yaml"
            file.write_text(yaml.safe_dump(estimation_file(
                data, scenario, log, folder, windows, MULTISTART), sort_keys=False))
            results[reading] = run_estimate(file, folder / f"estimate_{name}")
        costs = {r: cost_of(res) for r, res in results.items()}
        reading = choose_reading(results)
        if reading is None:
            return RigResult(rig, None, {}, costs, {}, printed, "no estimate converged")
        values = identified_values(results, reading)
        parameters = folder / "parameters.yaml"
        parameters.write_text(yaml.safe_dump({"parameters": values}))
        design = redesign(parameters, folder / "lqg.yaml", build / "Helicopter.fmu")
        identified = figures(run_on_rig(rig, {**design, **LQG_TAKEOFF}, folder / "id", build))
        estimates = {k: float(v) for k, v in values.items() if k != "corrected"}
        return RigResult(rig, reading, estimates, costs, identified, printed)


def run_campaign(rigs: list[Rig], workers: int | None = None, scheduler: str | None = None,
                 build: Path = BUILD, windows: Sequence[tuple[float, float]] = WINDOWS
                 ) -> list[RigResult]:
    """one_rig for every rig on dask (workers local processes, or the scheduler's cluster);
    workers = 0: in this process."""
    if workers == 0:
        return [one_rig(r, build, windows) for r in rigs]
    from orchestrate.sweep.execute import dask_client

    with dask_client(workers, scheduler) as client:
        futures = client.map(one_rig, rigs, build=build, windows=windows, pure=False)
        results: list[RigResult] = client.gather(futures)
    return results


def summary(results: list[RigResult]) -> list[str]:
    """The campaign table: per reading the fraction of rigs on which each LQG meets every
    target, and the reading identified correctly."""
    lines = ["| reading | rigs | LQG, printed model: every target | LQG, identified model: "
             "every target | reading identified | failed |", "|---|---|---|---|---|---|"]
    for reading in (False, True):
        group = [r for r in results if r.rig.plant.corrected is reading]
        if not group:
            continue
        n = len(group)
        printed = sum(r.printed_ok for r in group)
        ident = sum(r.identified_ok for r in group)
        right = sum(r.reading is reading for r in group)
        failed = sum(bool(r.error) for r in group)
        lines.append(f"| {'corrected' if reading else 'printed'} | {n} | "
                     f"{100 * printed / n:.0f} % | {100 * ident / n:.0f} % | "
                     f"{right} of {n} | {failed} |")
    return lines
