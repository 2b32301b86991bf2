"""The helicopter reference cases: parameters, initial state and input signals.

Each case is integrated by tools/make_references.py with the independent reference model
(tools/reference_model.py, DOP853 at 1e-12) and written in the FMI cross-check layout;
the matching validation scenario feeds the same input table to Helicopter.fmu.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

Inputs = Callable[[float], tuple[float, float]]

HOVER_U1, HOVER_U2 = 2.7926, -3.9833   # hover voltages at theta = 0, report as printed


def _steps(*changes: tuple[float, float, float]) -> Inputs:
    """(u1, u2) switching at the given times (right-continuous), 0 before the first."""
    def u(t: float) -> tuple[float, float]:
        value = (0.0, 0.0)
        for t_switch, u1, u2 in changes:
            if t >= t_switch - 1e-9:
                value = (u1, u2)
        return value
    return u


def _sines(t: float) -> tuple[float, float]:
    return (HOVER_U1 + 0.8 * math.sin(2.0 * t), HOVER_U2 + 2.0 * math.sin(1.3 * t + 0.4))


@dataclass(frozen=True)
class ReferenceCase:
    name: str
    description: str
    inputs: Inputs
    parameters: dict[str, float | bool] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    stop: float = 10.0
    step: float = 0.01
    # validation tolerances per signal: abs in the signal's unit, rel of its range
    abs_tol: dict[str, float] = field(default_factory=lambda: {
        "phi": 1e-6, "dphi": 1e-6, "theta": 1e-6, "dtheta": 1e-6,
        "omega1": 1e-5, "omega2": 1e-5})
    rel_tol: float = 1e-6


CASES: tuple[ReferenceCase, ...] = (
    ReferenceCase("helicopter_free_motion",
                  "rotors off; the arm swings and the axle turns from a moving start",
                  _steps(), start={"theta": 0.4, "dphi": 0.8, "dtheta": -0.5}),
    ReferenceCase("helicopter_voltage_steps",
                  "voltage steps on both motors from rest",
                  _steps((0.0, 1.0, 0.0), (1.0, 4.0, -2.0), (2.5, 2.5, -6.0), (6.0, 2.9, -3.0)),
                  start={"theta": -0.3}),
    ReferenceCase("helicopter_sine_voltages",
                  "sinusoidal voltages about the hover voltages, sampled and held every 0.01 s",
                  _sines, start={"omega1": HOVER_U1 / 0.01, "omega2": HOVER_U2 / 0.0139}),
    ReferenceCase("helicopter_lw_min",
                  "counterweight at the near end of its range, l_w = 0.0705 m",
                  _steps((0.0, 3.0, -1.0), (4.0, 2.0, -4.0)), parameters={"l_w": 0.0705},
                  start={"theta": 0.2, "omega1": 200.0}),
    ReferenceCase("helicopter_lw_max",
                  "counterweight at the far end of its range, l_w = 0.119 m",
                  _steps((0.0, 3.5, -4.0), (5.0, 2.5, -2.0)), parameters={"l_w": 0.119},
                  start={"theta": -0.6, "omega2": -100.0}),
    ReferenceCase("helicopter_corrected_steps",
                  "both errata corrected (corrected = true), voltage steps",
                  _steps((0.0, 2.0, -3.0), (1.5, 3.0, -5.0), (5.0, 2.66, -3.79)),
                  parameters={"corrected": True}, start={"theta": 0.1, "dphi": 0.2}),
    ReferenceCase("helicopter_corrected_free_motion",
                  "both errata corrected, rotors off, from a moving start",
                  _steps(), parameters={"corrected": True},
                  start={"theta": 0.8, "dphi": -1.0, "dtheta": 0.3}),
)
