"""Shared by the estimation tests: synthetic experiments made by the reference model
(helirig.reference, not the FMU being fitted), written as data files with an estimation file
around them."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from helirig.reference.model import Params
from helirig.reference.synthetic import Clean, clean, measured, voltages
from orchestrate.estimate.data import write_table
from orchestrate.estimate.problem import Problem, build_problem
from orchestrate.estimate.spec import load_estimation
from tests.support import scenario_file

SIGMA = {"heli.theta": 8.0e-4, "heli.phi": 2.2e-3}
START = {"theta": -2.2293, "omega1": 200.0, "omega2": -205.3}


def x0(dtheta: float = 0.0, omega1: float = 200.0) -> np.ndarray:
    return np.array([0.0, 0.0, -2.2293, dtheta, omega1, -205.3])


@cache
def trajectory(truth: tuple[tuple[str, float], ...], u_seed: int, duration: float,
               dtheta: float = 0.0, constant_u1: float | None = None) -> Clean:
    """The reference trajectory (cached: the tests draw many noise seeds on one)."""
    u = voltages(u_seed, duration)
    if constant_u1 is not None:
        u = type(u)(u.times, np.full_like(u.u1, constant_u1), u.u2)
    return clean(Params().replace(**dict(truth)), x0(dtheta,
                 200.0 if constant_u1 is None else constant_u1 / dict(truth).get("k1", 1e-2)),
                 u, duration)


def experiment(name: str, data: str, outputs: tuple[str, ...] = ("theta", "phi"),
               free: tuple[str, ...] = ("dtheta",), start: dict[str, float] | None = None
               ) -> dict[str, Any]:
    return {"name": name, "data": data, "inputs": {"heli.u1": "u1", "heli.u2": "u2"},
            "outputs": {f"heli.{o}": o for o in outputs},
            "sigma": {f"heli.{o}": SIGMA[f"heli.{o}"] for o in outputs},
            "start": dict(START if start is None else start), "free_start": list(free)}


def write_case(tmp: Path, fmus: dict[str, Path], parameters: dict[str, dict[str, float]],
               experiments: list[tuple[dict[str, Any], Clean, int]],
               fixed: dict[str, float] | None = None, **extra: Any) -> Path:
    """Scenario (fixed: its parameter values), data files and estimation file in tmp;
    experiments: (entry, trajectory, noise seed)."""
    scenario_file("open_loop", fmus, tmp, **({"fmus/heli/parameters": fixed} if fixed else {}))
    for entry, c, seed in experiments:
        write_table(tmp / entry["data"], measured(c, seed))
    spec = {"description": "test", "scenario": "open_loop.yaml", "instance": "heli",
            "parameters": parameters, "experiments": [e for e, _, _ in experiments], **extra}
    file = tmp / "fit.yaml"
    file.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    return file


def problem_of(file: Path) -> Problem:
    spec, src = load_estimation(file)
    return build_problem(spec, src)
