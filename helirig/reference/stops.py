"""End stops for the independent reference model (helirig/reference/model.py).

Typed from the semantics of docs/model.md ("End stops"), not from the FMU's C, on top of the
reference's own right-hand side. A module of its own, so that the reference cases' digests
(references/MANIFEST.json hashes model.py) do not change: the cases run without stops.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from helirig.reference.model import FloatArray, InputFunction, Params, _state, rhs

__all__ = ["REST_SPEED", "StopRun", "Stops", "simulate_with_stops"]

# ---- end stops -------------------------------------------------------------------------------
#
# The rig's elevation is limited by two stops. Typed from the semantics of docs/model.md ("End
# stops"), not from the FMU's C:
#
# * impact: when theta reaches a stop moving towards it, dtheta becomes -e dtheta at that
#   instant; if then |dtheta| < REST_SPEED the arm rests (dtheta = 0);
# * rest: theta stays at the stop and dtheta = 0 while the elevation acceleration of (21c),
#   evaluated with theta at the stop and dtheta = 0, points into the stop (strictly); the arm
#   leaves the stop the instant it does not. phi, dphi, omega1, omega2 follow their equations
#   throughout, with theta at the stop while resting.
#
# Impacts and take-offs are terminal events of solve_ivp; the integration restarts after each.

#: Below this elevation rate (rad/s) after an impact the arm rests on the stop.
REST_SPEED = 1e-3


@dataclass(frozen=True)
class Stops:
    """The end stops: angles in rad and the coefficient of restitution ``e`` in [0, 1]."""

    theta_min: float = -0.98
    theta_max: float = 0.9
    restitution: float = 0.0

    def angle(self, side: int) -> float:
        return self.theta_min if side < 0 else self.theta_max


@dataclass(frozen=True)
class StopRun:
    """A run with end stops, sampled at ``t``: states ``x`` (len(t), 6), ``on_stop`` (-1 lower,
    +1 upper, 0 free) and the number of impacts so far; every impact as (time, state on
    arrival, state after it)."""

    t: FloatArray
    x: FloatArray
    on_stop: NDArray[np.int64]
    impacts: NDArray[np.int64]
    impact_log: tuple[tuple[float, FloatArray, FloatArray], ...]


def _resting_rhs(p: Params, stops: Stops, side: int, x: FloatArray, u1: float,
                 u2: float) -> tuple[FloatArray, float]:
    """dx/dt resting on stop `side` (theta, dtheta held) and the acceleration ddtheta (21c)
    the stop takes up."""
    xr = np.array(x, dtype=float)
    xr[2] = stops.angle(side)
    xr[3] = 0.0
    dx = rhs(0.0, xr, u1, u2, p)
    ddtheta = float(dx[3])
    dx[2] = 0.0
    dx[3] = 0.0
    return dx, ddtheta


def simulate_with_stops(
    p: Params,
    stops: Stops,
    x0: ArrayLike,
    t_out: ArrayLike,
    u: InputFunction,
    breakpoints: Iterable[float] = (),
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> StopRun:
    """``simulate`` with the end stops: DOP853 with terminal events for the impacts (theta
    reaching a stop) and the take-offs (the acceleration at rest no longer into the stop),
    restarted after each. ``x0`` must have theta within the stops; starting on a stop moving
    into it is an impact, at rest there the arm may rest. Inputs as in ``simulate``."""
    t = np.asarray(t_out, dtype=float)
    if t.ndim != 1 or t.size == 0 or np.any(np.diff(t) < 0.0) or not np.all(np.isfinite(t)):
        raise ValueError("t_out must be a non-empty, finite, non-decreasing 1-D sequence")
    x = _state(x0).copy()
    if not stops.theta_min < stops.theta_max:
        raise ValueError("theta_min must be below theta_max")
    if not stops.theta_min <= x[2] <= stops.theta_max:
        raise ValueError(f"theta = {x[2]} lies outside the stops")
    e = stops.restitution
    out = np.empty((t.size, 6))
    on_out = np.zeros(t.size, dtype=np.int64)
    n_out = np.zeros(t.size, dtype=np.int64)
    log: list[tuple[float, FloatArray, FloatArray]] = []
    t0, t_end = float(t[0]), float(t[-1])
    inner = sorted({float(b) for b in breakpoints if t0 < float(b) < t_end})
    edges = [t0, *inner, t_end]

    def voltages(tt: float, a: float, b_left: float) -> tuple[float, float]:
        u1, u2 = u(min(max(tt, a), b_left))
        return float(u1), float(u2)

    def arrive(tt: float, xx: FloatArray, side: int, a: float, b_left: float) -> int:
        """Put the arm on the stop; impact; rest? Returns the new on_stop."""
        before = xx.copy()
        xx[2] = stops.angle(side)
        if side * xx[3] > 0.0:
            xx[3] = -e * xx[3]
            if abs(xx[3]) < REST_SPEED:
                xx[3] = 0.0
            log.append((tt, before, xx.copy()))
        if xx[3] == 0.0:
            _, acc = _resting_rhs(p, stops, side, xx, *voltages(tt, a, b_left))
            if side * acc > 0.0:
                return side
        return 0

    mode = 0
    a0 = edges[0]
    b0_left = float(np.nextafter(edges[1], a0)) if len(edges) > 1 else a0
    if x[2] <= stops.theta_min or x[2] >= stops.theta_max:
        mode = arrive(t0, x, -1 if x[2] <= stops.theta_min else 1, a0, b0_left)
    out[t == t0] = x
    on_out[t == t0] = mode
    n_out[t == t0] = len(log)
    if t_end == t0:
        return StopRun(t, out, on_out, n_out, tuple(log))

    for a, b in itertools.pairwise(edges):
        b_left = float(np.nextafter(b, a))
        t_now = a
        stalled = 0
        while t_now < b:
            if mode != 0 and not mode * _resting_rhs(p, stops, mode, x,
                                                     *voltages(t_now, a, b_left))[1] > 0.0:
                # resting, and the acceleration already points away (an event function
                # that starts negative would never cross zero): leave at once
                x[2] = stops.angle(mode)
                x[3] = 0.0
                mode = 0
            side = mode

            def fun(tt: float, xx: FloatArray, a: float = a, b_left: float = b_left,
                    side: int = side) -> FloatArray:
                u1, u2 = voltages(tt, a, b_left)
                if side == 0:
                    return rhs(tt, xx, u1, u2, p)
                return _resting_rhs(p, stops, side, xx, u1, u2)[0]

            def lower(tt: float, xx: FloatArray) -> float:
                return float(xx[2] - stops.theta_min)

            def upper(tt: float, xx: FloatArray) -> float:
                return float(stops.theta_max - xx[2])

            def leave(tt: float, xx: FloatArray, a: float = a, b_left: float = b_left,
                      side: int = side) -> float:
                return side * _resting_rhs(p, stops, side, xx, *voltages(tt, a, b_left))[1]

            events: list[Callable[[float, FloatArray], float]] = (
                [lower, upper] if side == 0 else [leave])
            for ev in events:
                ev.terminal = True      # type: ignore[attr-defined]
                ev.direction = -1.0     # type: ignore[attr-defined]
            # Leaving a stop after an impact the event function starts at 0: a first step
            # longer than the flight would end below the stop again and solve_ivp would
            # find the root at the start. So the first step is at most a quarter of the
            # flight time 2|dtheta|/|ddtheta| (a step-size choice, not a change of model).
            first: dict[str, float] = {}
            if side == 0 and x[3] != 0.0 and x[2] in (stops.theta_min, stops.theta_max):
                acc = abs(float(fun(t_now, x)[3]))
                if acc > 0.0:
                    first["first_step"] = min(0.5 * abs(x[3]) / acc, b - t_now)
            sol = solve_ivp(fun, (t_now, b), x, method="DOP853", rtol=rtol, atol=atol,
                            dense_output=True, events=events, **first)
            if sol.status not in (0, 1):
                raise RuntimeError(f"integration failed on [{t_now}, {b}]: {sol.message}")
            if sol.status == 1:
                k = next(i for i, te in enumerate(sol.t_events) if len(te))
                te = float(sol.t_events[k][0])
                if side != 0:
                    # the first instant at which the acceleration no longer points into the
                    # stop (the root finder may return one just before it)
                    for _ in range(10000):
                        xe = sol.sol(te)
                        if not side * _resting_rhs(p, stops, side, xe,
                                                   *voltages(te, a, b_left))[1] > 0.0:
                            break
                        te = float(np.nextafter(te, np.inf))
                x_ev = sol.y[:, -1].copy() if te == sol.t[-1] else np.asarray(sol.sol(te))
            else:
                te = b
                x_ev = sol.y[:, -1].copy()
            mask = (t > t_now) & (t < te) if sol.status == 1 else (t > t_now) & (t <= b)
            if np.any(mask):
                samples = sol.sol(t[mask]).T
                if sol.status == 0:
                    samples[t[mask] == b] = x_ev
                out[mask] = samples
                on_out[mask] = mode
                n_out[mask] = len(log)
            x = np.array(x_ev, dtype=float)
            if sol.status == 1:
                if side == 0:
                    mode = arrive(te, x, -1 if k == 0 else 1, a, b_left)
                else:
                    x[2] = stops.angle(side)
                    x[3] = 0.0
                    mode = 0
                stalled = stalled + 1 if te <= t_now else 0
                if stalled > 3:
                    raise RuntimeError(f"end stops: no progress at t = {te}")
                at = t == te
                out[at] = x
                on_out[at] = mode
                n_out[at] = len(log)
            t_now = te
    return StopRun(t, out, on_out, n_out, tuple(log))
