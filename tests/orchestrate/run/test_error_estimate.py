"""`orchestrate run --error-estimate`: Richardson's estimate of the coupling error (p = 1,
docs/scenario.md) against the exact error of a loop with a known solution: the Discarder
integrates what Warner passes back, x' = x, x(0) = 1, so x(t) = e^t."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from orchestrate import scenario_from_dict
from orchestrate.run.error_estimate import half_step
from orchestrate.run.recorder import read_csv
from orchestrate.run.system import build_system
from tests.data.orchestrate import helpers


def _loop(fmus: dict[str, Path], algorithm: str) -> dict[str, Any]:
    return {"fmus": {"d": {"path": str(fmus["Discarder"]), "start": {"x": 1.0},
                           "parameters": {"h_max": 1.0}},
                     "w": {"path": str(fmus["Warner"]), "parameters": {"u_max": 10.0}}},
            "connections": ["d.x -> w.u", "w.y -> d.u"],
            "algorithm": algorithm,
            "experiment": {"stop": 1.0, "step": 0.01}}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_estimate_matches_the_exact_coupling_error(tmp_path: Path, test_fmus: dict[str, Path],
                                                   algorithm: str) -> None:
    path = helpers.write_scenario(tmp_path, _loop(test_fmus, algorithm), "loop")
    proc = helpers.cli("run", str(path), "--out", str(tmp_path / "out"), "--no-plot",
                       "--error-estimate", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "error estimate  E = 2 (y(h) - y(h/2)) at 101 rows" in proc.stdout
    data = read_csv(tmp_path / "out" / "loop.csv")
    exact_error = data["d.x"] - np.exp(data["time"])       # the true error of the result
    meta = json.loads((tmp_path / "out" / "loop.json").read_text())
    found = meta["error_estimate"]["signals"]["d.x"]
    worst = int(np.argmax(np.abs(exact_error)))
    assert found["time"] == pytest.approx(data["time"][worst]) == pytest.approx(1.0)
    # first order: the estimate is the error up to O(h) relative (here about 1 %)
    assert found["max_abs"] == pytest.approx(abs(exact_error[worst]), rel=0.03)
    assert meta["error_estimate"]["step"] == 0.01
    assert meta["error_estimate"]["fine_step"] == 0.005


def test_estimate_falls_with_the_step(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    found = []
    for step in (0.02, 0.01):
        scenario = _loop(test_fmus, "gauss-seidel")
        scenario["experiment"]["step"] = step
        scenario["output"] = {"interval": 0.02}
        path = helpers.write_scenario(tmp_path, scenario, f"loop{int(step * 100)}")
        out = tmp_path / f"out{int(step * 100)}"
        assert helpers.cli("run", str(path), "--out", str(out), "--no-plot",
                           "--error-estimate", cwd=tmp_path).returncode == 0
        meta = json.loads(next(out.glob("*.json")).read_text())
        found.append(meta["error_estimate"]["signals"]["d.x"]["max_abs"])
    assert found[0] / found[1] == pytest.approx(2.0, rel=0.03)        # p = 1


def test_half_step_halves_every_communication_interval(test_fmus: dict[str, Path]) -> None:
    scenario = _loop(test_fmus, "jacobi")
    scenario["fmus"]["w"]["step_multiple"] = 2
    scenario["output"] = {"interval": 0.04}
    system = build_system(scenario_from_dict(scenario))
    fine = half_step(system)
    assert (fine.step, fine.n_steps, fine.record_every) == (0.005, 200, 8)
    assert fine.instances["w"].step_multiple == 2          # w now steps 0.01 s
    assert fine.step * fine.record_every == system.step * system.record_every
    assert math.isclose(fine.time(fine.n_steps), system.time(system.n_steps))
