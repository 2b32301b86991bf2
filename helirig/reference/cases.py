"""The helicopter reference cases: parameters, initial state and input signals.

Each case is integrated by helirig/reference/make.py with the independent reference model
(helirig/reference/model.py, DOP853 at 1e-12) and written in the FMI cross-check layout;
the matching validation scenario feeds the same input table to Helicopter.fmu.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

Inputs = Callable[[float], tuple[float, float]]

HANGING = -2.2293      # the stable equilibrium of the printed reading [rad]
U1_SWING, U2_SWING = 2.0, -2.854   # R2's push cancels R1's reaction torque on the axle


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
    return (U1_SWING + 0.5 * math.sin(2.0 * t), U2_SWING + 0.8 * math.sin(1.3 * t + 0.4))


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


# The cases stay on the hanging side of the pivot, where the arm swings instead of looping
# over the top (they run without the end stops); together they cover rotor spin-up, thrust and
# reaction torques, the azimuth coupling and both readings of the report.
CASES: tuple[ReferenceCase, ...] = (
    ReferenceCase("helicopter_free_motion",
                  "rotors off; the arm swings about the hanging equilibrium, the axle turns",
                  _steps(), start={"theta": -1.0, "dphi": 0.8, "dtheta": -0.5}),
    ReferenceCase("helicopter_voltage_steps",
                  "voltage steps on both motors from rest at the hanging equilibrium",
                  _steps((0.0, 1.5, -2.0), (3.0, 2.5, -3.0), (6.0, 1.0, -1.5)),
                  start={"theta": HANGING}),
    ReferenceCase("helicopter_sine_voltages",
                  "sinusoidal voltages about 2 V / -2.854 V, sampled and held every 0.01 s",
                  _sines, start={"theta": HANGING, "omega1": U1_SWING / 0.01,
                                 "omega2": U2_SWING / 0.0139}),
    ReferenceCase("helicopter_lw_min",
                  "counterweight at the near end of its range, l_w = 0.0705 m",
                  _steps((0.0, 2.2, -2.5), (4.0, 1.2, -3.5)), parameters={"l_w": 0.0705},
                  start={"theta": -2.0, "omega1": 150.0}),
    ReferenceCase("helicopter_lw_max",
                  "counterweight at the far end of its range, l_w = 0.119 m",
                  _steps((0.0, 2.5, -3.5), (5.0, 1.5, -2.0)), parameters={"l_w": 0.119},
                  start={"theta": -2.4, "omega2": -100.0}),
    ReferenceCase("helicopter_corrected_steps",
                  "both errata corrected (corrected = true), voltage steps",
                  _steps((0.0, 1.8, -2.5), (2.0, 2.6, -3.2), (5.0, 1.2, -2.0)),
                  parameters={"corrected": True}, start={"theta": -2.2767, "dphi": 0.2}),
    ReferenceCase("helicopter_corrected_free_motion",
                  "both errata corrected, rotors off, from a moving start",
                  _steps(), parameters={"corrected": True},
                  start={"theta": -1.2, "dphi": -1.0, "dtheta": 0.3}),
)
