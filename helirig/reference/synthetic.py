"""Synthetic measurements for parameter estimation, made by the reference model
(:mod:`helirig.reference.model`, scipy DOP853 at 1e-12) — not by the FMU being fitted.

An experiment is a piecewise-constant voltage sequence (seeded), the reference trajectory
sampled every ``dt`` seconds, and Gaussian noise of the angle sensors' size
(SensorNoise: 0.8 mrad on theta, 2.2 mrad on phi) added with its own seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from helirig.reference.model import Params, simulate

FloatArray = NDArray[np.float64]
SIGMA_THETA, SIGMA_PHI = 8.0e-4, 2.2e-3


@dataclass(frozen=True)
class Voltages:
    """u1, u2 held on [times[i], times[i+1])."""

    times: FloatArray
    u1: FloatArray
    u2: FloatArray

    def at(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1)
        return self.u1[i], self.u2[i]


def voltages(seed: int, duration: float, u1: tuple[float, float] = (1.5, 2.6),
             u2: tuple[float, float] = (-3.3, -2.4), hold: tuple[float, float] = (0.8, 2.5)
             ) -> Voltages:
    """A random staircase: levels uniform in the ranges, each held for a uniform time."""
    rng = np.random.default_rng(seed)
    times = [0.0]
    while times[-1] < duration:
        times.append(round(times[-1] + rng.uniform(*hold), 2))
    n = len(times)
    return Voltages(np.array(times), rng.uniform(*u1, n), rng.uniform(*u2, n))


@dataclass(frozen=True)
class Clean:
    """The noise-free reference trajectory of an experiment at its sample times."""

    time: FloatArray
    u1: FloatArray
    u2: FloatArray
    states: FloatArray           # nt x 6, (phi, dphi, theta, dtheta, omega1, omega2)


def clean(p: Params, x0: FloatArray, u: Voltages, duration: float, dt: float = 0.01) -> Clean:
    t = np.round(np.arange(0.0, duration + dt / 2, dt), 10)
    u1, u2 = u.at(t)

    def inputs(tt: float) -> tuple[float, float]:
        a, b = u.at(np.array([tt]))
        return float(a[0]), float(b[0])

    states = simulate(p, x0, t, inputs, breakpoints=u.times[1:])
    return Clean(t, u1, u2, states)


def measured(c: Clean, seed: int, sigma_theta: float = SIGMA_THETA,
             sigma_phi: float = SIGMA_PHI) -> dict[str, FloatArray]:
    """The data file's columns: time, u1, u2, theta and phi with noise."""
    rng = np.random.default_rng(seed)
    return {"time": c.time, "u1": c.u1, "u2": c.u2,
            "theta": c.states[:, 2] + rng.normal(0.0, sigma_theta, c.time.size),
            "phi": c.states[:, 0] + rng.normal(0.0, sigma_phi, c.time.size)}
