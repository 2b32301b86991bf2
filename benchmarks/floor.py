"""The floor of benchmark (a): the closed loop of scenarios/closed_loop.yaml as a bare,
hand-written Gauss-Seidel loop of exactly the FMI calls the orchestrator makes, with every
argument prepared as a ctypes object once, values moved between the FMUs by ctypes element
copies, and every value recorded at every step with one numpy row copy.

Instances are made with fmpy's FMU2Slave (the initialisation uses its public methods); the
step loop calls the C functions of the library fmpy loaded (``FMU2Slave.dll``, as
orchestrate/fmi/v2.py does; tests/orchestrate/fmi/test_v2.py pins that attribute).
Nothing of orchestrate is used, so the floor is an independent replay: its trajectory must
equal the orchestrator's bit for bit (benchmarks/run.py checks it).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import time
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave

HELI_OUT = ("phi", "dphi", "theta", "dtheta", "omega1", "omega2", "F1", "F2", "tau_phi",
            "tau_theta", "E_kin", "E_pot", "E", "p_phi")
SENSOR_OUT = ("phi_meas", "theta_meas")
CTRL_OUT = ("u1", "u2")
HELI_IN = ("u1", "u2")
SENSOR_IN = ("phi", "theta")
CTRL_IN = ("theta_ref", "phi_ref", "theta_meas", "phi_meas")


class _Fmu:
    def __init__(self, path: Path, name: str):
        md = fmpy.read_model_description(str(path))
        self.folder = fmpy.extract(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self.folder,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(loggingOn=False)
        self.component = ctypes.c_void_p(self.slave.component)

    def raw(self, function: str) -> Any:
        f = self.slave.dll[function]
        f.restype = ctypes.c_int
        f.argtypes = None
        return f

    def set(self, values: dict[str, Any]) -> None:
        for kind, setter in (("Real", self.slave.setReal), ("Integer", self.slave.setInteger),
                             ("Boolean", self.slave.setBoolean)):
            names = [n for n in values if self.types[n] == kind]
            if names:
                setter([self.vr[n] for n in names], [values[n] for n in names])

    def vrs(self, names: tuple[str, ...]) -> ctypes.Array[ctypes.c_uint]:
        return (ctypes.c_uint * len(names))(*(self.vr[n] for n in names))

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


def _square(t: np.ndarray, period: float, first: float, second: float) -> np.ndarray:
    x = t / period
    return np.where(x - np.floor(x + 1e-9) < 0.5 - 1e-9, first, second)


def run_floor(fmus: dict[str, Path], scenario: dict[str, Any]) -> tuple[float, np.ndarray]:
    """(wall time of the step loop, recorded theta of the helicopter at every point)."""
    exp = scenario["experiment"]
    step, stop, tol = exp["step"], exp["stop"], exp.get("tolerance")
    n = round(stop / step)
    entries = scenario["fmus"]
    heli, sensor, ctrl = (_Fmu(fmus[m], name) for m, name in (
        ("Helicopter", "heli"), ("SensorNoise", "sensor"), ("Controller", "ctrl")))
    try:
        # one float64 bus: outputs, then inputs; ctypes arrays are views into it
        layout = [("ho", len(HELI_OUT)), ("so", len(SENSOR_OUT)), ("co", len(CTRL_OUT)),
                  ("hi", len(HELI_IN)), ("si", len(SENSOR_IN)), ("ci", len(CTRL_IN))]
        bus = np.zeros(sum(size for _, size in layout))
        views: dict[str, Any] = {}
        offset = 0
        for name, size in layout:
            views[name] = (ctypes.c_double * size).from_buffer(bus, offset * 8)
            offset += size
        ho, so, co, hi, si, ci = (views[k] for k in ("ho", "so", "co", "hi", "si", "ci"))
        H_IN, H_OUT = heli.vrs(HELI_IN), heli.vrs(HELI_OUT)
        S_IN, S_OUT = sensor.vrs(SENSOR_IN), sensor.vrs(SENSOR_OUT)
        C_IN, C_OUT = ctrl.vrs(CTRL_IN), ctrl.vrs(CTRL_OUT)
        n2, n4, n14 = ctypes.c_size_t(2), ctypes.c_size_t(4), ctypes.c_size_t(14)
        hset, hstep, hget = (heli.raw(f) for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        sset, sstep, sget = (sensor.raw(f) for f in ("fmi2SetReal", "fmi2DoStep",
                                                     "fmi2GetReal"))
        cset, cstep, cget = (ctrl.raw(f) for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        hc, sc, cc = heli.component, sensor.component, ctrl.component

        # the reference signals of closed_loop.yaml at every communication point
        times = np.arange(n + 1) * step
        theta_ref = _square(times, 30.0, 0.0, -0.5).tolist()
        phi_ref = np.where(times >= 5.0 - 1e-9 * 5.0, 0.5, 0.0).tolist()

        # initialisation, as the orchestrator does it (docs/scenario.md)
        for fmu, name in ((heli, "heli"), (sensor, "sensor"), (ctrl, "ctrl")):
            fmu.slave.setupExperiment(tolerance=tol, startTime=0.0, stopTime=stop)
            fmu.set({**entries[name].get("parameters", {}), **entries[name].get("start", {})})
        for fmu in (heli, sensor, ctrl):
            fmu.slave.enterInitializationMode()
        hset(hc, H_IN, n2, hi)
        hget(hc, H_OUT, n14, ho)
        si[0], si[1] = ho[0], ho[2]
        sset(sc, S_IN, n2, si)
        sget(sc, S_OUT, n2, so)
        ci[0], ci[1], ci[2], ci[3] = theta_ref[0], phi_ref[0], so[1], so[0]
        cset(cc, C_IN, n4, ci)
        cget(cc, C_OUT, n2, co)
        for fmu in (heli, sensor, ctrl):
            fmu.slave.exitInitializationMode()
        hget(hc, H_OUT, n14, ho)
        sget(sc, S_OUT, n2, so)
        cget(cc, C_OUT, n2, co)

        rows = np.empty((n + 1, bus.size))
        rows[0] = bus
        h = ctypes.c_double(step)
        t = ctypes.c_double(0.0)
        true = ctypes.c_int(1)
        t0 = time.perf_counter()
        for k in range(n):
            t.value = k * step
            hi[0] = co[0]
            hi[1] = co[1]
            if hset(hc, H_IN, n2, hi) > 1 or hstep(hc, t, h, true) > 1 \
                    or hget(hc, H_OUT, n14, ho) > 1:
                raise RuntimeError(f"heli failed at t = {k * step}")
            si[0] = ho[0]
            si[1] = ho[2]
            if sset(sc, S_IN, n2, si) > 1 or sstep(sc, t, h, true) > 1 \
                    or sget(sc, S_OUT, n2, so) > 1:
                raise RuntimeError(f"sensor failed at t = {k * step}")
            ci[0] = theta_ref[k]
            ci[1] = phi_ref[k]
            ci[2] = so[1]
            ci[3] = so[0]
            if cset(cc, C_IN, n4, ci) > 1 or cstep(cc, t, h, true) > 1 \
                    or cget(cc, C_OUT, n2, co) > 1:
                raise RuntimeError(f"ctrl failed at t = {k * step}")
            rows[k + 1] = bus
        wall = time.perf_counter() - t0
    finally:
        for fmu in (heli, sensor, ctrl):
            fmu.close()
    theta = rows[:, HELI_OUT.index("theta")]
    if not np.all(np.isfinite(theta)) or math.isnan(theta[-1]):
        raise RuntimeError("the floor's closed loop diverged")
    return wall, theta
