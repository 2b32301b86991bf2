"""Helicopter.fmu as Model Exchange, and its analytic directional derivatives.

Expectations come from outside the FMU's generated code: the reference trajectories of
references/ (the hand-typed reference model, DOP853 at 1e-12), central differences of the
FMU's own fmi2GetDerivatives and outputs, the numerically observed dependencies of each
unknown, and the Co-Simulation interface of the same binary.
"""

from __future__ import annotations

import ctypes
import itertools
from collections.abc import Iterator
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model
from fmpy.model_description import Unknown
from fmpy.util import read_csv
from support import LoadedFmu, load, set_values

from helirig.reference import model as rm
from helirig.reference.cases import CASES, ReferenceCase

ROOT = Path(__file__).resolve().parents[2]
STATES = list(rm.STATE_NAMES)
INPUTS = ["u1", "u2"]
OUTPUTS = ["F1", "F2", "tau_phi", "tau_theta", "E_kin", "E_pot", "E", "p_phi"]
DERIVATIVES = [f"der({s})" for s in STATES]
PARAMETERS = ["l1", "l2", "m_l", "h", "m_w", "l_w", "m1", "m2", "T1", "T2", "k1", "k2", "C1",
              "C2", "D1", "D2", "J_A", "g"]


@pytest.fixture(scope="module")
def heli(helicopter_fmu: Path) -> Iterator[LoadedFmu]:
    loaded = load(helicopter_fmu)
    yield loaded
    loaded.close()


# ---- the interface ---------------------------------------------------------------------------

def test_both_interfaces_and_the_states(heli: LoadedFmu) -> None:
    md = heli.md
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "Helicopter"
    assert md.modelExchange.providesDirectionalDerivative
    assert md.coSimulation.providesDirectionalDerivative
    assert md.numberOfContinuousStates == 6 and md.numberOfEventIndicators == 2  # end stops
    assert [d.variable.name for d in md.derivatives] == DERIVATIVES
    assert [d.variable.derivative.name for d in md.derivatives] == STATES
    units = {v.name: v.unit for v in md.modelVariables}
    assert [units[d] for d in DERIVATIVES] == ["rad/s", "rad/s2", "rad/s", "rad/s2", "rad/s2",
                                               "rad/s2"]


# ---- Model Exchange against the reference trajectories ---------------------------------------

def _held(inputs: np.ndarray) -> np.ndarray:
    """The input table as fmpy's zero-order hold: a repeated time where the value changes."""
    rows = [tuple(inputs[0])]
    for prev, cur in itertools.pairwise(inputs):
        if (cur["u1"], cur["u2"]) != (prev["u1"], prev["u2"]):
            rows.append((cur["time"], prev["u1"], prev["u2"]))
        rows.append(tuple(cur))
    return np.array(rows, dtype=inputs.dtype)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_model_exchange_matches_the_reference(helicopter_fmu: Path,
                                              case: ReferenceCase) -> None:
    """fmpy's own Model Exchange loop (CVode, rtol 1e-13) on every reference case: every
    state within 1e-6 of the 1e-12 DOP853 reference at every output point."""
    name = case.name
    inputs = read_csv(str(ROOT / "references" / f"{name}_in.csv"))
    ref = read_csv(str(ROOT / "references" / f"{name}_ref.csv"))
    res = fmpy.simulate_fmu(str(helicopter_fmu), fmi_type="ModelExchange",
                            stop_time=case.stop, output_interval=case.step,
                            relative_tolerance=1e-13, input=_held(inputs),
                            start_values={**case.parameters, **case.start},
                            output=STATES, record_events=False)
    np.testing.assert_allclose(res["time"], ref["time"], rtol=0, atol=1e-9)
    errors = {s: float(np.max(np.abs(res[s] - ref[s]))) for s in STATES}
    print(f"{name}: Model Exchange vs reference, largest error {max(errors.values()):.2e}")
    assert max(errors.values()) <= 1e-6, errors


# ---- directional derivatives against central differences -------------------------------------

class _Point:
    """A Model Exchange instance in continuous-time mode at a given state and input."""

    def __init__(self, heli: LoadedFmu, fmu: FMU2Model) -> None:
        self.heli, self.fmu = heli, fmu
        self.der_vr = [heli.vr[d] for d in DERIVATIVES]
        self.out_vr = [heli.vr[o] for o in OUTPUTS]
        self.known_vr = [heli.vr[n] for n in (*STATES, *INPUTS)]

    def start(self, params: dict[str, float | bool], x: np.ndarray, u: np.ndarray) -> None:
        fmu = self.fmu
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        set_values(fmu, self.heli, params)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        self.set(x, u)

    def set(self, x: np.ndarray, u: np.ndarray) -> None:
        buf = np.ascontiguousarray(x, dtype=np.float64)
        self.fmu.setContinuousStates(buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 6)
        self.fmu.setReal([self.heli.vr[n] for n in INPUTS], list(u))

    def values(self) -> np.ndarray:
        """(der(x), y): the state derivatives, then the outputs."""
        dx = np.zeros(6)
        self.fmu.getDerivatives(dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 6)
        return np.concatenate([dx, self.fmu.getReal(self.out_vr)])

    def jacobian(self) -> np.ndarray:
        """d(der(x), y)/d(x, u), one directional derivative per known."""
        unknowns = self.der_vr + self.out_vr
        return np.array([self.fmu.getDirectionalDerivative(unknowns, [k], [1.0])
                         for k in self.known_vr]).T

    def at(self, z: np.ndarray) -> np.ndarray:
        self.set(z[:6], z[6:])
        return self.values()

    def central_differences(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Fourth-order central differences, (8 (f(z + h) - f(z - h)) - (f(z + 2h) -
        f(z - 2h))) / 12h, h = 1e-3 max(1, |z_j|): truncation and rounding both near 1e-12
        of the function's size (a second-order quotient's rounding error, eps |f| / h, would
        swamp the tiny entries such as d der(dtheta) / d omega2 = 2 D2 |omega2| / (J_L + h^2 m))."""
        z = np.concatenate([x, u])
        columns = []
        for j in range(8):
            step = np.zeros(8)
            step[j] = 1e-3 * max(1.0, abs(z[j]))
            near = self.at(z + step) - self.at(z - step)
            far = self.at(z + 2 * step) - self.at(z - 2 * step)
            columns.append((8.0 * near - far) / (12.0 * step[j]))
        self.set(x, u)
        return np.array(columns).T


def _random_parameters(rng: np.random.Generator) -> dict[str, float | bool]:
    """Table 1 scaled by factors in [0.5, 2], J_A in [0, 0.01], either reading."""
    base = rm.Params()
    params: dict[str, float | bool] = {n: getattr(base, n) * rng.uniform(0.5, 2.0)
                                       for n in PARAMETERS if n != "J_A"}
    params["J_A"] = rng.uniform(0.0, 0.01)
    params["corrected"] = bool(rng.integers(2))
    return params


def _random_point(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A state away from omega = 0, where omega*|omega| has no second derivative (farther
    than the difference quotients reach)."""
    omega = rng.uniform(5.0, 600.0, size=2) * rng.choice([-1.0, 1.0], size=2)
    x = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-3, 3), rng.uniform(-1.4, 1.4),
                  rng.uniform(-3, 3), omega[0], omega[1]])
    return x, rng.uniform(-10, 10, size=2)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a - b| relative to the magnitude of b's entry, or of its row where the entry
    is small (a difference quotient's rounding error scales with the function, not with the
    entry): max |a_ij - b_ij| / max(|b_ij|, 1e-6 max_j |b_ij|)."""
    scale = np.maximum(np.abs(b), 1e-6 * np.abs(b).max(axis=1, keepdims=True))
    scale[scale == 0.0] = 1.0
    return float(np.max(np.abs(a - b) / scale))


def test_directional_derivatives_match_central_differences(heli: LoadedFmu) -> None:
    """1000 random states, inputs and parameter sets of both readings: the analytic
    Jacobian within 1e-6 (relative) of central differences of the FMU's own derivatives and
    outputs."""
    rng = np.random.default_rng(11)
    fmu = heli.model("fd")
    point = _Point(heli, fmu)
    worst = 0.0
    try:
        for _ in range(1000):
            params = _random_parameters(rng)
            x, u = _random_point(rng)
            point.start(params, x, u)
            worst = max(worst, _relative(point.central_differences(x, u), point.jacobian()))
    finally:
        fmu.freeInstance()
    print(f"directional derivatives vs central differences: largest relative difference "
          f"{worst:.2e}")
    assert worst <= 1e-6


def test_co_simulation_gives_the_same_directional_derivatives(heli: LoadedFmu) -> None:
    """In Co-Simulation the derivative is that of the same continuous model at the current
    state: bit-identical to Model Exchange at the same point, also after a step."""
    values = {"theta": 0.3, "dphi": 0.5, "dtheta": -0.2, "omega1": 250.0, "omega2": -200.0,
              "u1": 2.0, "u2": -3.0, "corrected": True}
    cs = heli.slave("cs")
    me = heli.model("me")
    unknowns = [heli.vr[n] for n in (*DERIVATIVES, *OUTPUTS, *STATES)]
    knowns = [heli.vr[n] for n in (*STATES, *INPUTS)]
    seed = [0.3, -1.0, 2.0, 0.7, 1e-3, -2e-3, 0.5, -0.25]
    try:
        for fmu in (cs, me):
            fmu.setupExperiment(startTime=0.0)
            set_values(fmu, heli, values)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        me.newDiscreteStates()
        me.enterContinuousTimeMode()
        first = cs.getDirectionalDerivative(unknowns, knowns, seed)
        assert first == me.getDirectionalDerivative(unknowns, knowns, seed)
        # the states' rows: d x_i / d known = seed of x_i
        assert first[-6:] == seed[:6]
        cs.doStep(0.0, 0.1)
        state = cs.getReal([heli.vr[s] for s in STATES])
        buf = np.array(state)
        me.setTime(0.1)
        me.setContinuousStates(buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 6)
        after = cs.getDirectionalDerivative(unknowns, knowns, seed)
        assert after == me.getDirectionalDerivative(unknowns, knowns, seed)
        assert after != first
    finally:
        cs.freeInstance()
        me.freeInstance()


# ---- the dependencies of <ModelStructure> ----------------------------------------------------

def _declared(unknowns: list[Unknown]) -> dict[str, set[str]]:
    return {u.variable.name: {d.name for d in (u.dependencies or [])} for u in unknowns}


def test_outputs_and_derivatives_declare_exactly_what_they_depend_on(heli: LoadedFmu) -> None:
    """At generic points (both readings) an unknown's central difference with respect to a
    state or input is non-zero exactly for the knowns its dependencies list."""
    declared = {**_declared(heli.md.outputs), **_declared(heli.md.derivatives)}
    rng = np.random.default_rng(5)
    fmu = heli.model("deps")
    point = _Point(heli, fmu)
    seen: dict[str, set[str]] = {n: set() for n in (*DERIVATIVES, *OUTPUTS)}
    try:
        for corrected in (False, True):
            for _ in range(3):
                x, u = _random_point(rng)
                point.start({"corrected": corrected}, x, u)
                fd = point.central_differences(x, u)
                for i, name in enumerate((*DERIVATIVES, *OUTPUTS)):
                    seen[name] |= {k for k, v in zip((*STATES, *INPUTS), fd[i], strict=True)
                                   if abs(v) > 1e-9 * max(1.0, float(np.abs(fd[i]).max()))}
    finally:
        fmu.freeInstance()
    for name, knowns in seen.items():
        assert declared[name] == knowns, name
    for state in STATES:                # a state as an output depends on itself only
        assert declared[state] == {state}


def test_initial_unknowns_declare_exactly_what_they_depend_on(heli: LoadedFmu) -> None:
    """Changing one start value, input or parameter before initialisation changes exactly
    the initial unknowns that list it (corrected = true, where every term is active)."""
    declared = _declared(heli.md.initialUnknowns)
    # the Real ones: the end stops' Integer outputs (on_stop, stop_impacts) are constant with
    # end_stops = false and declared conservatively (tests/fmu_src/test_end_stops.py)
    types = {v.name: v.type for v in heli.md.modelVariables}
    names = [n for n in declared if types[n] == "Real"]
    base: dict[str, float | bool] = {"theta": 0.3, "dphi": 0.5, "dtheta": -0.2,
                                     "omega1": 250.0, "omega2": -200.0, "u1": 2.0, "u2": -3.0,
                                     "corrected": True}

    def initial(values: dict[str, float | bool]) -> np.ndarray:
        fmu = heli.model("initial")
        try:
            fmu.setupExperiment(startTime=0.0)
            set_values(fmu, heli, values)
            fmu.enterInitializationMode()
            return np.array(fmu.getReal([heli.vr[n] for n in names]))
        finally:
            fmu.freeInstance()

    reference = initial(base)
    defaults = {v.name: v.start for v in heli.md.modelVariables}
    for known in (*STATES, *INPUTS, *PARAMETERS, "corrected"):
        changed = dict(base)
        if known == "corrected":
            changed[known] = False
        else:
            value = float(base.get(known, float(defaults[known])))
            changed[known] = value * 1.1 if value != 0.0 else 0.01
        moved = {n for n, a, b in zip(names, initial(changed), reference, strict=True) if a != b}
        expected = {n for n in names if known in declared[n]}
        assert moved == expected, known
