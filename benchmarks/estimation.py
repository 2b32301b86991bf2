"""(i) parameter estimation: the same fit by forward sensitivities (orchestrate estimate) and
by finite differences of whole simulations, the way tools that wrap a simulator do it (every
Jacobian costs one more simulation per free quantity):
  (i)  whole Co-Simulation runs through orchestrate's master (compiled step loop, the FMU's
       embedded DOPRI5 at the same tolerance; ``method.jacobian: finite-differences``);
  (i') scipy ``least_squares(jac='2-point')`` on the compiled kernel's plain simulations (the
       sensitivities' own integrator without the sensitivities: the cheapest simulation
       there is).
All use the same growing horizon, tolerance, bounds, scaling and stopping rule, so the
ratios are the price of the Jacobian alone. Data: the reference model (helirig.reference,
not the FMU) with the angle sensors' noise; parameters 12-18 % off the printed values, which
are the start.

(j) the size the issue names: five parameters and one free initial state per experiment,
three experiments of 20 s of 10 ms data, fitted by ``orchestrate estimate``'s code path.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks.common import ROOT, Row, seconds

PRINTED = {"C1": 2.5e-5, "T1": 1.1, "D1": 2.9e-7, "C2": 1.58e-6, "T2": 0.33}
OFF = {"C1": 1.12, "T1": 0.85, "D1": 1.15, "C2": 0.90, "T2": 1.18}


def _problem(fmus: dict[str, Path], tmp: Path, names: list[str], count: int,
             duration: float) -> Any:
    from helirig.reference.model import Params
    from helirig.reference.synthetic import clean, measured, voltages
    from orchestrate.estimate.data import write_table
    from orchestrate.estimate.problem import build_problem
    from orchestrate.estimate.spec import load_estimation

    scenario = yaml.safe_load((ROOT / "scenarios" / "open_loop.yaml").read_text())
    scenario["fmus"]["heli"]["path"] = str(fmus["Helicopter"])
    (tmp / "open_loop.yaml").write_text(yaml.safe_dump(scenario))
    truth = Params().replace(**{n: PRINTED[n] * OFF[n] for n in names})
    experiments = []
    for k in range(count):
        dtheta = 0.05 * (k - 1)
        x0 = np.array([0.0, 0.0, -2.2293, dtheta, 200.0, -205.3])
        c = clean(truth, x0, voltages(60 + k, duration), duration)
        write_table(tmp / f"e{k}.csv", measured(c, 600 + k))
        experiments.append({
            "name": f"e{k}", "data": f"e{k}.csv", "inputs": {"heli.u1": "u1", "heli.u2": "u2"},
            "outputs": {"heli.theta": "theta", "heli.phi": "phi"},
            "sigma": {"heli.theta": 8e-4, "heli.phi": 2.2e-3},
            "start": {"theta": -2.2293, "omega1": 200.0, "omega2": -205.3},
            "free_start": ["dtheta"]})
    spec = {"scenario": "open_loop.yaml", "instance": "heli",
            "parameters": {n: {"start": PRINTED[n], "min": 0.4 * PRINTED[n],
                               "max": 2.5 * PRINTED[n]} for n in names},
            "experiments": experiments}
    (tmp / "fit.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    return build_problem(*load_estimation(tmp / "fit.yaml"))


def _fd_fit(problem: Any) -> tuple[np.ndarray, int, float]:
    """The same fit with least_squares(jac='2-point') on whole simulations; (solution,
    simulations, seconds)."""
    from orchestrate.estimate.fit import fit
    from orchestrate.estimate.sensitivities import Bank

    tgt = problem.target
    began = time.perf_counter()
    with Bank(tgt.definition.model, tgt.iface, tgt.values, problem.parameters, 0.0, "fd",
              sensitivities=False) as bank:
        result = fit(problem, bank, finite_differences=True)
    return result.theta, result.simulations, time.perf_counter() - began


def _master_fit(problem: Any) -> tuple[np.ndarray, int, float]:
    """The same fit by forward differences of whole Co-Simulation runs (the master)."""
    import dataclasses

    from orchestrate.estimate.problem import cosim_target
    from orchestrate.estimate.run import estimate_problem
    from orchestrate.run.system import build_system

    tgt = problem.target
    cs = cosim_target(build_system(tgt.system.scenario), problem.spec.instance)
    began = time.perf_counter()
    result = estimate_problem(dataclasses.replace(problem, target=cs))
    return result.theta, result.simulations, time.perf_counter() - began


def bench_estimation(fmus: dict[str, Path], short: bool) -> list[Row]:
    from orchestrate.estimate.run import estimate_problem

    names = ["C1", "T1"] if short else list(PRINTED)
    count, duration = (1, 3.0) if short else (3, 20.0)
    with tempfile.TemporaryDirectory(prefix="bench-estimate-") as name:
        problem = _problem(fmus, Path(name), names, count, duration)
        began = time.perf_counter()
        result = estimate_problem(problem)
        sens_seconds = time.perf_counter() - began
        master_theta, master_sims, master_seconds = _master_fit(problem)
        fd_theta, fd_sims, fd_seconds = _fd_fit(problem)

    def gap(theta: np.ndarray) -> float:
        """Largest difference of the scaled quantities (value / |start|, initial states
        in their units), relative to max(1, |q|)."""
        return float(np.max(np.abs(theta - result.theta) / np.maximum(np.abs(result.theta),
                                                                       1.0)))
    size = (f"{len(names)} parameters + {count} free initial states, {count} x {duration:g} s "
            "of 10 ms data")
    ratio, ratio_kernel = master_seconds / sens_seconds, fd_seconds / sens_seconds
    return [
        Row(f"(i) estimation, {size}: finite differences of whole Co-Simulation runs "
            "(orchestrate's master) / sensitivities (wall time)", seconds(sens_seconds),
            seconds(master_seconds), f"{ratio:.2f}x", ">= 3x",
            f"simulations: sensitivities {result.simulations}, finite differences "
            f"{master_sims}; optima differ by {gap(master_theta):.1e} (scaled, largest)",
            value=ratio),
        Row("(i') the same: scipy least_squares(jac='2-point') on the kernel's plain "
            "simulations / sensitivities (wall time)", seconds(sens_seconds),
            seconds(fd_seconds), f"{ratio_kernel:.2f}x", ">= 3x",
            f"simulations: finite differences {fd_sims}; optima differ by "
            f"{gap(fd_theta):.1e}", value=ratio_kernel),
        Row(f"(j) orchestrate estimate, {size}", seconds(sens_seconds), "15 s",
            f"{sens_seconds / 15.0:.2f}x", "<= 1x",
            f"{result.simulations} simulations, {result.best.iterations} iterations",
            value=sens_seconds / 15.0),
    ]
