"""The generated step loop (orchestrate/run/algorithms.py compile_loop) that every run, and so
every sweep run, goes through: the paths the other orchestrator tests do not reach: Jacobi
with an instance that gets no inputs, values gathered with ndarray.take instead of element
copies, rows recorded every n-th step when a run fails in between."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrate import Instances, build_system, scenario_from_dict, simulate
from orchestrate.run import algorithms


def _run(data: dict, name: str = "loop", loop: str = "c"):  # type: ignore[no-untyped-def]
    system = build_system(scenario_from_dict(data, name=name))
    with Instances(system) as live:
        return simulate(system, live, loop=loop)


def _heli_sensor(fmus: dict[str, Path], algorithm: str, connected: bool) -> dict:
    return {"fmus": {"heli": {"path": str(fmus["Helicopter"])},
                     "sensor": {"path": str(fmus["SensorNoise"]),
                                "parameters": {"seed": 3}}},
            "connections": ["heli.theta -> sensor.theta", "heli.phi -> sensor.phi"]
            if connected else [],
            "stimuli": {"heli.u1": {"type": "step", "time": 0.05, "after": 3.0},
                        "heli.u2": -1.0},
            "experiment": {"stop": 0.2, "step": 0.01}, "algorithm": algorithm}


def test_jacobi_with_an_instance_without_inputs(fmus: dict[str, Path]) -> None:
    run = _run(_heli_sensor(fmus, "jacobi", connected=False))
    assert run.ok, run.failure
    # the sensor measures its unconnected inputs (start value 0) plus noise
    assert np.all(np.abs(run.data["sensor.theta_meas"]) < 0.01)
    assert run.data["heli.u1"][-1] == 3.0
    # an instance with nothing to set and nothing to get still steps
    data = _heli_sensor(fmus, "jacobi", connected=False)
    data["output"] = {"record": ["heli.theta", "heli.u1"]}
    alone = _run(data)
    assert alone.ok and alone.data["heli.theta"].tolist() == run.data["heli.theta"].tolist()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_take_and_element_copies_give_the_same_run(fmus: dict[str, Path], algorithm: str,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    data = _heli_sensor(fmus, algorithm, connected=True)
    data["fmus"]["sensor"]["step_multiple"] = 2
    copies = _run(data, loop="python")
    monkeypatch.setattr(algorithms, "COPY_LIMIT", 0)
    takes = _run(data, loop="python")
    assert copies.ok and takes.ok
    assert copies.data.tobytes() == takes.data.tobytes()


def test_failure_between_output_points_keeps_the_rows_before(fmus: dict[str, Path]) -> None:
    """u1 = 1e40 V from 0.5 s: the FMU discards the step from 0.5 s. With an output every
    3 steps the rows are those of 0, 0.03, ..., 0.48 (the failed step 50 is no output
    point), each complete."""
    run = _run({"fmus": {"heli": {"path": str(fmus["Helicopter"])}},
                "stimuli": {"heli.u1": {"type": "step", "time": 0.5, "before": 2.0,
                                        "after": 1e40}},
                "experiment": {"stop": 1.0, "step": 0.01}, "output": {"interval": 0.03}})
    assert run.failure is not None and run.failure.time == 0.5 and run.steps == 50
    assert np.allclose(run.data["time"], 0.03 * np.arange(17), rtol=0, atol=1e-12)
    assert np.all(run.data["heli.u1"] == 2.0) and np.all(np.isfinite(run.data["heli.theta"]))
    # a failure at an output point completes that row with the inputs set so far
    at = _run({"fmus": {"heli": {"path": str(fmus["Helicopter"])}},
               "stimuli": {"heli.u1": {"type": "step", "time": 0.51, "before": 2.0,
                                       "after": 1e40}},
               "experiment": {"stop": 1.0, "step": 0.01}, "output": {"interval": 0.03}})
    assert at.failure is not None and at.steps == 51
    assert len(at.data) == 18 and at.data["heli.u1"][-1] == 1e40
