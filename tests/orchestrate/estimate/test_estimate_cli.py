"""``orchestrate estimate``: the worked example of docs/estimation.md run as written (its data
made by the reference model, not the FMU), and the input mistakes that exit 2 naming the
place."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrate.cli import main

ROOT = Path(__file__).resolve().parents[3]


def _example_tree(tmp: Path, fmus: dict[str, Path]) -> Path:
    """A copy of the repository's parts the example uses, with the freshly built FMU."""
    (tmp / "build").mkdir()
    shutil.copy(fmus["Helicopter"], tmp / "build" / "Helicopter.fmu")
    (tmp / "scenarios").mkdir()
    shutil.copy(ROOT / "scenarios" / "open_loop.yaml", tmp / "scenarios")
    shutil.copytree(ROOT / "scenarios" / "estimation", tmp / "scenarios" / "estimation")
    return tmp


def _env() -> dict[str, str]:
    """This checkout's packages first (the subprocess runs in a copy elsewhere)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def _truth() -> object:
    spec = importlib.util.spec_from_file_location(
        "make_data", ROOT / "scenarios" / "estimation" / "make_data.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_worked_example_runs_as_written(fmus: dict[str, Path], tmp_path: Path) -> None:
    text = (ROOT / "docs" / "estimation.md").read_text(encoding="utf-8")
    found = re.search(r"<!-- tested: estimate-example -->\s*```sh\n(.*?)\n```", text, re.DOTALL)
    assert found, "docs/estimation.md has no block marked 'tested: estimate-example'"
    command = found.group(1).split()
    assert command[:2] == ["python", "orchestrate"]
    tree = _example_tree(tmp_path, fmus)
    proc = subprocess.run([sys.executable, "-m", "orchestrate", *command[2:]], cwd=tree,
                          capture_output=True, text=True, timeout=300, env=_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = tree / "results" / "swing"
    result = json.loads((out / "estimate.json").read_text())
    assert result["status"] == "converged" and result["jacobian"] == "sensitivities"
    make_data = _truth()
    truth = make_data.TRUTH
    for name, entry in result["parameters"].items():
        lo, hi = entry["ci95"]
        assert lo < getattr(truth, name) < hi, name
    for experiment, (_, _, dtheta) in make_data.EXPERIMENTS.items():
        if experiment in result["initial_states"]:
            lo, hi = result["initial_states"][experiment]["dtheta"]["ci95"]
            assert lo < dtheta < hi, experiment
    assert set(result["validation"]) == {"check"}
    for table in (result["residuals"], result["validation"]):
        for signals in table.values():
            for v in signals.values():
                assert 0.9 < v["rms_over_sigma"] < 1.1
    fitted = (out / "parameters.yaml").read_text()
    assert re.search(r"^  C1: 2\.7\d+e-05$", fitted, re.MULTILINE), fitted
    for png in ("fit_swing.png", "fit_check.png", "correlation.png"):
        assert (out / png).stat().st_size > 1000
    # the fitted values are what a scenario with parameters_from runs with
    scenario = tree / "scenarios" / "fitted.yaml"
    scenario.write_text((tree / "scenarios" / "open_loop.yaml").read_text().replace(
        "    path: ../build/Helicopter.fmu",
        "    path: ../build/Helicopter.fmu\n    parameters_from: ../results/swing/"
        "parameters.yaml"))
    from orchestrate.control.target import target
    values = {v.name: x for v, x in target(scenario, "heli").values}
    assert values["C1"] == result["parameters"]["C1"]["value"]


@pytest.mark.slow
def test_the_example_data_are_what_make_data_makes(fmus: dict[str, Path],
                                                  tmp_path: Path) -> None:
    tree = _example_tree(tmp_path, fmus)
    proc = subprocess.run([sys.executable, "scenarios/estimation/make_data.py"], cwd=tree,
                          capture_output=True, text=True, timeout=300, env=_env())
    assert proc.returncode == 0, proc.stderr
    for name in ("swing", "steps", "check"):
        made = (tree / "scenarios" / "estimation" / "data" / f"{name}.csv").read_bytes()
        assert made == (ROOT / "scenarios" / "estimation" / "data" / f"{name}.csv").read_bytes()


def _swap_times(text: str) -> str:
    lines = text.splitlines(keepends=True)
    lines[40], lines[41] = lines[41], lines[40]
    return "".join(lines)


def _nan_at(text: str) -> str:
    lines = text.splitlines(keepends=True)
    cells = lines[20].split(",")
    cells[3] = "nan"
    lines[20] = ",".join(cells)
    return "".join(lines)


MISTAKES = [  # (what to change, in which file, message pattern, place)
    (lambda t: t.replace("validation: [check]", "validation: [check]\nmethdo: {}"),
     "swing.yaml", r"unknown key 'methdo'.*did you mean 'method'", r"swing\.yaml:\d+:1"),
    (lambda t: t.replace("outputs: {heli.theta: theta, heli.phi: phi}   # data",
                         "outputs: {heli.theta: thetta, heli.phi: phi}   # data"),
     "swing.yaml", r"column 'thetta' is not in swing\.csv.*theta", r"swing\.yaml:\d+:\d+"),
    (_swap_times, "data/swing.csv", r"time .* does not increase", r"swing\.csv:42:1"),
    (_nan_at, "data/swing.csv", r"theta = 'nan' is not a finite number", r"swing\.csv:21:\d+"),
    (lambda t: t.replace("sigma: {heli.theta: 8.0e-4, heli.phi: 2.2e-3} # the",
                         "sigma: {heli.theta: 0.0, heli.phi: 2.2e-3} # the"),
     "swing.yaml", r"sigma of heli\.theta is 0: it must be a number > 0",
     r"swing\.yaml:\d+:\d+"),
    (lambda t: t.replace("  T1: {start: 1.1,", "  T9: {start: 1.1,"), "swing.yaml",
     r"T9 is not a parameter of heli.*T1", r"swing\.yaml:\d+:3"),
    (lambda t: t.replace("T1: {start: 1.1, min: 0.3, max: 3.0}",
                         "T1: {start: 1.1, min: 1.1, max: 1.1}"),
     "swing.yaml", r"T1: min 1\.1 and max 1\.1 leave no room", r"swing\.yaml:\d+:\d+"),
    (lambda t: t.replace("free_start: [dtheta]          # initial",
                         "free_start: [dtheat]          # initial"),
     "swing.yaml", r"free_start: dtheat is not a state.*dtheta", r"swing\.yaml:\d+:\d+"),
]


@pytest.mark.parametrize(("change", "file", "message", "place"), MISTAKES)
def test_input_mistakes_exit_2_naming_the_place(fmus: dict[str, Path], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str],
                                                change: object, file: str, message: str,
                                                place: str) -> None:
    tree = _example_tree(tmp_path, fmus)
    path = tree / "scenarios" / "estimation" / file
    path.write_text(change(path.read_text()))  # type: ignore[operator]
    status = main(["estimate", str(tree / "scenarios" / "estimation" / "swing.yaml"),
                   "--out", str(tmp_path / "out"), "--no-plot"])
    err = capsys.readouterr().err
    assert status == 2, err
    assert re.search(message, err, re.DOTALL), err
    assert re.search(place, err), err
    assert "Traceback" not in err
