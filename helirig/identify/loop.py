"""The closed loop around an unknown rig: the reference model with its end stops as the
plant (helirig.reference.stops.simulate_with_stops, DOP853, one communication step at a
time), SensorNoise.fmu and Controller.fmu as Co-Simulation FMUs (fmpy, call by call).

The macro step is orchestrate's Gauss-Seidel step of scenarios/closed_loop.yaml (heli, sensor,
ctrl): over [t_k, t_k+1) the plant is driven by the controller's outputs of the step before;
the sensor is then given the plant's angles at t_k+1 and stepped, the controller the
references at t_k and the sensor's outputs, and stepped. So the loop on Helicopter.fmu
through orchestrate and this loop on the reference model differ only by the plants
(tests/helirig/test_identify.py checks them against each other)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from helirig import ROOT
from helirig.identify.fmu_slave import Slave
from helirig.identify.rig import Rig
from helirig.reference.stops import simulate_with_stops

FloatArray = NDArray[np.float64]
Reference = Callable[[float], float]
BUILD = ROOT / "build"
TS = 0.01
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Log:
    """A closed-loop run: at each communication point t_k the plant's state, the voltages
    applied over [t_k, t_k+1), the measured angles and the references the controller saw in
    the step before, and on_stop (-1, 0, +1)."""

    t: FloatArray
    x: FloatArray           # (n+1, 6): phi, dphi, theta, dtheta, omega1, omega2
    u: FloatArray           # (n+1, 2)
    meas: FloatArray        # (n+1, 2): theta_meas, phi_meas (the sensor's outputs at t_k)
    ref: FloatArray         # (n+1, 2): theta_ref, phi_ref
    on_stop: NDArray[np.int64]

    def columns(self) -> dict[str, FloatArray]:
        return {"time": self.t, "u1": self.u[:, 0], "u2": self.u[:, 1],
                "theta": self.meas[:, 0], "phi": self.meas[:, 1],
                "theta_ref": self.ref[:, 0], "phi_ref": self.ref[:, 1]}


def start_at_rest(rig: Rig) -> FloatArray:
    """On the lower stop, rotors still (the take-off of the rig)."""
    return np.array([0.0, 0.0, rig.stops.theta_min, 0.0, 0.0, 0.0])


def closed_loop(rig: Rig, theta_ref: Reference, phi_ref: Reference, t_end: float,
                controller: Mapping[str, float | int | bool], x0: FloatArray | None = None,
                build: Path = BUILD) -> Log:
    """Run the controller (Controller.fmu with these parameters) on the rig from x0 (default:
    at rest on the lower stop) for t_end seconds."""
    x = start_at_rest(rig) if x0 is None else np.array(x0, dtype=float)
    n = round(t_end / TS)
    t = np.arange(n + 1) * TS
    xs, us = np.zeros((n + 1, 6)), np.zeros((n + 1, 2))
    meas, refs = np.zeros((n + 1, 2)), np.zeros((n + 1, 2))
    on = np.zeros(n + 1, dtype=np.int64)
    sensor_parameters = {"sigma_phi": 0.0022, "sigma_theta": 0.0008, "Ts": TS,
                         "seed": rig.seed}
    with Slave(build / "SensorNoise.fmu", "sensor", sensor_parameters) as sensor, \
            Slave(build / "Controller.fmu", "ctrl", {"Ts": TS, **controller}) as ctrl:
        sensor.set("phi", x[0])
        sensor.set("theta", x[2])
        sensor.ready()
        m_theta, m_phi = sensor.real("theta_meas", "phi_meas")
        r = (theta_ref(0.0), phi_ref(0.0))
        for name, value in zip(("theta_ref", "phi_ref", "theta_meas", "phi_meas"),
                               (*r, m_theta, m_phi), strict=True):
            ctrl.set(name, value)
        ctrl.ready()
        u = np.array(ctrl.real("u1", "u2"))
        xs[0], meas[0], refs[0] = x, (m_theta, m_phi), r
        for k in range(n):
            us[k] = u
            run = simulate_with_stops(rig.plant, rig.stops, x, [t[k], t[k + 1]],
                                      lambda _t, u=u: (u[0], u[1]), rtol=TOLERANCE,
                                      atol=TOLERANCE)
            x = run.x[-1].copy()
            on[k + 1] = run.on_stop[-1]
            sensor.set("phi", x[0])
            sensor.set("theta", x[2])
            sensor.step(t[k], TS)
            m_theta, m_phi = sensor.real("theta_meas", "phi_meas")
            r = (theta_ref(t[k]), phi_ref(t[k]))
            for name, value in zip(("theta_ref", "phi_ref", "theta_meas", "phi_meas"),
                                   (*r, m_theta, m_phi), strict=True):
                ctrl.set(name, value)
            ctrl.step(t[k], TS)
            u = np.array(ctrl.real("u1", "u2"))
            xs[k + 1], meas[k + 1], refs[k + 1] = x, (m_theta, m_phi), r
        us[n] = u
    return Log(t, xs, us, meas, refs, on)
