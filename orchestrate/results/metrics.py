"""Figures of merit of a recorded run: step responses, tracking error, actuator use.

Pure functions on numpy arrays (time and signal columns of a result), used by the
closed-loop tests, the controller documentation and the sweeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StepResponse:
    """A step of the reference from `start_value` to `final_value` at time `time`."""

    time: float
    start_value: float
    final_value: float
    rise_time: float      # 10 % to 90 % of the step [s]
    overshoot: float      # beyond the final value, in % of the step size
    settling_time: float  # last time outside +-band of the step size, after the step [s]

    def as_dict(self) -> dict[str, float]:
        return {"rise_time": self.rise_time, "overshoot": self.overshoot,
                "settling_time": self.settling_time}


def _window(t: FloatArray, start: float, end: float) -> NDArray[np.bool_]:
    """The samples at times in [start, end], with 1 ns of slack for rounding."""
    return (t >= start - 1e-9) & (t <= end + 1e-9)


def _crossing(t: FloatArray, y: FloatArray, level: float, sign: float) -> float:
    """First time the signal reaches level (linear interpolation between samples)."""
    above = sign * (y - level) >= 0.0
    idx = int(np.argmax(above))
    if not above[idx]:
        return math.inf
    if idx == 0:
        return float(t[0])
    t0, t1, y0, y1 = t[idx - 1], t[idx], y[idx - 1], y[idx]
    return float(t0 + (level - y0) * (t1 - t0) / (y1 - y0))


def step_response(t: FloatArray, y: FloatArray, time: float, start_value: float,
                  final_value: float, end: float | None = None,
                  band: float = 0.02) -> StepResponse:
    """Rise time, overshoot and settling time of y after a reference step at `time`,
    evaluated up to `end` (default: the end of the record)."""
    stop = t[-1] if end is None else end
    window = _window(t, time, stop)
    tw, yw = t[window], y[window]
    size = final_value - start_value
    if size == 0.0:
        raise ValueError("a step needs different start and final values")
    sign = math.copysign(1.0, size)
    rise = (_crossing(tw, yw, start_value + 0.9 * size, sign)
            - _crossing(tw, yw, start_value + 0.1 * size, sign))
    overshoot = max(0.0, float(np.max(sign * (yw - final_value)))) / abs(size) * 100.0
    outside = np.abs(yw - final_value) > band * abs(size)
    if not outside.any():
        settling = 0.0
    else:
        last = int(np.nonzero(outside)[0][-1])
        settling = float(tw[min(last + 1, len(tw) - 1)] - time)
    return StepResponse(time, start_value, final_value, rise, overshoot, settling)


def rms(values: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def rms_error(t: FloatArray, y: FloatArray, reference: FloatArray, start: float,
              end: float) -> float:
    """Root-mean-square of y - reference over [start, end]."""
    window = _window(t, start, end)
    return rms(y[window] - reference[window])


def peak_deviation(t: FloatArray, y: FloatArray, start: float, end: float,
                   around: float) -> float:
    """Largest |y - around| over [start, end]."""
    window = _window(t, start, end)
    return float(np.max(np.abs(y[window] - around)))


def window_values(t: FloatArray, y: FloatArray, start: float, end: float) -> FloatArray:
    """The samples of y over [start, end] (ValueError when the window holds none)."""
    values = y[_window(t, start, end)]
    if values.size == 0:
        raise ValueError(f"no sample in the window [{start!r}, {end!r}]")
    return values


def minimum(t: FloatArray, y: FloatArray, start: float, end: float) -> float:
    """Smallest y over [start, end]."""
    return float(np.min(window_values(t, y, start, end)))


def maximum(t: FloatArray, y: FloatArray, start: float, end: float) -> float:
    """Largest y over [start, end]."""
    return float(np.max(window_values(t, y, start, end)))


def std_deviation(t: FloatArray, y: FloatArray, start: float, end: float) -> float:
    """RMS of y about its mean over [start, end] (population standard deviation): the noise
    of a signal that is steady on average, such as a voltage in steady state."""
    values = window_values(t, y, start, end)
    return rms(values - np.mean(values))


def saturation_time(t: FloatArray, u: FloatArray, low: float, high: float,
                    margin: float = 1e-9) -> float:
    """Time the signal spends at (or beyond) one of its limits."""
    at_limit = (u <= low + margin) | (u >= high - margin)
    dt = np.diff(t, append=t[-1])
    return float(np.sum(dt[at_limit]))
