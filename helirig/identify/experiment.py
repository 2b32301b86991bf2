"""The experiment logged on an unknown rig and the estimation files for it.

The experiment: the closed loop with the PID (Controller.fmu, mode 0, its printed model,
rotors_at_rest for the take-off), from rest on the lower stop, the θ square wave 0 / −0.5 rad
(15 s half-period) and the φ step of 0.5 rad at 5 s, 60 s: what the rig's operator runs
anyway (scenarios/closed_loop.yaml with the take-off). Logged as the rig logs it: the
voltages the controller sent and the measured angles, every 10 ms (the data format of
orchestrate estimate, docs/estimation.md).

The estimation: Helicopter.fmu alone driven by the logged voltages, its outputs theta and phi
fitted. The arm is open-loop unstable near hover (+3.35 1/s), so one simulation of the whole
minute from one initial state cannot follow the data: the record after the take-off is cut
into windows of 2.5 s, each an experiment with all its initial states free. The
reading of the model, a Boolean, cannot be fitted: both readings are fitted and the lower
cost is kept."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from helirig import ROOT
from helirig.design.scenario import phi_reference, theta_reference
from helirig.identify.loop import BUILD, Log, closed_loop
from helirig.identify.rig import NOMINAL, UNCERTAIN, Rig

T_END = 60.0
PID = {"rotors_at_rest": True}
SIGMA = {"heli.theta": 8.0e-4, "heli.phi": 2.2e-3}      # SensorNoise's defaults
STATES = ("phi", "dphi", "theta", "dtheta", "omega1", "omega2")
#: the record fitted: windows of 2.5 s after the take-off (about 1.5 s), each fitted from its
#: own initial state (over 2.5 s an initial error of the unstable arm grows 4400-fold)
WINDOWS = tuple((t0, t0 + 2.5) for t0 in np.arange(3.0, 23.0 - 1e-9, 2.5))
TOLERANCE = 1e-8
MAX_ITERATIONS = 600
#: the free parameters' bounds: the campaign's ranges, widened by half
BOUNDS = {"l_w": (0.05, 0.14), "C1": (1.5e-5, 3.5e-5), "C2": (0.9e-6, 2.3e-6),
          "T1": (0.6, 1.6), "T2": (0.18, 0.5)}


CHIRP = ROOT / "scenarios" / "identification" / "chirp.csv"


def chirp_reference(path: Path = CHIRP) -> Callable[[float], float]:
    """The theta reference of scenarios/identification/takeoff_chirp.yaml (held samples)."""
    table = np.loadtxt(path, delimiter=",", skiprows=1)

    def theta_ref(t: float) -> float:
        k = int(np.searchsorted(table[:, 0], t + 1e-9, side="right")) - 1
        return float(table[max(k, 0), 1])
    return theta_ref


def log_experiment(rig: Rig, build: Path = BUILD, t_end: float = T_END,
                   experiment: str = "takeoff_square") -> Log:
    """The closed-loop experiment of scenarios/identification/<experiment>.yaml on the rig:
    takeoff_square (the theta square wave) or takeoff_chirp."""
    theta_ref = {"takeoff_square": theta_reference,
                 "takeoff_chirp": chirp_reference()}[experiment]
    return closed_loop(rig, theta_ref, phi_reference, t_end, PID, build=build)


def write_data(log: Log, path: Path,
               windows: Sequence[tuple[float, float]] = WINDOWS) -> Path:
    """The part of the log the windows fit as a data file of orchestrate estimate: time, u1,
    u2 (the voltages sent), theta, phi (measured), each value the shortest repr that reads
    back to the same double (orchestrate reads input files up to 256 KiB: the whole minute
    of all columns would not fit)."""
    columns = {k: v for k, v in log.columns().items() if k in ("time", "u1", "u2", "theta",
                                                               "phi")}
    keep = within(columns["time"], min(a for a, _ in windows), max(b for _, b in windows))
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    lines = [",".join(names)]
    lines += [",".join(repr(float(columns[n][i])) for n in names) for i in np.flatnonzero(keep)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def within(t: np.ndarray, a: float, b: float) -> np.ndarray:
    """Which of the sample times t lie in the window [a, b] (to 1e-9 s)."""
    return np.asarray((t >= a - 1e-9) & (t <= b + 1e-9))


def rotor_guess(t: np.ndarray, u: np.ndarray, k: float, tau: float) -> np.ndarray:
    """The rotor speed the motor model (16) with nominal k, T makes of the logged voltages:
    a start for the fit (the speeds are not measured)."""
    w = np.zeros_like(u)
    for i in range(1, u.size):
        a = np.exp(-(t[i] - t[i - 1]) / tau)
        w[i] = a * w[i - 1] + (1.0 - a) * u[i - 1] / k
    return w


def estimation_file(data: Path, scenario: Path, log: Log, folder: Path,
                    windows: Sequence[tuple[float, float]] = WINDOWS,
                    multistart: int = 0,
                    max_iterations: int = MAX_ITERATIONS) -> dict[str, Any]:
    """The estimation file (as a mapping, paths relative to folder) for the logged data:
    l_w, C1, C2, T1, T2 free from their printed values; the record cut into short windows,
    each an experiment of its own with every initial state free from start_guess."""
    experiments = [{
        "name": f"w{i:02d}", "data": _relative(data, folder),
        "inputs": {"heli.u1": "u1", "heli.u2": "u2"},
        "outputs": {"heli.theta": "theta", "heli.phi": "phi"}, "sigma": dict(SIGMA),
        "start": start_guess(log, t0), "free_start": list(STATES),
        "window": [float(t0), float(t1)]} for i, (t0, t1) in enumerate(windows)]
    return {
        "description": "the unknown rig's parameters from its logged closed-loop experiment",
        "scenario": _relative(scenario, folder), "instance": "heli",
        "parameters": {n: {"start": float(getattr(NOMINAL, n)), "min": BOUNDS[n][0],
                           "max": BOUNDS[n][1]} for n in UNCERTAIN},
        "experiments": experiments,
        "method": {"tolerance": TOLERANCE, "max_iterations": max_iterations,
                   "multistart": multistart}}


def start_guess(log: Log, t0: float) -> dict[str, float]:
    """Where the fit starts the state at t0: the measured angles, rates 0, the rotor speeds
    the motor model makes of the logged voltages (rotor_guess)."""
    k = round(t0 / (log.t[1] - log.t[0]))
    w1 = rotor_guess(log.t, log.u[:, 0], NOMINAL.k1, NOMINAL.T1)
    w2 = rotor_guess(log.t, log.u[:, 1], NOMINAL.k2, NOMINAL.T2)
    return {"phi": float(log.meas[k, 1]), "dphi": 0.0, "theta": float(log.meas[k, 0]),
            "dtheta": 0.0, "omega1": float(w1[k]), "omega2": float(w2[k])}


def plant_scenario(reading: bool, start: dict[str, float],
                   build: Path = BUILD) -> dict[str, Any]:
    """Helicopter.fmu alone in the given reading, the model being fitted (end stops off: the
    fitted record stays clear of the stops), starting from `start`."""
    return {"description": f"Helicopter.fmu, {'corrected' if reading else 'printed'} reading",
            "fmus": {"heli": {"path": str((build / "Helicopter.fmu").resolve()),
                              "parameters": {"corrected": reading}, "start": start}},
            "experiment": {"start": 0.0, "stop": T_END, "step": 0.01}}


def _relative(path: Path, folder: Path) -> str:
    try:
        return str(path.resolve().relative_to(folder.resolve()))
    except ValueError:
        return str(path.resolve())
