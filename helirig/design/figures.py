"""Figures of merit of a closed-loop run of :mod:`helirig.design.simulate`: the steps of the
references (``orchestrate.results.metrics.step_response``: rise time between the interpolated 10 %
and 90 % crossings, overshoot, 2 % settling), tracking error, actuator use and the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from helirig.design.scenario import HALF_PERIOD, PHI_STEP, PHI_STEP_TIME, THETA_LOW, THETA_STOP, TS
from helirig.design.simulate import Run
from orchestrate.results.metrics import StepResponse, step_response


@dataclass
class Figures:
    name: str
    theta_steps: list[StepResponse]
    theta_rms: list[float]  # rad, last 5 s of each half period
    phi_step: StepResponse | None
    phi_disturbance: float  # rad, max |phi - phi_ref| after the theta steps began
    theta_min: float
    theta_max: float
    u1_range: tuple[float, float]
    u2_range: tuple[float, float]
    saturated: float  # fraction of samples with an output at a limit
    u_noise: tuple[float, float]  # V, std of u1, u2 over the last 5 s of [0, 15)
    u_init: tuple[float, float]  # V, ctrl_init output
    start_kick: float  # V, max |u - u_init| over the first second (both channels)
    takeoff: dict[str, float] | None = None


def _step(t: np.ndarray, y: np.ndarray, t0: float, t1: float, y0: float,
          y1: float) -> StepResponse:
    """The step y0 -> y1 of the reference at t0, evaluated on the samples in [t0, t1)."""
    return step_response(t, y, t0, y0, y1, end=t1 - 0.5 * TS)


def figures(run: Run) -> Figures:
    t, x, u = run.t, run.x, run.u
    th, ph = x[:, 2], x[:, 0]
    sat = float(np.mean((u[:, 0] <= 0.0 + 1e-12) | (u[:, 0] >= 10.0 - 1e-12)
                        | (u[:, 1] <= -10.0 + 1e-12) | (u[:, 1] >= 0.0 - 1e-12)))
    quiet = (t >= 10.0) & (t < 15.0)
    u_noise = (float(np.std(u[quiet, 0])), float(np.std(u[quiet, 1])))
    first = t < 1.0
    kick = float(np.max(np.abs(u[first] - np.array(run.u_init))))
    start = (run.u_init, kick)
    u_ranges = ((float(u[:, 0].min()), float(u[:, 0].max())),
                (float(u[:, 1].min()), float(u[:, 1].max())))
    if run.case.takeoff:
        lift = np.where(th > THETA_STOP + 1e-3)[0]
        t_lift = float(t[lift[0]]) if lift.size else math.inf
        to = {"t_liftoff": t_lift,
              "theta_final": float(np.mean(th[t >= t[-1] - 2.0])),
              "phi_max_abs": float(np.max(np.abs(ph))),
              "phi_final": float(np.mean(ph[t >= t[-1] - 2.0]))}
        sf = _step(t, th, 0.0, t[-1] + TS, THETA_STOP, 0.0)
        return Figures(run.case.name, [sf], [], None, math.nan, run.theta_min, run.theta_max,
                       *u_ranges, sat, u_noise, *start, to)
    steps = []
    levels = [0.0, THETA_LOW, 0.0, THETA_LOW]
    for i in range(1, 4):
        t0 = i * HALF_PERIOD
        steps.append(_step(t, th, t0, t0 + HALF_PERIOD, levels[i - 1], levels[i]))
    rms = []
    for i in range(4):
        win = (t >= (i + 1) * HALF_PERIOD - 5.0) & (t < (i + 1) * HALF_PERIOD)
        rms.append(float(np.sqrt(np.mean((th[win] - levels[i]) ** 2))))
    phi_sf = _step(t, ph, PHI_STEP_TIME, HALF_PERIOD, 0.0, PHI_STEP)
    dist = float(np.max(np.abs(ph[t >= HALF_PERIOD] - PHI_STEP)))
    return Figures(run.case.name, steps, rms, phi_sf, dist, run.theta_min, run.theta_max,
                   *u_ranges, sat, u_noise, *start)
