"""The coupling-error estimate of a run (``orchestrate run SCENARIO --error-estimate``).

Gauss-Seidel and Jacobi hold every input over a communication step, so their coupling error
is first order in the step h (p = 1; docs/scenario.md derives it). Richardson extrapolation
with a second run at h/2 estimates the error of the result at h:

    E(t) = (y_h(t) - y_h/2(t)) * 2^p / (2^p - 1) = 2 (y_h(t) - y_h/2(t))

at every row of the run at h; the run at h/2 records the same times (its output interval in
steps is doubled). Every communication interval halves (a step multiple n stays n, so that
instance steps n*h/2); FMUs with their own sample times keep them (they are parameters such
as Ts, which the master does not touch): only the coupling is refined.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from orchestrate.run.system import System

ORDER = 1                                   # of both algorithms in the communication step
FACTOR = 2.0 ** ORDER / (2.0 ** ORDER - 1)  # = 2


def half_step(system: System) -> System:
    """The system at step/2: twice the steps, the same output times; every communication
    interval halves (an instance with step multiple n steps n * step/2)."""
    return replace(system, step=system.step / 2, n_steps=2 * system.n_steps,
                   record_every=2 * system.record_every)


@dataclass(frozen=True)
class SignalError:
    """The estimate of one recorded signal: the largest |E| and when."""

    name: str
    unit: str | None
    max_abs: float
    time: float


@dataclass(frozen=True)
class ErrorEstimate:
    step: float
    fine_step: float
    rows: int                               # rows compared
    signals: tuple[SignalError, ...]

    def as_dict(self) -> dict[str, object]:
        return {"method": f"Richardson: E = {FACTOR:g} (y(h) - y(h/2)), order p = {ORDER}",
                "step": self.step, "fine_step": self.fine_step, "rows": self.rows,
                "signals": {s.name: {"max_abs": s.max_abs, "time": s.time, "unit": s.unit}
                            for s in self.signals}}

    def summary_lines(self) -> list[str]:
        lines = [f"  error estimate  E = {FACTOR:g} (y(h) - y(h/2)) at {self.rows} rows, h = "
                 f"{self.step!r} s (first order; docs/scenario.md); largest |E| per signal:"]
        width = max((len(s.name) for s in self.signals), default=0)
        for s in self.signals:
            lines.append(f"                  {s.name.ljust(width)}  {s.max_abs:.3g}"
                         f"{' ' + s.unit if s.unit else ''} at t = {s.time:.6g} s")
        return lines


def estimate(coarse: NDArray[np.void], fine: NDArray[np.void], units: dict[str, str | None],
             step: float) -> ErrorEstimate:
    """The estimate from the rows of the run at step and of the run at step/2 (the rows
    both have: a run that ended early is compared up to its end)."""
    n = min(len(coarse), len(fine))
    t = np.asarray(coarse["time"][:n], dtype=np.float64)
    if not np.allclose(t, fine["time"][:n], rtol=0.0, atol=1e-9 * max(1.0, float(t[-1]))):
        raise ValueError("the runs at h and h/2 do not record the same times")
    signals: list[SignalError] = []
    for name in (coarse.dtype.names or ())[1:]:
        e = FACTOR * (np.asarray(coarse[name][:n], dtype=np.float64)
                      - np.asarray(fine[name][:n], dtype=np.float64))
        i = int(np.argmax(np.abs(e))) if n else 0
        signals.append(SignalError(name, units.get(name), float(abs(e[i])) if n else 0.0,
                                   float(t[i]) if n else 0.0))
    return ErrorEstimate(step, step / 2, n, tuple(signals))
