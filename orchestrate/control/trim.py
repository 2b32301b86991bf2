"""Trim: the free unknowns (states or inputs) for which every state derivative is zero.

The unknowns z are the free variables; the fixed ones take their given values, all others
keep the starting point's (orchestrate.control.target). The equations are dx/dt(z) = 0, one
per state, usually more than unknowns (the kinematic rows d(theta)/dt = dtheta hold by the
fixed values). Gauss-Newton: z <- z + t * dz, dz the least-squares solution of J dz = -dx/dt
with J the free columns of [A B] (directional derivatives, or central differences) and the
columns scaled by max(1, |z|); t halves until |dx/dt| decreases. It stops when no step
decreases |dx/dt| or the step is below 1e-14 (relative); the point is a solution when
max |dx/dt| <= tolerance. Otherwise it is no solution (an overdetermined set of equations
with no common zero), a singular Jacobian (a free unknown has no effect, or two act the
same) or a violated bound; each is a UserError.

Stepping off a singular point: where the Jacobian is singular but the equations are not yet
solved (e.g. rotors at rest: w|w| has no slope at w = 0, so a rotor speed acts on dx/dt only
as its voltage does), the unknowns move one scaled unit (max(1, |z|)) along each direction
of the Jacobian's null space, with the sign that leaves the smaller |dx/dt|. Where the
Jacobian is regular after that, Gauss-Newton goes on from there (for the rotors the null
direction keeps omega = u/k, the motors' steady state); where it stays singular (a free
unknown with no effect anywhere, such as the cyclic phi) that is the singular-Jacobian error
at the point before the step. At most MAX_STEP_OFFS step-offs per trim.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from orchestrate.control.evaluator import FINITE_DIFFERENCES, EvaluationError
from orchestrate.control.target import Target
from orchestrate.errors import Location, UserError, close_matches
from orchestrate.scenario.point import OperatingPoint

FloatArray = NDArray[np.float64]
TOLERANCE = 1e-9          # max |dx/dt| at a solution (in the derivatives' units)
SINGULAR = 1e-10          # smallest / largest singular value of the scaled Jacobian
MAX_ITERATIONS = 100
MAX_STEP_OFFS = 10        # moves off singular points per trim


@dataclass(frozen=True)
class TrimResult:
    point: OperatingPoint
    target: Target
    iterations: int                # Newton steps taken
    derivatives: FloatArray
    fixed: dict[str, float]
    free: list[str]
    step_offs: int = 0             # moves off a singular Jacobian (see the module docstring)

    def summary(self) -> str:
        return format_trim(self)


def _where(target: Target) -> Location:
    return Location(target.system.scenario.file)


def _index(target: Target, name: str, option: str) -> tuple[str, int]:
    """('state' | 'input', index) of a state or input name; UserError otherwise."""
    states, inputs = target.iface.names("states"), target.iface.names("inputs")
    if name in states:
        return "state", states.index(name)
    if name in inputs:
        return "input", inputs.index(name)
    model = target.definition.model
    var = model.variables.get(name)
    listing = f"states: {', '.join(states)}; inputs: {', '.join(inputs) or 'none'}"
    if var is not None and var.causality == "parameter":
        raise UserError(f"{option} {name}: {name} is a parameter of {target.instance}, not a "
                        "state or input", _where(target),
                        f"set it under fmus.{target.instance}.parameters in the scenario")
    if var is not None:
        kind = "an output" if var.causality == "output" else f"a {var.causality} variable"
        raise UserError(f"{option} {name}: {name} is {kind}, neither a continuous state nor "
                        f"an input, so trim cannot {'fix' if option == '--fix' else 'free'} it",
                        _where(target), listing)
    hint = close_matches(name, states + inputs)
    raise UserError(f"{option} {name}: {target.instance} ({target.fmu_name}) has no state or "
                    f"input {name!r}", _where(target), (hint + " " if hint else "") + listing)


def _fail(target: Target, message: str, fix: str) -> UserError:
    return UserError(f"trim of {target.instance}: {message}", _where(target), fix)


def _values(names: Sequence[str], z: FloatArray) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, z, strict=True))


def trim(target: Target, fixed: Mapping[str, float], free: Sequence[str],
         bounds: Mapping[str, tuple[float, float]] | None = None,
         tolerance: float = TOLERANCE) -> TrimResult:
    """Solve dx/dt = 0 for the free unknowns; UserError when the point cannot be reached."""
    if not free:
        raise _fail(target, "no free unknowns", "name the unknowns with --free, e.g. --free u1")
    for name in fixed:
        if name in free:
            raise _fail(target, f"{name} is both fixed and free", "give it to one of --fix "
                                                                  "and --free")
    if len(set(free)) != len(free):
        raise _fail(target, "an unknown is freed twice", "name each --free once")
    x, u = target.x0.copy(), target.u0.copy()
    nx = len(x)
    for name, value in fixed.items():
        kind, i = _index(target, name, "--fix")
        if not math.isfinite(value):
            raise _fail(target, f"--fix {name}={value!r} is not finite", "give a number")
        (x if kind == "state" else u)[i] = value
    columns = []
    for name in free:
        kind, i = _index(target, name, "--free")
        columns.append(i if kind == "state" else nx + i)
    cols = np.array(columns)
    limits = {name: target.bounds(name) for name in free}
    for name, (lo, hi) in (bounds or {}).items():
        if name not in limits:
            raise _fail(target, f"--bound {name}: {name} is not a free unknown",
                        "bound free unknowns only: " + ", ".join(free))
        limits[name] = (max(lo, limits[name][0]), min(hi, limits[name][1]))
    xu = np.concatenate([x, u])

    def split(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        full = xu.copy()
        full[cols] = z
        return full[:nx], full[nx:]

    with target.evaluator() as evaluator:
        def residual(z: FloatArray) -> FloatArray:
            try:
                return evaluator.evaluate(*split(z))[0]
            except EvaluationError as exc:
                raise target.problem(exc, f"trim of {target.instance}: the FMU cannot be "
                                          f"evaluated at {_values(free, z)}",
                                     _where(target), "start nearer the point (start values in "
                                                     "the scenario) or fix fewer variables"
                                     ) from None

        def scaled_jacobian(z: FloatArray) -> tuple[FloatArray, FloatArray]:
            try:
                a, b, _, _ = evaluator.jacobian(*split(z))
            except EvaluationError as exc:
                raise target.problem(exc, f"trim of {target.instance}: no Jacobian at "
                                          f"{_values(free, z)}", _where(target),
                                     "start nearer the point") from None
            scale = np.maximum(1.0, np.abs(z))
            return np.hstack([a, b])[:, cols] * scale, scale

        z = xu[cols].copy()
        r = residual(z)
        steps, step_offs, stalled = 0, 0, False
        while steps < MAX_ITERATIONS:
            if not np.any(r):
                break
            jac, scale = scaled_jacobian(z)
            if len(free) > nx:
                raise _singular(target, free, jac, z, steps)
            if _is_singular(jac):
                moved_off = (None if step_offs >= MAX_STEP_OFFS
                             else _step_off(jac, z, scale, residual))
                if moved_off is None:
                    raise _singular(target, free, jac, z, steps)
                jac_off, scale_off = scaled_jacobian(moved_off[0])
                if _is_singular(jac_off):
                    # named by what stays singular off the point, at the point itself
                    raise _singular(target, free, jac_off, z, steps)
                step_offs += 1
                (z, r), jac, scale = moved_off, jac_off, scale_off
            dz = -np.linalg.lstsq(jac, r, rcond=None)[0] * scale
            step, better = 1.0, None
            while step >= 1.0 / 1024:
                trial = z + step * dz
                r_trial = residual(trial)
                if np.linalg.norm(r_trial) < np.linalg.norm(r):
                    better = (trial, r_trial)
                    break
                step /= 2
            if better is None:
                stalled = True
                break
            moved = np.max(np.abs(better[0] - z) / scale)
            z, r = better
            steps += 1
            if moved <= 1e-14:
                stalled = True
                break
        x_sol, u_sol = split(z)
        dx, y = evaluator.evaluate(x_sol, u_sol)
    worst = float(np.max(np.abs(dx)))
    states = target.iface.names("states")
    if not worst <= tolerance:
        rows = ", ".join(f"{n} = {d:.3g}" for n, d in zip(
            target.iface.names("derivatives"), dx, strict=True) if abs(d) > tolerance)
        if not stalled and steps == MAX_ITERATIONS:
            raise _fail(target, f"no convergence in {MAX_ITERATIONS} Newton steps: max "
                                f"|dx/dt| = {worst:.3g} ({rows}) at {_values(free, z)}",
                        "start nearer the point (start values in the scenario)")
        raise _fail(target, f"no solution: the best the free unknowns {', '.join(free)} reach "
                            f"is max |dx/dt| = {worst:.3g} ({rows}) at "
                            f"{_values(free, z)}",
                    "free other unknowns (one per equation that stays non-zero), or fix "
                    "values the model can hold")
    for name, value in zip(free, z, strict=True):
        lo, hi = limits[name]
        if not lo <= value <= hi:
            unit = f" {target.unit(name)}" if target.unit(name) else ""
            side = (f"below its minimum {lo:g}{unit}" if value < lo
                    else f"above its maximum {hi:g}{unit}")
            raise _fail(target, f"bound violated: the solution needs {name} = {value:.6g}"
                                f"{unit}, {side}",
                        "fix other values (the point is out of reach within the bounds)")
    point = OperatingPoint(
        instance=target.instance,
        states={n: float(v) for n, v in zip(states, x_sol, strict=True)},
        inputs={n: float(v) for n, v in zip(target.iface.names("inputs"), u_sol, strict=True)},
        outputs={n: float(v) for n, v in zip(target.iface.names("outputs"), y, strict=True)},
        residual=worst,
        extra={"time": target.time, "fmu": target.fmu_name, "method": target.iface.method,
               "iterations": steps, "step_offs": step_offs, "fixed": dict(fixed),
               "free": list(free),
               "parameters": target.parameters()})
    return TrimResult(point=point, target=target, iterations=steps, derivatives=dx,
                      fixed=dict(fixed), free=list(free), step_offs=step_offs)


def _is_singular(jac: FloatArray) -> bool:
    sv = np.linalg.svd(jac, compute_uv=False)
    return bool(sv[-1] <= SINGULAR * max(sv[0], 1e-300))


def _step_off(jac: FloatArray, z: FloatArray, scale: FloatArray,
              residual: Callable[[FloatArray], FloatArray]
              ) -> tuple[FloatArray, FloatArray] | None:
    """z moved one scaled unit along each null direction of the scaled Jacobian (the sign
    with the smaller |dx/dt| each), and its residual; None when the moves change nothing."""
    _, sv, vt = np.linalg.svd(jac)
    null = vt[sv <= SINGULAR * max(sv[0], 1e-300)]
    trial = z.copy()
    r_trial = residual(trial)
    for direction in null:
        options = [trial + sign * direction * scale for sign in (1.0, -1.0)]
        results = [residual(option) for option in options]
        best = int(np.argmin([np.linalg.norm(res) for res in results]))
        trial, r_trial = options[best], results[best]
    if np.array_equal(trial, z):
        return None
    return trial, r_trial


def _singular(target: Target, free: Sequence[str], jac: FloatArray, z: FloatArray,
              steps: int) -> UserError:
    nx = jac.shape[0]
    if len(free) > nx:
        return _fail(target, f"{len(free)} free unknowns but only {nx} equations (one per "
                             "state): the Jacobian is singular", "free fewer unknowns")
    vt = np.linalg.svd(jac)[2]
    null = vt[-1]
    involved = [n for n, c in zip(free, null, strict=True) if abs(c) > 0.1]
    where = ("at the starting point" if steps == 0
             else f"after {steps} Newton step{'s' if steps != 1 else ''}")
    return _fail(target, f"singular Jacobian {where} ({_values(free, z)}): "
                         f"{', '.join(involved)} {'has' if len(involved) == 1 else 'have'} no "
                         "independent effect on dx/dt there",
                 "fix " + " or ".join(involved) + " instead, or start (start values in the "
                 "scenario) where it acts: a term with no slope there, such as w|w| at w = 0, "
                 "hides its effect")


def format_trim(result: TrimResult) -> str:
    target, point = result.target, result.point
    how = target.iface.method
    if how == FINITE_DIFFERENCES:
        how += (" (the FMU provides no directional derivatives)"
                if not _provides(target) else " (as asked)")
    lines = [f"trim of {target.instance} ({target.fmu_name}, {target.iface.title}; Jacobian "
             f"from {how}): solved in {result.iterations} Newton step"
             f"{'s' if result.iterations != 1 else ''}"
             + (f", after stepping off a singular Jacobian {_times(result.step_offs)}"
                if result.step_offs else "")]
    width = max(len(n) for n in [*point.states, *point.inputs, *point.outputs])
    for title, table in (("states", point.states), ("inputs", point.inputs)):
        lines.append(f"  {title}:")
        for name, value in table.items():
            role = ("free" if name in result.free else "fixed" if name in result.fixed
                    else "start")
            lines.append(f"    {name:<{width}} = {value + 0.0: .10g} {target.unit(name)}"
                         .rstrip() + f"   ({role})")
    lines.append("  outputs:")
    lines.extend(f"    {name:<{width}} = {value + 0.0: .10g} {target.unit(name)}".rstrip()
                 for name, value in point.outputs.items() if name not in point.states)
    lines.append(f"  residual: max |dx/dt| = {point.residual:.3g}")
    return "\n".join(lines)


def _times(n: int) -> str:
    return "once" if n == 1 else "twice" if n == 2 else f"{n} times"


def _provides(target: Target) -> bool:
    model = target.definition.model
    caps = model.model_exchange if target.iface.kind == "ModelExchange" else model.co_simulation
    return caps is not None and caps.provides_directional_derivative
