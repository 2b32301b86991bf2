"""The controllers' targets on a closed-loop run of an unknown rig: the figures of
helirig.design.closed_loop_figures (the θ square wave's three steps, θ's steady RMS, the φ
step at 5 s, the φ disturbance after the θ steps began, θ's range) and their targets
(closed_loop_figures.TARGETS: the eight of docs/controller.md and the rig's θ range)."""

from __future__ import annotations

import math

import numpy as np

from helirig.design.campaign_summary import LIMITS
from helirig.design.closed_loop_figures import TARGETS, figures
from helirig.identify.loop import Log

EIGHT = tuple(TARGETS)[:8]      # rise, overshoot, settling, RMS of θ; the same of φ, coupling


def log_figures(log: Log) -> dict[str, float]:
    """The figures of a run on the reference model (its true angles)."""
    return figures({"time": log.t, "heli.theta": log.x[:, 2], "heli.phi": log.x[:, 0]})


def met(figs: dict[str, float]) -> dict[str, bool]:
    """Which targets the figures meet (NaN meets none)."""
    return {name: bool(LIMITS[name].met(np.array([value]))[0])
            and not math.isnan(value) for name, value in figs.items() if name in LIMITS}


def meets_all(figs: dict[str, float]) -> bool:
    return all(met(figs).values())
