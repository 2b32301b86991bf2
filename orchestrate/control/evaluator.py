"""One FMU instance held at operating points: the state derivatives and outputs at (x, u) and
their Jacobians.

The FMU's continuous states are those its ``<ModelStructure><Derivatives>`` lists (each
derivative names its state); the inputs are its Real inputs, the outputs its Real outputs.

* Model Exchange (preferred when the FMU has it): one instance, initialised once with the
  scenario's parameters; each point sets the time, the inputs and the continuous states,
  then gets the derivatives and the outputs.
* Co-Simulation (only with ``providesDirectionalDerivative``): the states can only be set as
  start values, so each point is a fresh initialisation (reset, parameters, states and
  inputs as start values, exit initialisation mode), then a get of the derivative and
  output variables.

The instance is the version module's ``PointInstance`` (orchestrate.fmi); the names of the
calls in messages are its C names.

The Jacobians: one directional-derivative call per state and per input (seed = unit
vector, unknowns = derivatives and outputs) when the FMU provides it, else central differences
of the evaluations with the step cbrt(eps) * max(1, |v|) (relative error about 1e-10).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import numpy as np
from numpy.typing import NDArray

from orchestrate.fmi.description import FmuModel, Variable
from orchestrate.fmi.fmu_io import call_name, extract, has_points, open_point, remove_extracted
from orchestrate.fmi.instance import PointLog
from orchestrate.fmi.names import REAL

FloatArray = NDArray[np.float64]
MODEL_EXCHANGE, CO_SIMULATION = "ModelExchange", "CoSimulation"
ANALYTIC, FINITE_DIFFERENCES = "directional derivatives", "finite differences"
FD_STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)


class NotLinearizable(Exception):
    """The FMU offers no way to evaluate its state derivatives at a chosen point."""

    def __init__(self, message: str, fix: str):
        super().__init__(message)
        self.message = message
        self.fix = fix


class EvaluationError(Exception):
    """The FMU rejected a call at a point (the message includes what it logged)."""


class SetupError(EvaluationError):
    """The FMU rejected one of the scenario's parameter or start values."""


@dataclass(frozen=True)
class Interface:
    """What linearisation uses of an FMU, and how it gets it."""

    kind: str                          # MODEL_EXCHANGE or CO_SIMULATION
    analytic: bool                     # the FMU's directional derivatives are used
    states: tuple[Variable, ...]
    derivatives: tuple[Variable, ...]  # der(states[i]) is derivatives[i]
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]

    @property
    def title(self) -> str:
        return "Model Exchange" if self.kind == MODEL_EXCHANGE else "Co-Simulation"

    @property
    def method(self) -> str:
        return ANALYTIC if self.analytic else FINITE_DIFFERENCES

    def names(self, which: str) -> list[str]:
        return [v.name for v in getattr(self, which)]


def interface(model: FmuModel, finite_differences: bool = False) -> Interface:
    """How the FMU's derivatives and Jacobians can be had; NotLinearizable says why not.
    finite_differences=True ignores the FMU's directional derivatives."""
    name = model.path.name
    if not has_points(model):
        raise NotLinearizable(f"{name} is an FMI {model.fmi_version} FMU; trim and linearize "
                              "take FMI 2.0 FMUs (yet)", "use an FMI 2.0 export of the model")
    pairs = [(model.variables[state], model.variables[der]) for state, der in model.states]
    if not pairs:
        raise NotLinearizable(f"{name} has no continuous states (its ModelStructure lists no "
                              "Derivatives)", "trim and linearize need an FMU with continuous "
                                              "states")
    me, cs = model.model_exchange, model.co_simulation
    if me is not None:
        kind, provides = MODEL_EXCHANGE, me.provides_directional_derivative
    elif cs is not None and cs.provides_directional_derivative:
        kind, provides = CO_SIMULATION, True
        fixed = [s.name for s, _ in pairs if s.initial not in ("exact", "approx")]
        if fixed:
            raise NotLinearizable(
                f"{name} is a co-simulation FMU whose states {', '.join(fixed)} have no start "
                "value to set (initial is not exact or approx), so its derivatives cannot be "
                "evaluated at a chosen point", "use the FMU's Model Exchange interface")
        if finite_differences:
            raise NotLinearizable(f"{name} has Co-Simulation only: finite differences would "
                                  "re-initialise it twice per column; its directional "
                                  "derivatives are exact", "leave out --finite-differences")
    else:
        raise NotLinearizable(
            f"{name} has no Model Exchange interface and its Co-Simulation interface provides "
            "no directional derivatives: a co-simulation FMU's state derivatives can only be "
            "observed by stepping it, not evaluated at a chosen point",
            "export the FMU with Model Exchange, or with providesDirectionalDerivative=\"true\"")
    inputs = tuple(v for v in model.variables.values()
                   if v.causality == "input" and v.type == REAL)
    outputs = tuple(v for v in model.variables.values()
                    if v.causality == "output" and v.type == REAL)
    return Interface(kind=kind, analytic=provides and not finite_differences,
                     states=tuple(s for s, _ in pairs), derivatives=tuple(d for _, d in pairs),
                     inputs=inputs, outputs=outputs)


SetValues = Sequence[tuple[Variable, object]]


class Evaluator:
    """An instance of the FMU for evaluations at points (x, u) at the time `time`.

    values: parameters and other start values, set before each initialisation (the states
    and inputs are set per point). Use as a context manager."""

    def __init__(self, model: FmuModel, iface: Interface, values: SetValues, time: float,
                 instance_name: str = "instance"):
        self.model = model
        self.iface = iface
        self.time = time
        point_vars = {v.name for v in (*iface.states, *iface.inputs)}
        self.values = [(v, x) for v, x in values if v.name not in point_vars]
        self._log = PointLog(instance_name)
        self._folder: Path | None = extract(model)
        self._x_vr = [v.vr for v in iface.states]
        self._u_vr = [v.vr for v in iface.inputs]
        self._dx_vr = [v.vr for v in iface.derivatives]
        self._y_vr = [v.vr for v in iface.outputs]
        self._initialised = False
        try:
            self.fmu = open_point(model, self._folder, instance_name,
                                  iface.kind == MODEL_EXCHANGE, self._log)
        except Exception:
            remove_extracted(self._folder)
            self._folder = None
            raise EvaluationError(self._said(
                f"{call_name(model, 'Instantiate')} failed")) from None
        self._live = True

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        if self._live:
            self._live = False
            self.fmu.free()
        if self._folder is not None:
            remove_extracted(self._folder)
            self._folder = None

    # -- calls ------------------------------------------------------------------------------
    def _said(self, what: str) -> str:
        said = self._log.last_problem
        return f"{what}; the FMU said: {said}" if said else f"{what} (the FMU logged nothing)"

    def _call(self, what: str, action: Callable[[], object]) -> object:
        self._log.last_problem = None
        try:
            return action()
        except Exception:
            raise EvaluationError(self._said(f"{what} failed")) from None

    def _name(self, function: str) -> str:
        return self.fmu.call_name(function)

    def _set_real(self, vrs: list[int], values: FloatArray, what: str) -> None:
        if vrs:
            self._call(what, lambda: self.fmu.set_real(vrs, [float(v) for v in values]))

    def _set_values(self) -> None:
        for var, value in self.values:
            try:
                self._call(f"setting {var.name} = {value!r}",
                           lambda var=var, value=value: self.fmu.set_value(var, value))
            except EvaluationError as exc:
                raise SetupError(str(exc)) from None

    def _initialise(self, x: FloatArray, u: FloatArray) -> None:
        fmu = self.fmu
        if self._initialised:
            self._call(self._name("Reset"), fmu.reset)
        self._call(self._name("SetupExperiment"), lambda: fmu.setup(self.time))
        self._set_values()
        settable = [i for i, v in enumerate(self.iface.states) if v.settable_before_init]
        self._set_real([self._x_vr[i] for i in settable], x[settable], "setting the states")
        self._set_real(self._u_vr, u, "setting the inputs")
        self._call(self._name("EnterInitializationMode"), fmu.enter_initialization)
        self._call(self._name("ExitInitializationMode"), fmu.exit_initialization)
        self._initialised = True
        if fmu.model_exchange:
            for _ in range(100):  # event iteration at the start time
                if not self._call(self._name("NewDiscreteStates"), fmu.new_discrete_states):
                    break
            self._call(self._name("EnterContinuousTimeMode"), fmu.enter_continuous_time_mode)

    def _at(self, x: FloatArray, u: FloatArray) -> None:
        """Bring the instance to the point (x, u)."""
        fmu = self.fmu
        if not fmu.model_exchange:
            self._initialise(x, u)
            return
        if not self._initialised:
            self._initialise(x, u)
        self._call(self._name("SetTime"), lambda: fmu.set_time(self.time))
        self._set_real(self._u_vr, u, "setting the inputs")
        self._call(self._name("SetContinuousStates"), lambda: fmu.set_states(list(x)))

    def _read(self) -> tuple[FloatArray, FloatArray]:
        fmu = self.fmu
        n = len(self._x_vr)
        if fmu.model_exchange:
            dx = np.array(self._call(self._name("GetDerivatives"), lambda: fmu.derivatives(n)),
                          dtype=np.float64)
        else:
            dx = np.array(self._call(self._name("GetReal") + " (derivatives)",
                                     lambda: fmu.get_real(self._dx_vr)), dtype=np.float64)
        y = np.array(self._call(self._name("GetReal") + " (outputs)",
                                lambda: fmu.get_real(self._y_vr))
                     if self._y_vr else [], dtype=np.float64)
        return dx, y

    # -- the API ----------------------------------------------------------------------------
    def evaluate(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The state derivatives and the outputs at (x, u)."""
        self._at(x, u)
        dx, y = self._read()
        bad = [v.name for v, d in zip(self.iface.states, dx, strict=True) if not np.isfinite(d)]
        if bad:
            raise EvaluationError(f"the derivative of {', '.join(bad)} is not finite")
        return dx, y

    def jacobian(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray,
                                                               FloatArray, FloatArray]:
        """A = d(dx)/dx, B = d(dx)/du, C = dy/dx, D = dy/du at (x, u)."""
        nx, nu, ny = len(x), len(u), len(self._y_vr)
        columns = np.zeros((nx + ny, nx + nu))
        if self.iface.analytic:
            self._at(x, u)
            unknowns = self._dx_vr + self._y_vr
            for j, known in enumerate(self._x_vr + self._u_vr):
                columns[:, j] = self._call(
                    self._name("GetDirectionalDerivative"),
                    lambda known=known: self.fmu.directional_derivative(unknowns, known))
        else:
            z = np.concatenate([x, u])
            for j in range(nx + nu):
                h = FD_STEP * max(1.0, abs(z[j]))
                up, down = z.copy(), z.copy()
                up[j] += h
                down[j] -= h
                f_up = np.concatenate(self.evaluate(up[:nx], up[nx:]))
                f_down = np.concatenate(self.evaluate(down[:nx], down[nx:]))
                columns[:, j] = (f_up - f_down) / (up[j] - down[j])
            self._at(x, u)
        if not np.all(np.isfinite(columns)):
            raise EvaluationError("the Jacobian has entries that are not finite")
        return (columns[:nx, :nx], columns[:nx, nx:], columns[nx:, :nx], columns[nx:, nx:])

    # -- for parameter estimation (orchestrate.estimate) ------------------------------------
    def restart(self, values: SetValues, x: FloatArray, u: FloatArray) -> None:
        """Initialise afresh (a reset when initialised before) with these parameter and
        start values, at (x, u): the way to change a `fixed` parameter."""
        point_vars = {v.name for v in (*self.iface.states, *self.iface.inputs)}
        self.values = [(v, x_) for v, x_ in values if v.name not in point_vars]
        try:
            self._initialise(x, u)
        except EvaluationError:
            self._initialised = True    # the instance may be in its error state: the next
            raise                       # (re)start begins with a reset

    def native(self) -> tuple[int, dict[str, int]]:
        """The instance's C handle and the addresses of its C functions (Model Exchange, after
        the first evaluation), for compiled callers that evaluate it at many points
        (orchestrate.fmi.instance.PointInstance.native says which)."""
        if not self.fmu.model_exchange or not self._initialised:
            raise EvaluationError("native calls need an initialised Model Exchange instance")
        try:
            return self.fmu.native()
        except NotImplementedError as exc:
            raise EvaluationError(str(exc)) from None
