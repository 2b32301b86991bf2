"""Simulations of a Model Exchange FMU with forward sensitivities, for estimation.

A :class:`Bank` holds the instances of one parameter vector p: the base instance at p and,
for each free parameter k, two instances at p ± h_k e_k (h_k = cbrt(eps) · |p_k|, each
initialised with its parameters before the end of its initialisation: the Helicopter's
parameters are ``fixed``, so they are never set after initialisation). The integration
(:mod:`orchestrate.estimate.kernel`) takes ∂f/∂x·S from the base instance's directional
derivatives and ∂f/∂p_k from the central difference of the two perturbed instances'
state derivatives at the same state and input; no simulation is repeated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from orchestrate.control.evaluator import EvaluationError, Evaluator, Interface, SetValues
from orchestrate.estimate.kernel import IntegrationFailed, Native, Trajectory, integrate
from orchestrate.fmi.description import FmuModel, Variable

FloatArray = NDArray[np.float64]
PARAMETER_STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)
RTOL = 1e-10      # the augmented system's error control (docs/estimation.md)
ATOL = 1e-10


class SimulationFailed(Exception):
    """The FMU could not be initialised or simulated at a trial point."""


@dataclass(frozen=True)
class Experiment:
    """What the kernel needs of one experiment: sample times, the FMU's inputs at them (held
    until the next sample), the fitted outputs' value references."""

    times: FloatArray
    inputs: FloatArray          # nt x nu, every Real input of the FMU
    outputs: list[int]          # value references of the fitted outputs


def _replace(values: SetValues, changes: dict[str, tuple[Variable, float]]) -> SetValues:
    kept = [(v, x) for v, x in values if v.name not in changes]
    return [*kept, *changes.values()]


class Bank:
    """The base instance and the 2·n_p perturbed instances of the free parameters."""

    def __init__(self, model: FmuModel, iface: Interface, values: SetValues,
                 parameters: Sequence[Variable], time: float, name: str,
                 sensitivities: bool = True):
        self.model, self.iface, self.values = model, iface, list(values)
        self.parameters = list(parameters)
        count = 1 + (2 * len(self.parameters) if sensitivities else 0)
        self.evaluators: list[Evaluator] = []
        try:
            for i in range(count):
                self.evaluators.append(Evaluator(model, iface, self.values, time,
                                                 f"{name}" if i == 0 else f"{name}~{i}"))
        except BaseException:
            self.close()
            raise
        self._sensitivities = sensitivities
        self.natives: list[Native] = []
        self.steps = np.zeros(len(self.parameters))
        self.vrs = {"dx": [v.vr for v in iface.derivatives], "x": [v.vr for v in iface.states],
                    "u": [v.vr for v in iface.inputs]}

    def close(self) -> None:
        for e in self.evaluators:
            e.close()
        self.evaluators = []

    def __enter__(self) -> Bank:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def sensitivities(self) -> bool:
        return self._sensitivities

    def set(self, p: FloatArray, x: FloatArray, u: FloatArray) -> None:
        """Initialise every instance for the parameter vector p (physical values);
        SimulationFailed when the FMU rejects it."""
        def values(q: FloatArray) -> SetValues:
            return _replace(self.values, {v.name: (v, float(x_)) for v, x_ in
                                          zip(self.parameters, q, strict=True)})
        self.steps = PARAMETER_STEP * np.maximum(np.abs(p), 1e-300)
        vectors = [p]
        if self.sensitivities:
            for k in range(len(p)):
                up, down = p.copy(), p.copy()
                up[k] += self.steps[k]
                down[k] -= self.steps[k]
                vectors += [up, down]
                self.steps[k] = up[k] - down[k]
        try:
            for evaluator, q in zip(self.evaluators, vectors, strict=True):
                evaluator.restart(values(q), x, u)
            self.natives = [Native(*e.native()) for e in self.evaluators]
        except EvaluationError as exc:
            self.natives = []
            raise SimulationFailed(str(exc)) from None

    def simulate(self, experiment: Experiment, x0: FloatArray, s0: FloatArray | None,
                 scales: FloatArray, rtol: float = RTOL, atol: float = ATOL) -> Trajectory:
        """Outputs and (with s0, nx x ns) their sensitivities with respect to the scaled
        quantities: the parameters p_k / scales[k] in the first n_p columns, then whatever
        s0's further columns seed (initial states). SimulationFailed when it cannot."""
        if not self.natives:
            raise SimulationFailed("the instances are not initialised")
        vrs = {**self.vrs, "y": list(experiment.outputs)}
        if s0 is None or not self.sensitivities:
            instances, n_p, n_s, dp = self.natives[:1], 0, 0, np.zeros(0)
            z0 = np.asarray(x0, dtype=np.float64)
        else:
            instances, n_p, n_s = self.natives, len(self.parameters), s0.shape[1]
            dp = self.steps / scales[:n_p]
            z0 = np.concatenate([x0, s0.T.ravel()])
        try:
            return integrate(instances, vrs, n_p, n_s, dp, experiment.times,
                             experiment.inputs, z0, rtol, atol)
        except IntegrationFailed as exc:
            raise SimulationFailed(str(exc)) from None
