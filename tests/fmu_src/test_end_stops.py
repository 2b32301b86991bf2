"""The end stops of Helicopter.fmu (docs/model.md#end-stops) against the independent
reference model with the same semantics (helirig.reference.stops.simulate_with_stops, scipy
DOP853 with terminal events), closed forms and conservation laws; end_stops = false bit for
bit as before the stops existed; and the FMI 3.0 Helicopter (its event indicators declared as
<EventIndicator> elements) bit for bit the FMI 2.0 one through the impacts."""

from __future__ import annotations

import ctypes
import functools
import itertools
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import platform, simulate_fmu
from fmpy.fmi2 import fmi2Error, fmi2EventInfo, fmi2OK
from support import LoadedFmu, load, load3, set_values

from helirig.reference.model import STATE_NAMES, Params, lumped, potential_energy, rhs
from helirig.reference.stops import StopRun, Stops, simulate_with_stops

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "end_stops_off_golden.json"
STATES = list(STATE_NAMES)
T_END, DT = 10.0, 0.01
TIMES = np.round(np.arange(round(T_END / DT) + 1) * DT, 10)

# Two 10 s scenarios: (start values, piecewise-constant voltages (time, u1, u2)).
SCENARIOS: dict[str, tuple[dict[str, float], list[tuple[float, float, float]]]] = {
    # rotors off: thrown up from 0.5 rad, the arm hits the upper stop (gravity pulls it away
    # from there), then falls onto the lower one and bounces until it rests
    "thrown": ({"theta": 0.5, "dtheta": 2.0}, [(0.0, 0.0, 0.0)]),
    # rotors spinning up from rest: the arm first falls onto the lower stop, lifts off, is
    # driven into the upper stop and held there, falls back when u1 is cut, is lifted again
    "driven": ({"theta": 0.0}, [(0.0, 6.0, 0.0), (3.0, 0.0, 0.0), (7.0, 4.0, -1.0)]),
}
RESTITUTIONS = (0.0, 0.3, 0.8)


def _voltages(rows: list[tuple[float, float, float]]) -> Any:
    def u(t: float) -> tuple[float, float]:
        value = rows[0][1:]
        for row in rows:
            if t >= row[0]:
                value = row[1:]
        return value
    return u


def _input_signal(rows: list[tuple[float, float, float]]) -> np.ndarray:
    """fmpy's input table for piecewise-constant voltages (a repeated time is a step)."""
    table: list[tuple[float, float, float]] = []
    for i, row in enumerate(rows):
        if i:
            table.append((row[0], *rows[i - 1][1:]))
        table.append(row)
    table.append((T_END, *rows[-1][1:]))
    return np.array(table, dtype=[("time", float), ("u1", float), ("u2", float)])


@functools.cache
def reference(scenario: str, e: float, corrected: bool) -> StopRun:
    start, rows = SCENARIOS[scenario]
    x0 = np.array([start.get(n, 0.0) for n in STATES])
    return simulate_with_stops(Params(corrected=corrected), Stops(restitution=e), x0, TIMES,
                               _voltages(rows), [r[0] for r in rows])


def _run(fmu: Path, scenario: str, e: float, corrected: bool, interface: str) -> np.ndarray:
    start, rows = SCENARIOS[scenario]
    me = interface == "ModelExchange"
    return simulate_fmu(
        str(fmu), fmi_type=interface, stop_time=T_END, output_interval=DT,
        start_values={**start, "corrected": corrected, "end_stops": True, "restitution": e},
        input=_input_signal(rows), output=[*STATES, "on_stop", "stop_impacts", "E"],
        **({"relative_tolerance": 1e-12, "record_events": False} if me else {}))


@pytest.mark.parametrize("interface", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("e", RESTITUTIONS)
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_every_state_follows_the_reference_through_the_impacts(helicopter_fmu, scenario, e,
                                                               corrected, interface):
    """Every state within 1e-6 of the reference at every 10 ms over 10 s; the same impacts
    and the same resting periods."""
    ref = reference(scenario, e, corrected)
    res = _run(helicopter_fmu, scenario, e, corrected, interface)
    assert len(res) == len(TIMES)
    x = np.column_stack([res[n] for n in STATES])
    assert float(np.max(np.abs(x - ref.x))) <= 1e-6
    assert ref.impacts[-1] >= (1 if e == 0.0 else 5)            # several impacts
    np.testing.assert_array_equal(res["stop_impacts"], ref.impacts)
    np.testing.assert_array_equal(res["on_stop"], ref.on_stop)
    lo, hi = Stops().theta_min, Stops().theta_max
    assert np.all((res["theta"] >= lo) & (res["theta"] <= hi))
    resting = res["on_stop"] != 0
    assert np.all(res["dtheta"][resting] == 0.0)
    assert np.all(res["theta"][resting] == np.where(res["on_stop"][resting] < 0, lo, hi))


@pytest.mark.parametrize("corrected", [False, True])
def test_both_stops_rest_and_take_off_in_the_driven_scenario(corrected):
    """The driven scenario rests on both stops and leaves both (e = 0)."""
    ref = reference("driven", 0.0, corrected)
    visits = [int(s) for s, prev in zip(ref.on_stop[1:], ref.on_stop[:-1], strict=True)
              if s != prev]
    assert visits[:4] == [-1, 0, 1, 0]


@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("e", RESTITUTIONS)
def test_energy_drops_by_e_squared_at_each_impact(helicopter_fmu, e, corrected):
    """Rotors off and dphi = 0: between impacts E = T + V is conserved; an impact on a stop
    leaves E - V(stop) (the kinetic energy there) multiplied by e^2, per impact."""
    res = _run(helicopter_fmu, "thrown", e, corrected, "CoSimulation")
    p = Params(corrected=corrected)
    ref = reference("thrown", e, corrected)
    sides = [-1 if before[2] < 0 else 1 for _, before, _ in ref.impact_log]
    m, _, l_c = lumped(p)

    def v_stop(side: int) -> float:
        theta = Stops().angle(side)
        return m * p.g * (l_c * math.sin(theta) + p.h * math.cos(theta))   # (6b)

    assert v_stop(-1) == pytest.approx(potential_energy(p, [0, 0, -0.98, 0, 0, 0]), rel=1e-14)
    energy: dict[int, float] = {}
    for count, value in zip(res["stop_impacts"], res["E"], strict=True):
        if int(count) in energy:
            assert value == pytest.approx(energy[int(count)], rel=1e-7, abs=1e-9)
        energy.setdefault(int(count), float(value))
    counts = sorted(energy)
    checked = 0
    for a, b in itertools.pairwise(counts):
        if b != a + 1:
            continue                  # several impacts within one communication step
        side = sides[a]
        kinetic_before = energy[a] - v_stop(side)
        kinetic_after = energy[b] - v_stop(side)
        assert kinetic_before > 0
        assert kinetic_after == pytest.approx(e * e * kinetic_before, rel=1e-6, abs=1e-9)
        checked += 1
    assert checked >= (1 if e == 0.0 else 4)


def _slave(loaded: LoadedFmu, values: dict[str, Any]) -> Any:
    fmu = loaded.slave(logging_on=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    set_values(fmu, loaded, values)
    fmu.exitInitializationMode()
    return fmu


@pytest.fixture(scope="module")
def heli(helicopter_fmu: Path) -> Iterator[LoadedFmu]:
    loaded = load(helicopter_fmu)
    yield loaded
    loaded.close()


def _takeoff_time(u1: float, corrected: bool) -> float:
    """Resting on the lower stop with D1 = 0 (no reaction torque, so dphi stays 0) and
    u2 = 0: (12) gives D22 ddtheta = l1 C1 w1^2 - m g (l_c cos - h sin) at theta_min, and
    w1 = (u1/k1)(1 - exp(-t/T1)) (16): the arm leaves when the thrust lifts its weight."""
    p = Params(corrected=corrected)
    m, _, l_c = lumped(p)
    theta = Stops().theta_min
    w1 = math.sqrt(m * p.g * (l_c * math.cos(theta) - p.h * math.sin(theta)) / (p.l1 * p.C1))
    return -p.T1 * math.log(1.0 - w1 * p.k1 / u1)


@pytest.mark.parametrize("corrected", [False, True])
def test_take_off_at_the_closed_form_instant(heli, corrected):
    """Starting at rest on the lower stop: resting (on_stop = -1, theta held) until the
    closed-form take-off instant, free from then on (Co-Simulation)."""
    t_off = _takeoff_time(5.0, corrected)
    assert 0.5 < t_off < 5.0
    vr = [heli.vr[n] for n in ("theta", "dtheta")]
    for t_stop, resting in ((t_off - 1e-7, -1), (t_off + 1e-7, 0)):
        fmu = _slave(heli, {"end_stops": True, "theta": -0.98, "D1": 0.0, "u1": 5.0,
                            "corrected": corrected})
        try:
            assert fmu.getInteger([heli.vr["on_stop"]]) == [-1]
            fmu.doStep(0.0, t_stop)
            assert fmu.getInteger([heli.vr["on_stop"], heli.vr["stop_impacts"]]) == [resting, 0]
            theta, dtheta = fmu.getReal(vr)
            if resting:
                assert (theta, dtheta) == (-0.98, 0.0)
            else:
                assert 0.0 < dtheta < 1e-9 and theta >= -0.98
        finally:
            fmu.freeInstance()


@pytest.mark.parametrize("corrected", [False, True])
def test_take_off_in_model_exchange(helicopter_fmu, corrected):
    """The same take-off through fmpy's Model Exchange loop (a state event)."""
    t_off = _takeoff_time(5.0, corrected)
    res = simulate_fmu(str(helicopter_fmu), fmi_type="ModelExchange", stop_time=4.0,
                       output_interval=0.001, relative_tolerance=1e-12, record_events=False,
                       start_values={"end_stops": True, "theta": -0.98, "D1": 0.0, "u1": 5.0,
                                     "corrected": corrected},
                       output=["theta", "dtheta", "on_stop"])
    resting = res["time"][res["on_stop"] == -1]
    assert resting[0] == 0.0 and resting[-1] <= t_off < resting[-1] + 0.001 + 1e-9
    assert np.all(res["theta"][res["on_stop"] == -1] == -0.98)
    after = (res["time"] > t_off) & (res["time"] < t_off + 0.2)   # lifting, still low
    assert np.all(res["on_stop"][after] == 0) and np.all(res["theta"][after] > -0.98)
    assert np.all(np.diff(res["theta"][after]) > 0)


def test_model_exchange_events_and_indicators(heli):
    """The event indicators: 1.0 without stops; theta - theta_min and theta_max - theta in
    flight; resting, the acceleration into the stop. fmi2NewDiscreteStates applies an impact
    and says the continuous states changed; derivatives and their Jacobian rows of theta and
    dtheta are 0 at rest."""
    fmu = heli.model()
    info = fmi2EventInfo()
    z = (ctypes.c_double * 2)()

    def indicators() -> list[float]:
        assert fmu.dll.fmi2GetEventIndicators(fmu.component, z, 2) == fmi2OK
        return list(z)

    try:
        for values, expected in (({}, [1.0, 1.0]),
                                 ({"end_stops": True, "theta": 0.1}, [1.08, 0.8])):
            fmu.reset()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            set_values(fmu, heli, values)
            fmu.exitInitializationMode()
            assert indicators() == pytest.approx(expected, rel=1e-12)
        # arriving at the lower stop at -2 rad/s with e = 0.5: impact, then free at +1 rad/s
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        set_values(fmu, heli, {"end_stops": True, "restitution": 0.5, "theta": -0.5})
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        x = [0.0, 0.0, -0.98 - 1e-12, -2.0, 0.0, 0.0]
        fmu.setContinuousStates((ctypes.c_double * 6)(*x), 6)
        assert indicators()[0] < 0
        fmu.enterEventMode()
        assert fmu.dll.fmi2NewDiscreteStates(fmu.component, ctypes.byref(info)) == fmi2OK
        assert info.valuesOfContinuousStatesChanged
        fmu.enterContinuousTimeMode()
        state = (ctypes.c_double * 6)()
        assert fmu.dll.fmi2GetContinuousStates(fmu.component, state, 6) == fmi2OK
        assert (state[2], state[3]) == (-0.98, 1.0)
        assert fmu.getInteger([heli.vr["stop_impacts"], heli.vr["on_stop"]]) == [1, 0]
        # arriving slowly: it rests; derivatives of theta, dtheta are 0, their rows too
        fmu.setContinuousStates((ctypes.c_double * 6)(0.0, 0.3, -0.98, -1e-3, 0.0, 0.0), 6)
        fmu.enterEventMode()
        fmu.dll.fmi2NewDiscreteStates(fmu.component, ctypes.byref(info))
        fmu.enterContinuousTimeMode()
        assert fmu.getInteger([heli.vr["stop_impacts"], heli.vr["on_stop"]]) == [2, -1]
        dx = (ctypes.c_double * 6)()
        assert fmu.dll.fmi2GetDerivatives(fmu.component, dx, 6) == fmi2OK
        assert dx[2] == 0.0 and dx[3] == 0.0 and dx[0] == 0.3
        assert indicators()[0] > 0 and indicators()[1] == pytest.approx(1.88)
        knowns = [heli.vr[n] for n in STATES]
        for row in ("der(theta)", "der(dtheta)"):
            assert fmu.getDirectionalDerivative([heli.vr[row]], knowns, [1.0] * 6) == [0.0]
        # no event where nothing happens: the flags stay down
        fmu.enterEventMode()
        fmu.dll.fmi2NewDiscreteStates(fmu.component, ctypes.byref(info))
        assert not info.valuesOfContinuousStatesChanged
        # resting, states set elsewhere are kept as given but the equations use the stop;
        # the next event update puts them back on it
        fmu.enterContinuousTimeMode()
        fmu.setContinuousStates((ctypes.c_double * 6)(0.0, 0.3, -0.5, 0.7, 0.0, 0.0), 6)
        assert fmu.dll.fmi2GetDerivatives(fmu.component, dx, 6) == fmi2OK
        assert (dx[0], dx[2], dx[3]) == (0.3, 0.0, 0.0)
        assert fmu.dll.fmi2GetContinuousStates(fmu.component, state, 6) == fmi2OK
        assert (state[2], state[3]) == (-0.5, 0.7)
        assert fmu.getReal([heli.vr["E_pot"]]) == pytest.approx(
            [potential_energy(Params(), [0, 0, -0.98, 0, 0, 0])], rel=1e-12)
        fmu.enterEventMode()
        fmu.dll.fmi2NewDiscreteStates(fmu.component, ctypes.byref(info))
        assert info.valuesOfContinuousStatesChanged
        assert fmu.dll.fmi2GetContinuousStates(fmu.component, state, 6) == fmi2OK
        assert (state[2], state[3]) == (-0.98, 0.0)
        assert fmu.getInteger([heli.vr["on_stop"]]) == [-1]
        fmu.terminate()
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("values, message", [
    ({"end_stops": True, "theta": 1.0}, "theta = 1 rad lies outside the end stops"),
    ({"end_stops": True, "theta": -1.2}, "lies outside the end stops"),
    ({"theta_min": 0.5, "theta_max": 0.5}, "theta_min must be below theta_max"),
])
def test_inconsistent_stops_are_rejected_at_initialisation(heli, values, message):
    heli.messages.clear()
    fmu = heli.slave(logging_on=True)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        set_values(fmu, heli, values)
        assert fmu.dll.fmi2ExitInitializationMode(fmu.component) == fmi2Error
        assert any(message in m for m in heli.errors()), heli.errors()
    finally:
        fmu.freeInstance()


def test_without_stops_theta_is_unlimited(heli):
    fmu = _slave(heli, {"theta": 2.0, "theta_min": -0.1, "theta_max": 0.1})
    try:
        fmu.doStep(0.0, 0.5)
        assert fmu.getInteger([heli.vr["on_stop"], heli.vr["stop_impacts"]]) == [0, 0]
    finally:
        fmu.freeInstance()


@pytest.mark.skipif(platform != "linux64", reason="recorded on linux64")
@pytest.mark.parametrize("case", sorted(json.loads(GOLDEN.read_text())["cases"]))
def test_without_stops_every_bit_is_as_before(helicopter_fmu, case):
    """end_stops = false (the default): the trajectories of the FMU built before the end stops
    existed (tests/data/end_stops_off_golden.json), bit for bit, in both interfaces."""
    c = json.loads(GOLDEN.read_text())["cases"][case]
    inputs = (None if c["inputs"] is None else
              np.array([tuple(r) for r in c["inputs"]],
                       dtype=[("time", float), ("u1", float), ("u2", float)]))
    me = c["fmi_type"] == "ModelExchange"
    res = simulate_fmu(str(helicopter_fmu), fmi_type=c["fmi_type"], stop_time=c["stop_time"],
                       output_interval=c["output_interval"],
                       start_values={**c["start"], "corrected": c["corrected"]}, input=inputs,
                       output=c["columns"],
                       **({"relative_tolerance": 1e-12, "record_events": False} if me else {}))
    expected = np.array([[float.fromhex(v) for v in row] for row in c["rows"]])
    got = np.column_stack([res[n] for n in ["time", *c["columns"]]])
    assert got.shape == expected.shape
    assert np.array_equal(got, expected)


# ---- FMI 3.0 ----------------------------------------------------------------------------------

@pytest.mark.parametrize("interface", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("e", [0.0, 0.8])
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_fmi3_fmu_equals_the_fmi2_fmu_through_the_impacts(fmus, fmus3, scenario, e, corrected,
                                                          interface):
    """The FMI 3.0 Helicopter in fmpy's FMI 3.0 Co-Simulation and Model Exchange loops (the
    latter finds the state events through the two <EventIndicator> variables): every sample
    of every state, on_stop, stop_impacts and E bit for bit the FMI 2.0 FMU's in fmpy's FMI 2.0
    loops, with several impacts; and, as the 2.0 FMU, within 1e-6 of the reference."""
    ref = reference(scenario, e, corrected)
    res2 = _run(fmus["Helicopter"], scenario, e, corrected, interface)
    res3 = _run(fmus3["Helicopter"], scenario, e, corrected, interface)
    assert res3.dtype == res2.dtype and res3.shape == res2.shape == (len(TIMES),)
    differ = [n for n in res2.dtype.names if res3[n].tobytes() != res2[n].tobytes()]
    assert not differ, f"FMI 3.0 differs from FMI 2.0 in {differ}"
    assert ref.impacts[-1] >= (1 if e == 0.0 else 5)            # several impacts
    np.testing.assert_array_equal(res3["stop_impacts"], ref.impacts)
    np.testing.assert_array_equal(res3["on_stop"], ref.on_stop)
    x = np.column_stack([res3[n] for n in STATES])
    assert float(np.max(np.abs(x - ref.x))) <= 1e-6


def test_fmi3_model_exchange_events_and_indicators(fmus3):
    """fmi3GetEventIndicators: the values of the variables the <EventIndicator> elements name
    (stop_lower_indicator, stop_upper_indicator), 1.0 without stops, the distances to the
    stops in flight, resting the acceleration into the stop (the reference's -ddtheta) and
    the span; fmi3UpdateDiscreteStates applies the impact and the rest and reports
    valuesOfContinuousStatesChanged."""
    loaded = load3(fmus3["Helicopter"])
    fmu = loaded.model()
    named = [u.variable.name for u in loaded.md.eventIndicators]
    assert named == ["stop_lower_indicator", "stop_upper_indicator"]
    z = (ctypes.c_double * 2)()

    def indicators() -> list[float]:
        assert fmu.dll.fmi3GetEventIndicators(fmu.component, z, 2) == 0
        assert list(z) == fmu.getFloat64([loaded.vr[n] for n in named])
        return list(z)

    def start(values: dict[str, Any]) -> None:
        fmu.reset()
        fmu.enterInitializationMode(startTime=0.0)
        for name, value in values.items():
            loaded.put(fmu, name, value)
        fmu.exitInitializationMode()
        fmu.updateDiscreteStates()
        fmu.enterContinuousTimeMode()

    def event() -> bool:
        fmu.enterEventMode()
        changed = fmu.updateDiscreteStates()[3]
        fmu.enterContinuousTimeMode()
        return changed

    def on_stop_and_impacts() -> list[int]:
        return fmu.getInt32([loaded.vr["stop_impacts"], loaded.vr["on_stop"]])

    try:
        start({})
        assert indicators() == [1.0, 1.0]
        start({"end_stops": True, "theta": 0.1})
        assert indicators() == [0.1 - -0.98, 0.9 - 0.1]
        # arriving at the lower stop at -2 rad/s with e = 0.5: impact, then free at +1 rad/s
        start({"end_stops": True, "restitution": 0.5, "theta": -0.5})
        fmu.setContinuousStates((ctypes.c_double * 6)(0.0, 0.0, -0.98 - 1e-12, -2.0, 0.0, 0.0), 6)
        assert indicators()[0] < 0
        assert event()
        state = (ctypes.c_double * 6)()
        fmu.getContinuousStates(state, 6)
        assert (state[2], state[3]) == (-0.98, 1.0)
        assert on_stop_and_impacts() == [1, 0]
        # arriving slowly: it rests; the lower indicator is the acceleration into the stop
        fmu.setContinuousStates((ctypes.c_double * 6)(0.0, 0.3, -0.98, -1e-3, 0.0, 0.0), 6)
        assert event()
        assert on_stop_and_impacts() == [2, -1]
        lower, upper = indicators()
        ddtheta = rhs(0.0, [0.0, 0.3, -0.98, 0.0, 0.0, 0.0], 0.0, 0.0, Params())[3]
        assert lower == pytest.approx(-ddtheta, rel=1e-9) and lower > 0
        assert upper == 0.9 - -0.98
        assert not event()                  # nothing happens: no change reported
        fmu.terminate()
    finally:
        fmu.freeInstance()
        loaded.close()
