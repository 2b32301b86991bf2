"""Linearisation of an instance at an operating point: dx = A dx + B du, dy = C dx + D du.

The point is an operating-point file (orchestrate.scenario.point) or the scenario's starting
point (orchestrate.control.target). The matrices come from the FMU's directional derivatives, or
central differences when the FMU provides none. With discrete=True, the zero-order-hold
discretisation at the scenario's communication step h: [[Ad, Bd], [0, I]] = expm([[A, B],
[0, 0]] h), Cd = C, Dd = D (the inputs held over each step, as the master holds them).

Files: LIN.json ``{"states", "inputs", "outputs", "A", "B", "C", "D", "dt",
"operating_point", "method", "units", "instance", "fmu"}`` (dt = 0: continuous time) and
LIN.npz with the same matrices and name lists. :func:`state_space` gives a
``control.StateSpace`` (python-control, the optional extra ``control``).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from orchestrate.control.evaluator import EvaluationError
from orchestrate.control.modes import Mode, format_modes, modes
from orchestrate.control.target import Target, target
from orchestrate.errors import Location, UserError
from orchestrate.results import atomic
from orchestrate.scenario.point import OperatingPoint, read_point
from orchestrate.scenario.schema import Scenario

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Linearization:
    instance: str
    fmu: str
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    dt: float                  # 0: continuous time; else the ZOH step
    point: OperatingPoint      # residual = max |dx/dt| there
    method: str
    units: dict[str, str]

    def modes(self) -> list[Mode]:
        return modes(self.A, self.states, self.dt)

    def to_json(self) -> dict[str, Any]:
        point = self.point.to_json()
        return {"instance": self.instance, "fmu": self.fmu, "states": self.states,
                "inputs": self.inputs, "outputs": self.outputs, "A": self.A.tolist(),
                "B": self.B.tolist(), "C": self.C.tolist(), "D": self.D.tolist(),
                "dt": self.dt, "operating_point": {k: point[k] for k in (
                    "states", "inputs", "outputs", "residual")},
                "method": self.method, "units": self.units}

    def summary(self) -> str:
        domain = (f"discrete time, zero-order hold at dt = {self.dt:g} s" if self.dt
                  else "continuous time")
        lines = [f"linearisation of {self.instance} ({self.fmu}) from {self.method}, "
                 f"{domain}: {len(self.states)} states, {len(self.inputs)} inputs, "
                 f"{len(self.outputs)} outputs",
                 "  at " + ", ".join(f"{n} = {v:.6g}" for n, v in
                                     [*self.point.states.items(), *self.point.inputs.items()]),
                 f"  max |dx/dt| there: {self.point.residual:.3g}"
                 + ("" if (self.point.residual or 0) <= 1e-6 else
                    "  (not an equilibrium: the model is linearised about a moving point)"),
                 "  modes:", format_modes(self.modes(), self.dt)]
        return "\n".join(lines)


def discretize_zoh(a: FloatArray, b: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Ad, Bd of the zero-order hold at step dt."""
    nx, nu = b.shape
    block = np.zeros((nx + nu, nx + nu))
    block[:nx, :nx] = a
    block[:nx, nx:] = b
    expm = scipy.linalg.expm(block * dt)
    return expm[:nx, :nx], expm[:nx, nx:]


def linearize_target(tgt: Target, point: OperatingPoint | None = None,
                     point_file: Path | None = None, discrete: bool = False) -> Linearization:
    """The linear model of tgt's instance at point (default: its starting point)."""
    x, u = (tgt.x0, tgt.u0) if point is None else tgt.apply(point, point_file)
    try:
        with tgt.evaluator() as evaluator:
            dx, y = evaluator.evaluate(x, u)
            a, b, c, d = evaluator.jacobian(x, u)
    except EvaluationError as exc:
        raise tgt.problem(exc, f"linearisation of {tgt.instance}: the FMU cannot be evaluated "
                               "at the operating point",
                          Location(point_file) if point_file else tgt.where,
                          "give a point inside the model's range") from None
    dt = 0.0
    if discrete:
        dt = tgt.system.step
        a, b = discretize_zoh(a, b, dt)
    names = {k: tgt.iface.names(k) for k in ("states", "inputs", "outputs")}
    op = OperatingPoint(
        instance=tgt.instance,
        states={n: float(v) for n, v in zip(names["states"], x, strict=True)},
        inputs={n: float(v) for n, v in zip(names["inputs"], u, strict=True)},
        outputs={n: float(v) for n, v in zip(names["outputs"], y, strict=True)},
        residual=float(np.max(np.abs(dx))) if len(dx) else 0.0)
    units = {n: tgt.unit(n) for group in names.values() for n in group}
    return Linearization(instance=tgt.instance, fmu=tgt.fmu_name, states=names["states"],
                         inputs=names["inputs"], outputs=names["outputs"], A=a, B=b, C=c, D=d,
                         dt=dt, point=op, method=tgt.iface.method, units=units)


def linearize(scenario: Scenario | str | Path, instance: str | None,
              at: str | Path | None = None, discrete: bool = False,
              finite_differences: bool = False) -> Linearization:
    """Linearise `instance` of a scenario (file or Scenario) at the point file `at`, or at
    the scenario's starting point."""
    tgt = target(scenario, instance, finite_differences)
    point_file = Path(at) if at is not None else None
    point = read_point(point_file) if point_file is not None else None
    return linearize_target(tgt, point, point_file, discrete)


def write(lin: Linearization, path: Path) -> tuple[Path, Path]:
    """LIN.json and LIN.npz (same stem, same folder), each whole or not at all."""
    text = json.dumps(lin.to_json(), indent=2)
    # one line per matrix row: collapse the innermost arrays of numbers
    text = re.sub(r"\[\s+([-+0-9.eE,\s]*?)\s+\]",
                  lambda m: "[" + " ".join(m.group(1).split()) + "]", text)
    atomic.write_text(path, text + "\n")
    npz = path.with_suffix(".npz")
    atomic.write_with(npz, lambda tmp: np.savez(
        tmp, A=lin.A, B=lin.B, C=lin.C, D=lin.D, dt=np.float64(lin.dt),
        states=np.array(lin.states), inputs=np.array(lin.inputs),
        outputs=np.array(lin.outputs)))
    return path, npz


def to_state_space(lin: Linearization) -> Any:
    """A control.StateSpace with the state, input and output names (python-control)."""
    try:
        import control  # optional extra: pip install helicopter-fmu[control]
    except ModuleNotFoundError:
        raise UserError("python-control is not installed", None,
                        "pip install 'helicopter-fmu[control]' (or pip install control)") from None
    return control.ss(lin.A, lin.B, lin.C, lin.D, lin.dt, states=lin.states,
                      inputs=lin.inputs, outputs=lin.outputs, name=lin.instance)


def state_space(scenario: Scenario | str | Path, instance: str | None,
                at: str | Path | None = None, discrete: bool = False) -> Any:
    """The linear model of `instance` of a scenario as a control.StateSpace (at the point file
    `at`, or the scenario's starting point; discrete: ZOH at the communication step)."""
    return to_state_space(linearize(scenario, instance, at, discrete))
