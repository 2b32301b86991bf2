"""Gauss-Seidel and Jacobi on systems where the difference is known exactly, step multiples,
stimuli timing, and repeated runs on live instances (fmi2Reset in between).

Probe.fmu (tests/data/orchestrate/probe) has y = gain*u + offset with direct feedthrough and
x = the u of the last step without feedthrough, so every delay can be predicted to the bit.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from orchestrate import Instances, build_system, scenario_from_dict, simulate
from orchestrate.run.runner import RunData
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def run(data: dict[str, Any]) -> RunData:
    system = build_system(scenario_from_dict(data, name="test"))
    with Instances(system) as live:
        result = simulate(system, live)
    assert result.failure is None, result.failure
    return result


def chain(heli: Path, probe: Path, algorithm: str) -> dict[str, Any]:
    return {
        "fmus": {"heli": {"path": str(heli)},
                 "p1": {"path": str(probe)},
                 "p2": {"path": str(probe), "parameters": {"gain": 2.0}}},
        "connections": ["heli.theta -> p1.u", "p1.y -> p2.u"],
        "stimuli": {"heli.u1": {"type": "step", "time": 0.05, "after": 3.0}},
        "experiment": {"stop": 0.3, "step": 0.01},
        "algorithm": algorithm,
    }


def test_feedthrough_chain_gauss_seidel_has_no_delay_jacobi_one_per_link(
        helicopter_fmu: Path, probe_fmu: Path) -> None:
    gs = run(chain(helicopter_fmu, probe_fmu, "gauss-seidel")).data
    ja = run(chain(helicopter_fmu, probe_fmu, "jacobi")).data
    theta = gs["heli.theta"]
    assert np.array_equal(ja["heli.theta"], theta)   # the helicopter sees the same inputs
    # Gauss-Seidel: heli, p1, p2 step in that order; each sees the others' values at t_k+1
    assert np.array_equal(gs["p1.y"], theta)
    assert np.array_equal(gs["p2.y"], 2.0 * theta)
    # Jacobi: every link through a feedthrough input delays by exactly one step
    assert np.array_equal(ja["p1.y"][1:], theta[:-1])
    assert np.array_equal(ja["p2.y"][2:], 2.0 * theta[:-2])
    assert np.array_equal(ja["p2.y"][1:], 2.0 * ja["p1.y"][:-1])


def test_inputs_recorded_as_applied_over_the_step(helicopter_fmu: Path, probe_fmu: Path
                                                  ) -> None:
    """An input in row k is the value held over [t_k, t_k+1): in Gauss-Seidel p1 steps after
    heli, so it gets heli.theta(t_k+1); in Jacobi heli.theta(t_k)."""
    gs = run(chain(helicopter_fmu, probe_fmu, "gauss-seidel")).data
    ja = run(chain(helicopter_fmu, probe_fmu, "jacobi")).data
    assert np.array_equal(gs["p1.u"][:-1], gs["heli.theta"][1:])
    assert np.array_equal(ja["p1.u"], ja["heli.theta"])
    # the last row (t = stop) shows what the next step would get: the values at stop
    assert gs["p1.u"][-1] == gs["heli.theta"][-1]


def driven(probe: Path, algorithm: str, order: list[str] | None = None) -> dict[str, Any]:
    """p1 (no feedthrough: x is u delayed by a step) drives p2."""
    data: dict[str, Any] = {
        "fmus": {"p2": {"path": str(probe)}, "p1": {"path": str(probe)}},
        "connections": ["p1.x -> p2.u"],
        "stimuli": {"p1.u": {"type": "sine", "amplitude": 1.0, "frequency": 3.0}},
        "experiment": {"stop": 0.5, "step": 0.01},
        "algorithm": algorithm,
    }
    if order is not None:
        data["order"] = order
    return data


def test_no_feedthrough_source_gauss_seidel_versus_jacobi(probe_fmu: Path) -> None:
    gs = run(driven(probe_fmu, "gauss-seidel")).data     # order from the graph: p1, p2
    ja = run(driven(probe_fmu, "jacobi")).data
    assert np.array_equal(gs["p1.x"], ja["p1.x"])
    assert np.array_equal(ja["p2.u"], ja["p1.x"])               # value at t_k
    assert np.array_equal(gs["p2.u"][:-1], gs["p1.x"][1:])      # value at t_k+1
    # an explicit order that steps the consumer first behaves like Jacobi on this link
    rev = run(driven(probe_fmu, "gauss-seidel", order=["p2", "p1"])).data
    assert np.array_equal(rev["p2.u"], ja["p2.u"])


def test_controller_driven_helicopter(fmus: dict[str, Path]) -> None:
    """Issue 4: under Jacobi heli.u1 over [t_k, t_k+1] is controller.u1(t_k); under
    Gauss-Seidel (controller first) it is controller.u1(t_k+1)."""
    helpers.needs(fmus, "Helicopter", "Controller")
    base: dict[str, Any] = {
        "fmus": {"heli": {"path": str(fmus["Helicopter"]),
                          "start": {"omega1": 279.26, "omega2": -286.57}},
                 "ctrl": {"path": str(fmus["Controller"]), "parameters": {"Ts": 0.01}}},
        "connections": ["ctrl.u1 -> heli.u1", "ctrl.u2 -> heli.u2"],
        "stimuli": {"ctrl.theta_ref": {"type": "step", "time": 0.1, "after": 0.2},
                    "ctrl.phi_ref": 0.0, "ctrl.theta_meas": 0.0, "ctrl.phi_meas": 0.0},
        "experiment": {"stop": 1.0, "step": 0.01},
    }
    gs = run({**base, "algorithm": "gauss-seidel"}).data
    ja = run({**base, "algorithm": "jacobi"}).data
    assert np.array_equal(ja["heli.u1"], ja["ctrl.u1"])
    assert np.array_equal(gs["heli.u1"][:-1], gs["ctrl.u1"][1:])
    assert not np.array_equal(gs["heli.u1"], ja["heli.u1"])


def test_sensor_chain_jacobi_delays_each_sensor_by_one_step(fmus: dict[str, Path]) -> None:
    """heli -> sensor1 -> sensor2 with sigma 0 and Ts = step: Gauss-Seidel passes theta
    through unchanged, Jacobi delays sensor2 by one step relative to sensor1 (and sensor1 by
    one step relative to heli)."""
    helpers.needs(fmus, "Helicopter", "SensorNoise")
    quiet = {"sigma_phi": 0.0, "sigma_theta": 0.0, "Ts": 0.01}
    base: dict[str, Any] = {
        "fmus": {"heli": {"path": str(fmus["Helicopter"])},
                 "s1": {"path": str(fmus["SensorNoise"]), "parameters": quiet},
                 "s2": {"path": str(fmus["SensorNoise"]), "parameters": quiet}},
        "connections": ["heli.theta -> s1.theta", "s1.theta_meas -> s2.theta"],
        "stimuli": {"heli.u1": {"type": "step", "time": 0.05, "after": 3.0}},
        "experiment": {"stop": 0.5, "step": 0.01},
    }
    gs = run({**base, "algorithm": "gauss-seidel"}).data
    ja = run({**base, "algorithm": "jacobi"}).data
    theta = gs["heli.theta"]
    assert np.array_equal(gs["s1.theta_meas"], theta)
    assert np.array_equal(gs["s2.theta_meas"], theta)
    assert np.array_equal(ja["s1.theta_meas"][1:], theta[:-1])
    assert np.array_equal(ja["s2.theta_meas"][1:], ja["s1.theta_meas"][:-1])


def test_step_multiple_decimates(probe_fmu: Path) -> None:
    """p steps with 3*h at k = 0, 3, 6, 9 (the last step shortened to end at the stop time),
    its input is set only then; its outputs are passed on when its step is over (rows 3, 6,
    9 and the stop) and hold in between, as libcosim's decimation does."""
    data = run({
        "fmus": {"p": {"path": str(probe_fmu), "step_multiple": 3},
                 "q": {"path": str(probe_fmu)}},
        "connections": ["p.x -> q.u"],
        "stimuli": {"p.u": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 1.0}},
        "experiment": {"stop": 0.1, "step": 0.01},
    }).data
    k = np.arange(11)
    assert np.array_equal(data["time"], k * 0.01)
    assert data["p.steps"].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 4]
    assert data["q.steps"].tolist() == k.tolist()
    assert np.allclose(data["p.t_last"], [0, 0, 0, 0, 0, 0, .03, .03, .03, .06, .09])
    assert np.allclose(data["p.h_last"][3:], [.03] * 7 + [0.01])
    held = 0.01 * (3 * (k // 3))           # the ramp's value at p's own step starts
    assert np.allclose(data["p.u"][:-1], held[:-1])
    assert data["p.u"][-1] == pytest.approx(0.1)   # last row: what p would get at stop
    assert np.array_equal(data["q.u"][:-1], data["p.x"][1:])  # x holds between p's steps


def test_integer_and_boolean_connections(probe_fmu: Path) -> None:
    data = run({
        "fmus": {"a": {"path": str(probe_fmu)}, "b": {"path": str(probe_fmu)}},
        "connections": ["a.ko -> b.ki", "a.bo -> b.bi"],
        "stimuli": {"a.ki": {"type": "step", "time": 0.02, "before": 1, "after": 5},
                    "a.bi": {"type": "square", "period": 0.04, "first": 0, "second": 1}},
        "experiment": {"stop": 0.08, "step": 0.01},
    }).data
    assert data.dtype["a.ko"] == np.int32 and data.dtype["b.bo"] == np.bool_
    assert data["a.ki"].tolist() == [1, 1, 5, 5, 5, 5, 5, 5, 5]
    assert data["a.bi"].tolist() == [False, False, True, True, False, False, True, True, False]
    assert data["b.ki"].tolist() == [2, 2, 10, 10, 10, 10, 10, 10, 10]  # GS: a's value at t_k+1
    assert data["b.bi"][:-1].tolist() == [not x for x in data["a.bi"][:-1].tolist()]
    assert np.array_equal(data["b.bo"][1:], data["a.bi"][:-1])
    assert data["b.ko"].tolist() == [4, 4, 4, 20, 20, 20, 20, 20, 20]


def test_step_stimulus_switches_exactly_at_fifteen(probe_fmu: Path) -> None:
    """15.0 is reached as 1500 * 0.01 = 15.000000000000002: the step counts it."""
    data = run({
        "fmus": {"p": {"path": str(probe_fmu)}},
        "stimuli": {"p.u": {"type": "step", "time": 15.0, "before": 0.0, "after": -0.5},
                    "p.w": {"type": "square", "period": 30.0, "first": 0.0, "second": -0.5}},
        "experiment": {"stop": 15.02, "step": 0.01},
        "output": {"record": ["p.u", "p.w", "p.x"]},
    }).data
    assert data["time"][1500] == 1500 * 0.01
    assert data["p.u"][1499] == 0.0 and data["p.u"][1500] == -0.5
    assert data["p.w"][1499] == 0.0 and data["p.w"][1500] == -0.5
    assert data["p.x"][1500] == 0.0 and data["p.x"][1501] == -0.5


def test_output_interval_records_every_nth_point_and_the_stop(probe_fmu: Path) -> None:
    data = run({
        "fmus": {"p": {"path": str(probe_fmu)}},
        "experiment": {"stop": 0.1, "step": 0.01},
        "output": {"interval": 0.03, "record": ["p.steps"]},
    }).data
    assert data["p.steps"].tolist() == [0, 3, 6, 9, 10]
    assert np.allclose(data["time"], [0.0, 0.03, 0.06, 0.09, 0.1])


def test_repeated_runs_reset_and_apply_overrides(helicopter_fmu: Path, probe_fmu: Path) -> None:
    system = build_system(scenario_from_dict(chain(helicopter_fmu, probe_fmu, "gauss-seidel")))
    with Instances(system) as live:
        first = simulate(system, live)
        second = simulate(system, live)
        changed = simulate(system, live, overrides={"p2.gain": 3.0, "heli.theta": 0.1})
    assert first.data.tobytes() == second.data.tobytes()
    assert changed.data["heli.theta"][0] == 0.1
    assert np.array_equal(changed.data["p2.y"], 3.0 * changed.data["heli.theta"])


def test_tolerance_reaches_the_fmu(helicopter_fmu: Path) -> None:
    def steps(tolerance: float) -> int:
        data = run({"fmus": {"heli": {"path": str(helicopter_fmu)}},
                    "stimuli": {"heli.u1": 3.0},
                    "experiment": {"stop": 1.0, "step": 0.1, "tolerance": tolerance},
                    "output": {"record": ["heli.solver_steps"]}}).data
        return int(data["heli.solver_steps"][-1])
    assert steps(1e-4) < steps(1e-10)
