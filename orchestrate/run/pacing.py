"""Real-time pacing: hold a run loop to the wall clock at a chosen factor.

The loop calls ``Pacer.start(t0)`` once and ``Pacer.wait(t)`` each time it has computed the
communication point t (between steps, or between chunks of steps). Point t is due at wall
time ``w0 + (t - t0) / factor`` (factor 1: real time; 2: twice as fast; 0.5: half as fast);
``wait`` sleeps until then. A point reached more than ``tolerance`` seconds after it was due
is an over-run, and the policy says what happens next:

- ``catch-up`` (default): keep the schedule; the following points run without sleeping until
  the loop is back on time (the run's simulated time stays locked to the wall clock);
- ``skip``: drop the lost time; the schedule restarts from the late point (no burst of
  fast steps, but the run ends later than ``(stop - start) / factor``);
- ``fail``: stop the run with Overrun (for hardware in the loop, where a late point is an
  error).

``stats()`` gives the achieved factor (simulated over wall-clock time), the number of
over-runs and the jitter: the mean, 99th percentile and maximum of the lateness of the points
(how long after its due time each point was reached, 0 when on time).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

POLICIES = ("catch-up", "skip", "fail")
TOLERANCE = 1e-3        # seconds a point may be late before it counts as an over-run


class Overrun(Exception):
    """The fail policy: a point was reached too late."""

    def __init__(self, sim_time: float, lateness: float):
        super().__init__(f"real-time over-run at t = {sim_time:.6g} s: {lateness * 1e3:.3g} ms "
                         "late (policy fail)")
        self.sim_time = sim_time
        self.lateness = lateness


@dataclass(frozen=True)
class PaceStats:
    factor: float               # asked for
    achieved_factor: float      # simulated time / wall-clock time
    overruns: int
    jitter_mean: float          # lateness of the points [s]
    jitter_p99: float
    jitter_max: float
    points: int
    policy: str

    def as_dict(self) -> dict[str, float | int | str]:
        return {"factor": self.factor, "achieved_factor": self.achieved_factor,
                "overruns": self.overruns, "jitter_mean": self.jitter_mean,
                "jitter_p99": self.jitter_p99, "jitter_max": self.jitter_max,
                "points": self.points, "policy": self.policy}

    def summary(self) -> str:
        runs = "over-run" if self.overruns == 1 else "over-runs"
        return (f"real time x{self.factor:g} ({self.policy}): achieved x"
                f"{self.achieved_factor:.4g}, {self.overruns} {runs}, jitter mean "
                f"{self.jitter_mean * 1e3:.3g} ms, p99 {self.jitter_p99 * 1e3:.3g} ms, max "
                f"{self.jitter_max * 1e3:.3g} ms")


class Pacer:
    def __init__(self, factor: float = 1.0, policy: str = "catch-up",
                 tolerance: float = TOLERANCE,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep):
        if not factor > 0:
            raise ValueError(f"the real-time factor must be > 0, not {factor!r}")
        if policy not in POLICIES:
            raise ValueError(f"unknown over-run policy {policy!r} (one of {', '.join(POLICIES)})")
        self.factor, self.policy, self.tolerance = float(factor), policy, tolerance
        self.clock, self.sleep = clock, sleep
        self.sim0 = 0.0
        self.wall0 = self.anchor = 0.0
        self.last_sim = 0.0
        self.overruns = 0
        self.lateness: list[float] = []

    def start(self, sim_time: float) -> None:
        """The loop is at sim_time now (before its first step)."""
        self.sim0 = self.last_sim = sim_time
        self.wall0 = self.anchor = self.clock()
        self.overruns = 0
        self.lateness = []

    def due(self, sim_time: float) -> float:
        return self.anchor + (sim_time - self.sim0) / self.factor

    def wait(self, sim_time: float) -> None:
        """The loop has computed point sim_time: sleep until it is due; count and handle an
        over-run."""
        target = self.due(sim_time)
        now = self.clock()
        if now < target:
            self.sleep(target - now)
            now = self.clock()
        late = max(0.0, now - target)
        self.lateness.append(late)
        self.last_sim = sim_time
        if late > self.tolerance:
            self.overruns += 1
            if self.policy == "fail":
                raise Overrun(sim_time, late)
            if self.policy == "skip":
                self.anchor += late

    def stats(self) -> PaceStats:
        wall = self.clock() - self.wall0
        simulated = self.last_sim - self.sim0
        late = np.asarray(self.lateness) if self.lateness else np.zeros(1)
        return PaceStats(
            factor=self.factor,
            achieved_factor=simulated / wall if wall > 0 else float("inf"),
            overruns=self.overruns, jitter_mean=float(np.mean(late)),
            jitter_p99=float(np.percentile(late, 99)), jitter_max=float(np.max(late)),
            points=len(self.lateness), policy=self.policy)
