"""The campaign of unknown rigs (docs/identification.md): every rig of the robustness
campaign's draws (helirig.identify.rig.campaign_rigs, both readings), each identified from
its own logged experiment, its LQG redesigned, and the identified LQG and the printed-model
LQG run on it from rest on the lower stop; on dask (a LocalCluster, or a scheduler).

The experiment logged is the printed-model LQG's run itself (its take-off, the θ square wave
and the φ step): the PID's take-off leaves the arm on a stop during the fitted record on 41
of the 200 rigs (thrown onto the upper stop, and on corrected rigs held there by rotor 2),
the LQG's on none.

For speed the rigs here are Helicopter.fmu with the rig's parameters and end stops on, in
orchestrate's loop with SensorNoise.fmu (the rig's seed) and Controller.fmu: the loop
around the reference model equals it to 1e-9 rad (tests/helirig/test_identify.py), far below
the sensors' noise, and costs 100 times more."""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from helirig import ROOT
from helirig.design.closed_loop_figures import figures
from helirig.identify.experiment import SIGMA, T_END, within, write_data
from helirig.identify.loop import BUILD, Log
from helirig.identify.record import RigResult, append_record, read_record
from helirig.identify.rig import UNCERTAIN, Rig
from helirig.identify.worked import (
    LQG_PRINTED,
    LQG_TAKEOFF,
    choose_reading,
    final_cost,
    fit_readings,
    identified_values,
    redesign,
)
from helirig.reference.stops import Stops
from orchestrate import run_scenario, scenario_from_dict

#: the campaign's record: four windows of 2.5 s after the take-off (the phi step at 5 s, the
#: theta step to -0.5 rad at 15 s and after it, where the readings' lever arms differ), half
#: the worked example's eight: every parameter still to well under 1 % (docs/identification.md)
CAMPAIGN_WINDOWS = ((3.0, 5.5), (13.0, 15.5), (15.5, 18.0), (18.0, 20.5))
#: the short version's record (CI)
SHORT_WINDOWS = ((3.0, 5.5), (15.5, 18.0), (18.0, 20.5))

#: further starts (Latin hypercube over the bounds) when no reading's fit from Table 1 ends
#: at the noise's level (NOISE_LEVEL): the growing horizon over 0.5 s, 1 s and 2.5 s takes
#: the fit from Table 1 to the optimum on the rigs tried; the second try is the fallback
MULTISTART = 2
#: a fit is at the noise's level when its cost (half the sum of squared weighted residuals)
#: is under N / 2 + NOISE_LEVEL standard deviations of it, sqrt(2 N) / 2, for N residuals
NOISE_LEVEL = 6.0
#: evaluations per stage of the growing horizon (0.5 s, 1 s, 2.5 s): the fits of the right
#: reading take 40-170 each; a fit that needs more ends where it is (its cost compared)
CAMPAIGN_ITERATIONS = 300
#: a window is fitted only when the measured arm stays this far from both stops (rad)
STOP_MARGIN = 0.02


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


def at_noise_level(cost: float, residuals: int) -> bool:
    """Whether a fit's cost is what the noise alone gives (NOISE_LEVEL standard deviations)."""
    return cost < residuals / 2 + NOISE_LEVEL * math.sqrt(2 * residuals) / 2


def clear_of_the_stops(log: Log, windows: Sequence[tuple[float, float]], stops: Stops,
                       margin: float = STOP_MARGIN) -> list[tuple[float, float]]:
    """The windows in which the measured arm stays `margin` clear of both stops (the fitted
    model has no stops: a window on a stop would be fitted with a model that cannot rest)."""
    theta = log.meas[:, 0]
    keep = []
    for a, b in windows:
        inside = within(log.t, a, b)
        if np.all((theta[inside] > stops.theta_min + margin)
                  & (theta[inside] < stops.theta_max - margin)):
            keep.append((a, b))
    return keep


def one_rig(rig: Rig, build: Path = BUILD,
            windows: Sequence[tuple[float, float]] = CAMPAIGN_WINDOWS) -> RigResult:
    """Everything for one rig, in a temporary folder (a dask task): the printed-model LQG's
    take-off and references on the rig, which is also the logged experiment; both readings
    fitted from Table 1 on the windows clear of the stops; when neither ends at the noise's
    level, both again with MULTISTART further starts; the reading whose fit ended lower
    kept, the LQG redesigned on it and run on the rig."""
    began = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"identify-{rig.name}-") as tmp:
        folder = Path(tmp)
        run = run_on_rig(rig, LQG_PRINTED, folder / "printed", build)
        printed = figures(run)
        log = logged(run)
        windows = clear_of_the_stops(log, windows, rig.stops)
        common: dict[str, Any] = {"noise_cost": math.nan, "multistart": False}
        if not windows:
            return RigResult(rig, None, {}, {}, {}, printed, "the arm was on a stop in "
                             "every window", seconds=time.perf_counter() - began, **common)
        data = write_data(log, folder / "experiment.csv", windows)
        residuals = len(SIGMA) * sum(int(np.count_nonzero(within(log.t, a, b)))
                                     for a, b in windows)
        results = fit_readings(folder, log, data, build, windows, 0, CAMPAIGN_ITERATIONS,
                               "0")
        reading = choose_reading(results, final_cost)
        fallback = reading is None or not at_noise_level(final_cost(results[reading]),
                                                         residuals)
        if fallback:
            results = fit_readings(folder, log, data, build, windows, MULTISTART,
                                   CAMPAIGN_ITERATIONS, str(MULTISTART))
            reading = choose_reading(results, final_cost)
        costs = {r: final_cost(res) for r, res in results.items()}
        common = {"noise_cost": residuals / 2, "multistart": fallback,
                  "converged": reading is not None
                  and results[reading].get("status") == "converged"}
        if reading is None:
            return RigResult(rig, None, {}, costs, {}, printed, "no estimate converged",
                             seconds=time.perf_counter() - began, **common)
        values = identified_values(results, reading)
        parameters = folder / "parameters.yaml"
        parameters.write_text(yaml.safe_dump({"parameters": values}))
        design = redesign(parameters, folder / "lqg.yaml", build / "Helicopter.fmu")
        identified = figures(run_on_rig(rig, {**design, **LQG_TAKEOFF}, folder / "id", build))
        estimates = {k: float(v) for k, v in values.items() if k != "corrected"}
        return RigResult(rig, reading, estimates, costs, identified, printed,
                         seconds=time.perf_counter() - began, **common)


def run_campaign(rigs: list[Rig], workers: int | None = None, scheduler: str | None = None,
                 build: Path = BUILD,
                 windows: Sequence[tuple[float, float]] = CAMPAIGN_WINDOWS,
                 record: Path | None = None) -> list[RigResult]:
    """one_rig for every rig on dask (workers local processes, or the scheduler's cluster);
    workers = 0: in this process. With record (a JSON-lines file) every rig's result is
    appended as it finishes, and the rigs already in it are not run again."""
    done = {r.rig.name: r for r in read_record(record, rigs)} if record else {}
    todo = [r for r in rigs if r.name not in done]
    out = [done[r.name] for r in rigs if r.name in done]

    def keep(result: RigResult) -> None:
        out.append(result)
        if record is not None:
            append_record(record, result)
    if workers == 0:
        for r in todo:
            keep(one_rig(r, build, windows))
    elif todo:
        from distributed import as_completed

        from orchestrate.sweep.execute import dask_client

        with dask_client(workers, scheduler) as client:
            futures = client.map(one_rig, todo, build=build, windows=windows, pure=False)
            for future in as_completed(futures):
                keep(future.result())
    order = {r.name: i for i, r in enumerate(rigs)}
    return sorted(out, key=lambda r: order[r.rig.name])
