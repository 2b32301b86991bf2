"""orchestrate trim and linearize (orchestrate.control) against the model page's facts,
closed-form expressions from its equations, finite differences and python-control."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest
import yaml
from support import example_scenario

from orchestrate.control.evaluator import (
    ANALYTIC,
    CO_SIMULATION,
    FINITE_DIFFERENCES,
    MODEL_EXCHANGE,
)
from orchestrate.control.linearize import discretize_zoh, linearize, state_space
from orchestrate.control.target import target
from orchestrate.control.trim import trim
from orchestrate.errors import UserError
from orchestrate.run.recorder import read_csv
from orchestrate.run.system import build_system
from orchestrate.scenario.point import read_point, write_point
from orchestrate.scenario.schema import scenario_from_dict

# Table 1 of the model page (docs/model.md), and the closed forms of its equations
P = dict(l1=0.1995, l2=0.1743, m_l=0.280, h=0.0298, m_w=0.158, l_w=0.090, m1=0.3792,
         m2=0.1739, T1=1.1, T2=0.33, k1=1.00e-2, k2=1.39e-2, C1=2.50e-5, C2=1.58e-6,
         D1=2.90e-7, D2=1.76e-7, g=9.81)
HOVER_FIX = {"theta": 0.0, "phi": 0.0, "dphi": 0.0, "dtheta": 0.0}
HOVER_FREE = ["u1", "u2", "omega1", "omega2"]
HANG_FIX = {"phi": 0.0, "dphi": 0.0, "dtheta": 0.0, "omega1": 0.0, "omega2": 0.0,
            "u1": 0.0, "u2": 0.0}


def _derived(corrected: bool) -> tuple[float, float, float]:
    p = P
    m = p["m_l"] + p["m1"] + p["m2"] + p["m_w"]
    j_l = (p["m_l"] / 3 * (p["l1"] ** 3 + p["l2"] ** 3) / (p["l1"] + p["l2"])
           + p["m1"] * p["l1"] ** 2 + p["m2"] * p["l2"] ** 2 + p["m_w"] * p["l_w"] ** 2)
    bar = (0.5 if corrected else 1.0) * p["m_l"] * (p["l1"] - p["l2"])
    l_c = (bar + p["m1"] * p["l1"] - p["m2"] * p["l2"] - p["m_w"] * p["l_w"]) / m
    return m, j_l, l_c


def hover_speeds(corrected: bool) -> tuple[float, float]:
    """omega1, omega2 holding theta = 0 ((22) at theta0 = 0; R2's lever arm is l2 in both
    readings there)."""
    m, _, l_c = _derived(corrected)
    p = P
    ratio = p["D1"] / (p["l2"] * p["C2"])          # omega2|omega2| = -ratio omega1^2
    w1 = math.sqrt(m * p["g"] * l_c / (p["l1"] * p["C1"] - p["D2"] * ratio))
    return w1, -math.sqrt(ratio) * w1


def hanging_theta(corrected: bool) -> float:
    _, _, l_c = _derived(corrected)
    return math.atan(l_c / P["h"]) - math.pi      # tan(theta0) = l_c/h in [-pi, -pi/2)


def elevation_frequency(corrected: bool) -> float:
    m, j_l, l_c = _derived(corrected)
    return math.sqrt(m * P["g"] * math.hypot(P["h"], l_c) / (j_l + P["h"] ** 2 * m))


def hover_pole() -> float:
    m, j_l, _ = _derived(False)
    return math.sqrt(m * P["g"] * P["h"] / (j_l + P["h"] ** 2 * m))


# ---- scenarios ------------------------------------------------------------------------------

def _data(fmus: dict[str, Path], corrected: bool = False, **changes: Any) -> dict[str, Any]:
    data = example_scenario("open_loop", fmus, **changes)
    data["fmus"]["heli"].setdefault("parameters", {})["corrected"] = corrected
    return data


def _scenario_file(tmp: Path, data: dict[str, Any], name: str = "scenario.yaml") -> Path:
    path = tmp / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def _target(fmus: dict[str, Path], corrected: bool = False, **kw: Any) -> Any:
    return target(scenario_from_dict(_data(fmus, corrected)), "heli", **kw)


def _cli(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "orchestrate", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def _variant(fmu: Path, out: Path, *, me: bool = True, cs: bool = True,
             directional: bool = True) -> Path:
    """A copy of the FMU whose modelDescription.xml declares fewer capabilities (same
    binary): without <ModelExchange>, without <CoSimulation>, or without directional
    derivatives."""
    with zipfile.ZipFile(fmu) as src:
        entries = {i.filename: src.read(i.filename) for i in src.infolist()}
    xml = entries["modelDescription.xml"].decode("utf-8")
    if not me:
        xml = re.sub(r"\s*<ModelExchange .*?</ModelExchange>", "", xml, flags=re.DOTALL)
    if not cs:
        xml = re.sub(r"\s*<CoSimulation .*?</CoSimulation>", "", xml, flags=re.DOTALL)
    if not directional:
        xml = xml.replace('providesDirectionalDerivative="true"',
                          'providesDirectionalDerivative="false"')
    entries["modelDescription.xml"] = xml.encode("utf-8")
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, content in entries.items():
            dst.writestr(name, content)
    return out


# ---- trim -----------------------------------------------------------------------------------

@pytest.mark.parametrize("corrected, u1, u2", [(False, 2.7926, -3.9833),
                                               (True, 2.6604, -3.7948)])
def test_trim_hover_reproduces_the_model_page(fmus, corrected, u1, u2):
    result = trim(_target(fmus, corrected), HOVER_FIX, HOVER_FREE)
    point = result.point
    w1, w2 = hover_speeds(corrected)
    assert point.states["omega1"] == pytest.approx(w1, rel=1e-10)
    assert point.states["omega2"] == pytest.approx(w2, rel=1e-10)
    assert point.inputs["u1"] == pytest.approx(P["k1"] * w1, rel=1e-10)
    assert point.inputs["u2"] == pytest.approx(P["k2"] * w2, rel=1e-10)
    assert round(point.inputs["u1"], 4) == u1
    assert round(point.inputs["u2"], 4) == u2
    if not corrected:   # the printed speeds
        assert round(point.states["omega1"], 3) == 279.260
        assert round(point.states["omega2"], 3) == -286.570
    assert point.residual is not None and point.residual <= 1e-9
    assert all(point.states[k] == v for k, v in HOVER_FIX.items())
    assert point.extra["method"] == ANALYTIC


@pytest.mark.parametrize("corrected, theta0", [(False, -2.2293), (True, -2.2767)])
def test_trim_finds_the_hanging_equilibrium(fmus, corrected, theta0):
    result = trim(_target(fmus, corrected), HANG_FIX, ["theta"])
    theta = result.point.states["theta"]
    assert theta == pytest.approx(hanging_theta(corrected), abs=1e-12)
    assert round(theta, 4) == theta0


def test_trim_keeps_values_neither_fixed_nor_free(fmus):
    data = _data(fmus)
    data["fmus"]["heli"]["start"]["phi"] = 0.7
    point = trim(target(scenario_from_dict(data), "heli"), {"theta": 0.0, "dtheta": 0.0,
                                                           "dphi": 0.0}, HOVER_FREE).point
    assert point.states["phi"] == 0.7
    assert point.inputs["u1"] == pytest.approx(P["k1"] * hover_speeds(False)[0], rel=1e-10)


def test_trim_by_finite_differences_says_so_and_agrees(fmus, tmp_path):
    exact = trim(_target(fmus), HOVER_FIX, HOVER_FREE).point
    plain = _variant(fmus["Helicopter"], tmp_path / "plain" / "Helicopter.fmu",
                     directional=False)
    data = _data(fmus)
    data["fmus"]["heli"]["path"] = str(plain)
    result = trim(target(scenario_from_dict(data), "heli"), HOVER_FIX, HOVER_FREE)
    assert result.point.extra["method"] == FINITE_DIFFERENCES
    assert "finite differences (the FMU provides no directional derivatives)" \
        in result.summary()
    for name, value in exact.inputs.items():
        assert result.point.inputs[name] == pytest.approx(value, rel=1e-9)


def test_trim_cli_prints_units_and_writes_the_point(fmus, tmp_path):
    path = _scenario_file(tmp_path, _data(fmus))
    out = tmp_path / "hover.json"
    proc = _cli("trim", path, "--instance", "heli", *[f"--fix={k}={v}" for k, v in
                                                        HOVER_FIX.items()],
                *[f"--free={n}" for n in HOVER_FREE], "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"u1\s+=\s+2\.7926\d* V", proc.stdout)
    assert re.search(r"omega2\s+=\s+-286\.570\d* rad/s", proc.stdout)
    assert "residual: max |dx/dt| =" in proc.stdout
    assert "directional derivatives" in proc.stdout
    data = json.loads(out.read_text(encoding="utf-8"))
    assert set(data) >= {"instance", "states", "inputs", "outputs", "residual"}
    assert data["instance"] == "heli"
    assert list(data["states"]) == ["phi", "dphi", "theta", "dtheta", "omega1", "omega2"]
    assert list(data["inputs"]) == ["u1", "u2"]
    assert data["outputs"]["F1"] == pytest.approx(
        P["C1"] * data["states"]["omega1"] ** 2, rel=1e-12)
    assert 0 <= data["residual"] <= 1e-9
    back = read_point(out)
    assert back.states == data["states"] and back.inputs == data["inputs"]


@pytest.mark.parametrize("args, message", [
    # R1's reaction torque turns the axle and nothing free can cancel it
    (["--fix=theta=0", "--fix=dphi=0", "--fix=dtheta=0", "--fix=omega2=0", "--fix=u2=0",
      "--free=u1", "--free=omega1"], "no solution: the best"),
    # phi is cyclic: it has no effect on any derivative
    (["--fix=theta=0", "--free=u1", "--free=u2", "--free=omega1", "--free=omega2",
      "--free=phi"], "singular Jacobian at the starting point"),
    # rotors held at rest: no thrust holds the arm level
    (["--fix=theta=0", "--fix=omega1=0", "--fix=omega2=0", "--free=u1", "--free=u2"],
     "no solution: the best the free unknowns u1, u2 reach"),
    (["--fix=theta=0", "--free=u1", "--free=u2", "--free=omega1", "--free=omega2",
      "--bound=u1=0:2.5"], "bound violated: the solution needs u1 = 2.7926 V, above its "
                           "maximum 2.5 V"),
    (["--fix=theta=0", "--free=u1", "--free=omegaa2"], "did you mean 'omega2'"),
    (["--fix=l_w=0.1", "--free=u1"], "l_w is a parameter"),
    (["--fix=theta=0", "--free=F1"], "F1 is an output, neither a continuous state nor an "
                                     "input"),
    (["--fix=theta=0", "--free=theta"], "theta is both fixed and free"),
    (["--fix=theta=zero", "--free=u1"], "is not a number"),
    (["--instance=hell", "--free=u1"], "did you mean 'heli'"),
])
def test_trim_cli_unreachable_points_exit_2(fmus, tmp_path, args, message):
    path = _scenario_file(tmp_path, _data(fmus))
    proc = _cli("trim", path, *args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def _from_fmu_start_values(fmus: dict[str, Path], corrected: bool,
                           finite_differences: bool = False) -> Any:
    """The helicopter alone with nothing but its FMU's start values: arm level, rotors at
    rest, u1 = u2 = 0 (no start:, no stimuli)."""
    data = {"fmus": {"heli": {"path": str(fmus["Helicopter"]),
                              "parameters": {"corrected": corrected}}},
            "experiment": {"start": 0.0, "stop": 1.0, "step": 0.01}}
    return target(scenario_from_dict(data), "heli", finite_differences=finite_differences)


@pytest.mark.parametrize("corrected", [False, True])
@pytest.mark.parametrize("finite_differences", [False, True])
def test_trim_from_rotors_at_rest_steps_off_and_finds_hover(fmus, corrected,
                                                            finite_differences):
    """Thrust C w|w| has no slope at w = 0, so at the FMU's start values (rotors at rest) the
    speeds act on dx/dt only as the voltages do: the Jacobian is singular there. The trim
    steps off that point and finds the hover of (22) at theta = 0."""
    tgt = _from_fmu_start_values(fmus, corrected, finite_differences)
    assert not np.any(tgt.x0) and not np.any(tgt.u0)           # truly from rest
    result = trim(tgt, HOVER_FIX, HOVER_FREE)
    w1, w2 = hover_speeds(corrected)
    assert result.step_offs >= 1
    assert result.point.states["omega1"] == pytest.approx(w1, rel=1e-9)
    assert result.point.states["omega2"] == pytest.approx(w2, rel=1e-9)
    assert result.point.inputs["u1"] == pytest.approx(P["k1"] * w1, rel=1e-9)
    assert result.point.inputs["u2"] == pytest.approx(P["k2"] * w2, rel=1e-9)
    assert result.point.residual <= 1e-9
    assert result.point.extra["step_offs"] == result.step_offs
    assert "after stepping off a singular Jacobian" in result.summary()


def test_trim_from_rotors_at_rest_under_the_scenario_voltages(fmus):
    """The open-loop scenario's voltages with its rotors at rest: the same hover."""
    data = _data(fmus)
    data["fmus"]["heli"]["start"].update(omega1=0.0, omega2=0.0)
    point = trim(target(scenario_from_dict(data), "heli"), HOVER_FIX, HOVER_FREE).point
    w1, w2 = hover_speeds(False)
    assert point.states["omega1"] == pytest.approx(w1, rel=1e-9)
    assert point.states["omega2"] == pytest.approx(w2, rel=1e-9)


def test_trim_an_unknown_without_effect_stays_a_singular_jacobian(fmus):
    """Stepping off does not hide a truly singular Jacobian: phi is cyclic, so moving it
    changes nothing, and the error names it at the starting point."""
    with pytest.raises(UserError) as err:
        trim(_from_fmu_start_values(fmus, False), {"theta": 0.0},
             [*HOVER_FREE, "phi"])
    assert "singular Jacobian at the starting point (u1 = 0, u2 = 0, omega1 = 0, omega2 = 0, " \
        "phi = 0): phi has no independent effect on dx/dt there" in err.value.message
    assert (err.value.fix or "").startswith("fix phi instead")


# ---- linearize ------------------------------------------------------------------------------

def _poles(lin: Any) -> np.ndarray:
    return np.linalg.eigvals(lin.A)


@pytest.mark.parametrize("corrected, printed", [(False, 4.2807), (True, 4.1574)])
def test_linearize_at_the_hanging_equilibrium(fmus, tmp_path, corrected, printed):
    tgt = _target(fmus, corrected)
    point = trim(tgt, HANG_FIX, ["theta"]).point
    write_point(point, tmp_path / "hang.json")
    lin = linearize(scenario_from_dict(_data(fmus, corrected)), "heli", tmp_path / "hang.json")
    found = {m.dominant: m for m in lin.modes()}
    elevation = found["theta"]
    assert elevation.pair and elevation.eigenvalue.real == pytest.approx(0.0, abs=1e-12)
    assert elevation.eigenvalue.imag == pytest.approx(elevation_frequency(corrected), rel=1e-9)
    assert round(elevation.eigenvalue.imag, 4) == printed
    azimuth = found["phi"]
    assert azimuth.multiplicity == 2 and azimuth.eigenvalue == 0
    assert azimuth.describe() == "double integrator"
    # a Jordan block, not two integrators: phi' = dphi, dphi' = 0
    assert lin.A[0, 1] == 1.0 and not np.any(lin.A[1]) and not np.any(lin.A[:, 0])
    assert found["omega1"].eigenvalue.real == pytest.approx(-1 / P["T1"], rel=1e-12)
    assert found["omega2"].eigenvalue.real == pytest.approx(-1 / P["T2"], rel=1e-12)
    assert round(-1 / P["T1"], 4) == -0.9091 and round(-1 / P["T2"], 4) == -3.0303
    assert lin.B[4, 0] == pytest.approx(1 / (P["k1"] * P["T1"]), rel=1e-12)
    assert lin.B[5, 1] == pytest.approx(1 / (P["k2"] * P["T2"]), rel=1e-12)


@pytest.mark.parametrize("corrected", [False, True])
def test_linearize_at_hover_elevation_is_unstable(fmus, tmp_path, corrected):
    write_point(trim(_target(fmus, corrected), HOVER_FIX, HOVER_FREE).point,
                tmp_path / "hover.json")
    lin = linearize(scenario_from_dict(_data(fmus, corrected)), "heli", tmp_path / "hover.json")
    poles = np.sort_complex(_poles(lin))
    expected = np.sort_complex(np.array([-hover_pole(), -1 / P["T2"], -1 / P["T1"], 0.0, 0.0,
                                         hover_pole()], dtype=complex))
    np.testing.assert_allclose(poles, expected, rtol=1e-9, atol=1e-7)  # 0, 0: a Jordan block
    assert round(hover_pole(), 4) == 3.3485
    unstable = [m for m in lin.modes() if m.describe() == "unstable"]
    assert [m.dominant for m in unstable] == ["theta"]


def test_linearize_cli_json_npz_and_modes(fmus, tmp_path):
    path = _scenario_file(tmp_path, _data(fmus))
    write_point(trim(_target(fmus), HOVER_FIX, HOVER_FREE).point, tmp_path / "hover.json")
    proc = _cli("linearize", path, "--instance", "heli", "--at", tmp_path / "hover.json",
                "--out", tmp_path / "lin.json")
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"3\.34853\s+3\.34853\s+-1\s+theta .*unstable", proc.stdout)
    assert re.search(r"0 \(x2\)\s+0\s+-\s+phi .*double integrator", proc.stdout)
    data = json.loads((tmp_path / "lin.json").read_text(encoding="utf-8"))
    assert set(data) >= {"states", "inputs", "outputs", "A", "B", "C", "D",
                         "operating_point", "method"}
    assert data["method"] == "directional derivatives"
    assert data["dt"] == 0.0
    nx, nu, ny = len(data["states"]), len(data["inputs"]), len(data["outputs"])
    assert (nx, nu) == (6, 2) and ny == 14
    assert np.shape(data["A"]) == (nx, nx) and np.shape(data["B"]) == (nx, nu)
    assert np.shape(data["C"]) == (ny, nx) and np.shape(data["D"]) == (ny, nu)
    assert data["operating_point"]["states"]["omega1"] == pytest.approx(
        hover_speeds(False)[0], rel=1e-10)
    npz = np.load(tmp_path / "lin.npz")
    for key in "ABCD":
        assert np.array_equal(npz[key], np.array(data[key]))
    assert list(npz["states"]) == data["states"]
    # outputs that are states: C picks them out, D is zero (no feedthrough)
    for i, name in enumerate(data["outputs"][:6]):
        assert data["C"][i] == [1.0 if j == i else 0.0 for j in range(nx)], name
    assert not np.any(data["D"])


def test_linearize_defaults_to_the_scenario_start(fmus, tmp_path):
    """No --at: the scenario's start values and the stimuli at the start time (u1 = 2,
    u2 = -2.854 from open_loop.yaml); not an equilibrium, which the output says."""
    lin = linearize(scenario_from_dict(_data(fmus)), "heli")
    assert lin.point.inputs == {"u1": 2.0, "u2": -2.854}
    assert lin.point.states["theta"] == -2.2293 and lin.point.states["omega1"] == 200.0
    assert lin.point.residual is not None and lin.point.residual > 1
    assert "not an equilibrium" in lin.summary()
    # dF1/domega1 = 2 C1 |omega1|: the output row of F1
    assert lin.C[lin.outputs.index("F1"), 4] == pytest.approx(2 * P["C1"] * 200.0, rel=1e-12)


def test_discrete_is_the_zero_order_hold_of_the_continuous_model(fmus, tmp_path):
    write_point(trim(_target(fmus), HOVER_FIX, HOVER_FREE).point, tmp_path / "hover.json")
    scenario = scenario_from_dict(_data(fmus))
    cont = linearize(scenario, "heli", tmp_path / "hover.json")
    disc = linearize(scenario, "heli", tmp_path / "hover.json", discrete=True)
    dt = scenario.experiment.step
    assert disc.dt == dt
    reference = control.c2d(control.ss(cont.A, cont.B, cont.C, cont.D), dt, method="zoh")
    np.testing.assert_allclose(disc.A, reference.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(disc.B, reference.B, rtol=1e-12, atol=1e-14)
    assert np.array_equal(disc.C, cont.C) and np.array_equal(disc.D, cont.D)
    pole = next(m for m in disc.modes() if m.describe() == "unstable")
    assert pole.eigenvalue.real == pytest.approx(math.exp(hover_pole() * dt), rel=1e-12)
    assert pole.natural_frequency == pytest.approx(hover_pole(), rel=1e-9)
    ad, bd = discretize_zoh(np.array([[0.0]]), np.array([[1.0]]), 0.5)  # integrator
    assert ad[0, 0] == 1.0 and bd[0, 0] == 0.5


def test_state_space_api_returns_named_python_control_model(fmus, tmp_path):
    write_point(trim(_target(fmus), HOVER_FIX, HOVER_FREE).point, tmp_path / "hover.json")
    sys_ = state_space(scenario_from_dict(_data(fmus)), "heli", tmp_path / "hover.json")
    assert isinstance(sys_, control.StateSpace)
    assert sys_.state_labels == ["phi", "dphi", "theta", "dtheta", "omega1", "omega2"]
    assert sys_.input_labels == ["u1", "u2"] and sys_.output_labels[2] == "theta"
    assert max(control.poles(sys_).real) == pytest.approx(hover_pole(), rel=1e-9)
    disc = state_space(scenario_from_dict(_data(fmus)), "heli", tmp_path / "hover.json",
                       discrete=True)
    assert disc.dt == 0.01


def _random_points(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for _ in range(n):
        x = np.array([rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(-0.98, 0.9),
                      rng.uniform(-2, 2), rng.uniform(-400, 400), rng.uniform(-400, 400)])
        out.append((x, rng.uniform(-10, 10, size=2)))
    return out


@pytest.mark.parametrize("corrected", [False, True])
def test_fmu_jacobian_agrees_with_finite_differences(fmus, corrected):
    """fmi2GetDirectionalDerivative against central differences of the FMU's own
    derivatives and outputs (this test's own, step 1e-5 relative), at random points."""
    tgt = _target(fmus, corrected)
    rng = np.random.default_rng(11 + corrected)
    with tgt.evaluator() as ev:
        for x, u in _random_points(rng, 40):
            analytic = np.vstack([np.hstack(ev.jacobian(x, u)[:2]),
                                  np.hstack(ev.jacobian(x, u)[2:])])
            z = np.concatenate([x, u])
            numeric = np.empty_like(analytic)
            for j in range(len(z)):
                h = 1e-5 * max(1.0, abs(z[j]))
                up, down = z.copy(), z.copy()
                up[j] += h
                down[j] -= h
                f_up = np.concatenate(ev.evaluate(up[:6], up[6:]))
                f_down = np.concatenate(ev.evaluate(down[:6], down[6:]))
                numeric[:, j] = (f_up - f_down) / (2 * h)
            scale = np.maximum(np.abs(analytic), np.abs(analytic).max(axis=1, keepdims=True))
            err = np.abs(analytic - numeric) / np.maximum(scale, 1e-300)
            assert err.max() <= 1e-6, (x, u, err.max())


def test_model_exchange_co_simulation_and_differences_give_one_model(fmus, tmp_path):
    """The same linearisation through Model Exchange, through Co-Simulation with directional
    derivatives (an FMU copy without <ModelExchange>), through an FMU with Model Exchange
    only (which orchestrate run refuses), and by finite differences."""
    write_point(trim(_target(fmus), HOVER_FIX, HOVER_FREE).point, tmp_path / "hover.json")
    me = linearize(scenario_from_dict(_data(fmus)), "heli", tmp_path / "hover.json")
    data = _data(fmus)
    data["fmus"]["heli"]["path"] = str(_variant(fmus["Helicopter"], tmp_path / "cs" /
                                                "Helicopter.fmu", me=False))
    tgt = target(scenario_from_dict(data), "heli")
    assert (tgt.iface.kind, tgt.iface.method) == (CO_SIMULATION, ANALYTIC)
    cs = linearize(scenario_from_dict(data), "heli", tmp_path / "hover.json")
    data["fmus"]["heli"]["path"] = str(_variant(fmus["Helicopter"], tmp_path / "me" /
                                                "Helicopter.fmu", cs=False))
    assert target(scenario_from_dict(data), "heli").iface.kind == MODEL_EXCHANGE
    me_only = linearize(scenario_from_dict(data), "heli", tmp_path / "hover.json")
    fd = linearize(scenario_from_dict(_data(fmus)), "heli", tmp_path / "hover.json",
                   finite_differences=True)
    assert fd.method == FINITE_DIFFERENCES and me.method == ANALYTIC
    assert _target(fmus).iface.kind == MODEL_EXCHANGE
    for key in "ABCD":
        assert np.array_equal(getattr(cs, key), getattr(me, key)), key
        assert np.array_equal(getattr(me_only, key), getattr(me, key)), key
        np.testing.assert_allclose(getattr(fd, key), getattr(me, key), rtol=1e-6,
                                   atol=1e-9 * max(1.0, np.abs(getattr(me, key)).max()))


@pytest.mark.parametrize("variant, args, message", [
    ({"me": False, "directional": False}, [],
     "has no Model Exchange interface and its Co-Simulation interface provides no "
     "directional derivatives"),
    (None, ["--instance", "ctrl"], "Controller.fmu has no continuous states"),
    (None, ["--at", "missing.json"], "operating-point file not found"),
    (None, ["--at", "bad.json"], "not valid JSON"),
    (None, ["--at", "wrong.json"], "'thetaa' is not a state of heli"),
    (None, [], "the scenario has 3 instances; say which one"),
])
def test_linearize_cli_errors_exit_2(fmus, tmp_path, variant, args, message):
    data = example_scenario("closed_loop", fmus)
    if variant is not None:
        data["fmus"]["heli"]["path"] = str(_variant(fmus["Helicopter"], tmp_path / "v" /
                                                    "Helicopter.fmu", **variant))
        args = ["--instance", "heli"]
    if "--at" in args:
        args = ["--instance", "heli", *args]
    (tmp_path / "bad.json").write_text("{\"states\": {", encoding="utf-8")
    (tmp_path / "wrong.json").write_text(json.dumps({"states": {"thetaa": 0.0}}),
                                         encoding="utf-8")
    path = _scenario_file(tmp_path, data)
    proc = _cli("linearize", path, *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_model_exchange_only_fmu_is_refused_by_run_only(fmus, tmp_path):
    data = _data(fmus)
    data["fmus"]["heli"]["path"] = str(_variant(fmus["Helicopter"], tmp_path / "v" /
                                                "Helicopter.fmu", cs=False))
    with pytest.raises(UserError, match="declares Model Exchange only"):
        build_system(scenario_from_dict(data))
    assert target(scenario_from_dict(data), "heli").iface.kind == MODEL_EXCHANGE


@pytest.mark.parametrize("command", ["trim", "linearize"])
def test_values_the_fmu_rejects_are_reported_at_the_instance(fmus, tmp_path, command):
    data = _data(fmus)
    data["fmus"]["heli"]["parameters"]["l1"] = 0.0   # in the declared range; the FMU wants > 0
    extra = ["--free=theta"] if command == "trim" else []
    proc = _cli(command, _scenario_file(tmp_path, data), *extra)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert re.search(r"scenario\.yaml:\d+:\d+: heli: the FMU rejects the scenario's values: "
                     r"setting l1 = 0\.0 failed; the FMU said: .*l1", proc.stderr)
    assert "fix: correct the value under fmus.heli.parameters or start" in proc.stderr


def test_co_simulation_only_without_directional_derivatives_is_refused(fmus, tmp_path):
    data = _data(fmus)
    data["fmus"]["heli"]["path"] = str(_variant(fmus["Helicopter"], tmp_path / "v" /
                                                "Helicopter.fmu", me=False,
                                                directional=False))
    with pytest.raises(UserError) as err:
        target(scenario_from_dict(data), "heli")
    assert "export the FMU with Model Exchange" in (err.value.fix or "")


# ---- a scenario starting from a point --------------------------------------------------------

def test_scenario_start_from_holds_the_hover(fmus, tmp_path):
    """start_from: the point's states are the initial state and its inputs constant stimuli;
    the arm stays level (the hover is unstable, ±3.35 1/s, so over 3 s a deviation grows
    2e4-fold: the point must be an equilibrium to rounding)."""
    write_point(trim(_target(fmus), HOVER_FIX, HOVER_FREE).point, tmp_path / "hover.json")
    data = _data(fmus)
    del data["stimuli"]
    data["fmus"]["heli"].pop("start")
    data["fmus"]["heli"]["start_from"] = "hover.json"
    data["experiment"]["stop"] = 3.0
    path = _scenario_file(tmp_path, data)
    proc = _cli("run", path, "--out", tmp_path / "out", "--no-plot")
    assert proc.returncode == 0, proc.stderr
    run = read_csv(tmp_path / "out" / "scenario.csv")
    w1, w2 = hover_speeds(False)
    np.testing.assert_allclose(run["heli.u1"], P["k1"] * w1, rtol=1e-12)
    assert np.max(np.abs(run["heli.theta"])) < 1e-7
    assert np.max(np.abs(run["heli.omega1"] - w1)) < 1e-7 * w1
    assert np.max(np.abs(run["heli.omega2"] - w2)) < 1e-7 * abs(w2)


def test_start_from_yields_to_start_and_stimuli(fmus, tmp_path):
    write_point(trim(_target(fmus), HOVER_FIX, HOVER_FREE).point, tmp_path / "hover.json")
    data = _data(fmus)
    data["fmus"]["heli"]["start"] = {"theta": 0.1}
    data["fmus"]["heli"]["start_from"] = "hover.json"
    data["stimuli"] = {"heli.u2": -3.0}
    system = build_system(scenario_from_dict(data, base_dir=tmp_path))
    values = {v.name: x for v, x in system.instances["heli"].values}
    assert values["theta"] == 0.1 and values["omega1"] == pytest.approx(hover_speeds(False)[0])
    stimuli = {s.target.variable: s.spec for s in system.stimuli}
    assert stimuli["u2"].value == -3.0
    assert stimuli["u1"].value == pytest.approx(P["k1"] * hover_speeds(False)[0], rel=1e-12)


@pytest.mark.parametrize("content, message", [
    (None, "start_from: operating-point file"),
    ({"states": {"thetaa": 0.0}}, "names state 'thetaa', which heli (Helicopter.fmu) does not"),
    ({"states": {"F1": 0.0}}, "sets F1, which is no Real input or state"),
    ({"states": {"theta": "zero"}}, "states.theta = 'zero' is not a finite number"),
])
def test_start_from_mistakes_exit_2(fmus, tmp_path, content, message):
    if content is not None:
        (tmp_path / "p.json").write_text(json.dumps(content), encoding="utf-8")
    data = _data(fmus)
    data["fmus"]["heli"]["start_from"] = "p.json"
    proc = _cli("run", _scenario_file(tmp_path, data), "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr
    if content is None or "thetaa" in str(content):
        assert re.search(r"scenario\.yaml:\d+:\d+: start_from", proc.stderr)


# ---- docs/control_design.md, run as written ----------------------------------------------------

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_BLOCK = re.compile(r"<!-- (tested|output|tested-file): (\S+) -->\s*```(\w*)\n(.*?)```",
                    re.DOTALL)


def _same_output(expected: str, actual: str) -> list[str]:
    """Lines that differ: the text between numbers exactly, the numbers to 1e-6 relative
    (1e-9 absolute: residuals at rounding level)."""
    bad = []
    exp_lines, act_lines = expected.strip().splitlines(), actual.strip().splitlines()
    if len(exp_lines) != len(act_lines):
        return [f"{len(act_lines)} lines printed, {len(exp_lines)} documented:\n{actual}"]
    for want, got in zip(exp_lines, act_lines, strict=True):
        same_text = _NUMBER.sub("#", want) == _NUMBER.sub("#", got)
        numbers = zip(map(float, _NUMBER.findall(want)), map(float, _NUMBER.findall(got)),
                      strict=False)
        if not same_text or not all(abs(a - b) <= 1e-6 * max(abs(a), abs(b)) + 1e-9
                                    for a, b in numbers):
            bad.append(f"documented: {want}\n   printed: {got}")
    return bad


def test_control_design_doc_runs_as_written(fmus, tmp_path):
    """Every command and code block of docs/control_design.md, in order, in a folder laid
    out like the repository (build/ with the FMUs, scenarios/); each output block equals
    what its block prints."""
    root = Path(__file__).resolve().parents[3]
    text = (root / "docs" / "control_design.md").read_text(encoding="utf-8")
    (tmp_path / "build").mkdir()
    for fmu in fmus.values():
        (tmp_path / "build" / fmu.name).write_bytes(fmu.read_bytes())
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "open_loop.yaml").write_bytes(
        (root / "scenarios" / "open_loop.yaml").read_bytes())
    (tmp_path / "orchestrate").symlink_to(root / "orchestrate")
    (tmp_path / "bin").mkdir()
    python = tmp_path / "bin" / "python"   # `python` in the commands: this interpreter
    python.write_text(f"#!/bin/sh\nexec {sys.executable} \"$@\"\n", encoding="utf-8")
    python.chmod(0o755)
    env = {**os.environ, "PATH": f"{tmp_path / 'bin'}:/usr/bin:/bin"}
    printed: dict[str, str] = {}
    blocks = _BLOCK.findall(text)
    assert {"trim-hover", "linearize-hover", "linearize-hanging", "readings", "lqr",
            "run-hover"} <= {name for kind, name, _, _ in blocks if kind == "tested"}
    for kind, name, language, body in blocks:
        if kind == "tested-file":
            (tmp_path / name).write_text(body, encoding="utf-8")
        elif kind == "tested":
            if language == "python":
                (tmp_path / f"{name}.py").write_text(body, encoding="utf-8")
                command = [sys.executable, f"{name}.py"]
            else:
                assert language == "sh", name
                command = ["/bin/sh", "-e", "-c", body]
            proc = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True,
                                  text=True, timeout=300)
            assert proc.returncode == 0, f"{name}: {proc.stderr}"
            printed[name] = proc.stdout
        else:
            assert name in printed, f"output block {name} before its command"
            bad = _same_output(body, printed[name])
            assert not bad, f"docs/control_design.md, {name}:\n" + "\n".join(bad)
    run = read_csv(tmp_path / "results" / "hover" / "hover.csv")
    assert np.max(np.abs(run["heli.theta"])) < 1e-7
