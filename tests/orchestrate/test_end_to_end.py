"""The example scenarios end to end through the command line (as a user runs them), the
three ways to start the CLI, ``info``, and a composite run compared with a hand-written
fmpy loop of the same calls."""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestrate import run_scenario, scenario_from_dict
from orchestrate.__main__ import main
from orchestrate.run.recorder import read_csv
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def test_open_loop_example_from_the_repository_root(tmp_path: Path, fmus: dict[str, Path]
                                                    ) -> None:
    scenario = helpers.copy_example("open_loop", tmp_path, fmus)
    out = tmp_path / "out"
    proc = helpers.cli("run", str(scenario), "--out", str(out), cwd=helpers.ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "open_loop: completed 2000 steps of 0.01 s (gauss-seidel: heli)" in proc.stdout
    assert "real-time factor" in proc.stdout and "wall time" in proc.stdout
    for name in ("open_loop.csv", "open_loop.png", "open_loop.json", "run.log"):
        assert (out / name).is_file() and name in proc.stdout
    data = read_csv(out / "open_loop.csv")
    assert len(data) == 2001 and data["time"][-1] == 20.0
    assert np.all(data["heli.u1"] == 2.0)
    assert data["heli.u2"][999] == -2.854 and data["heli.u2"][1000] == -3.2
    assert data["heli.omega1"][-1] == pytest.approx(200.0, rel=1e-9)   # u1 / k1, held
    theta = data["heli.theta"]
    assert np.all(np.isfinite(theta)) and theta.min() > -2.25 and theta.max() < -1.3


def test_default_results_folder_is_under_the_current_directory(tmp_path: Path,
                                                               helicopter_fmu: Path) -> None:
    path = helpers.write_scenario(tmp_path, {
        "fmus": {"heli": {"path": str(helicopter_fmu)}},
        "experiment": {"stop": 0.1, "step": 0.01}}, "tiny")
    work = tmp_path / "work"
    work.mkdir()
    proc = helpers.cli("run", str(path), "--no-plot", cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert (work / "results" / "tiny" / "tiny.csv").is_file()
    assert "results/tiny/tiny.csv" in proc.stdout


def test_output_dir_relative_to_the_scenario(tmp_path: Path, helicopter_fmu: Path) -> None:
    (tmp_path / "s").mkdir()
    path = helpers.write_scenario(tmp_path / "s", {
        "fmus": {"heli": {"path": str(helicopter_fmu)}},
        "experiment": {"stop": 0.1, "step": 0.01},
        "output": {"dir": "here", "plot": False}}, "tiny")
    result = run_scenario(path)
    assert result.csv == tmp_path / "s" / "here" / "tiny.csv" and result.png is None


def test_closed_loop_example_tracks_the_reference(tmp_path: Path, fmus: dict[str, Path]
                                                  ) -> None:
    helpers.needs(fmus, "Helicopter", "SensorNoise", "Controller")
    scenario = helpers.copy_example("closed_loop", tmp_path, fmus)
    proc = helpers.cli("run", str(scenario), "--out", str(tmp_path / "out"), cwd=helpers.ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "(gauss-seidel: heli, sensor, ctrl)" in proc.stdout
    data = read_csv(tmp_path / "out" / "closed_loop.csv")
    assert len(data) == 6001
    t = data["time"]

    def at(name: str, time: float) -> float:
        return float(data[name][int(np.argmin(np.abs(t - time)))])

    assert at("ctrl.theta_ref", 14.99) == 0.0 and at("ctrl.theta_ref", 15.0) == -0.5
    assert abs(at("heli.theta", 14.9)) < 0.1
    assert abs(at("heli.theta", 29.9) + 0.5) < 0.1
    assert abs(at("heli.phi", 14.9) - 0.5) < 0.1


def test_python_dash_m_and_main(tmp_path: Path, helicopter_fmu: Path) -> None:
    path = helpers.write_scenario(tmp_path, {
        "fmus": {"heli": {"path": str(helicopter_fmu)}},
        "experiment": {"stop": 0.1, "step": 0.01}}, "tiny")
    proc = subprocess.run([sys.executable, "-m", "orchestrate", "run", str(path), "--out",
                           str(tmp_path / "m"), "--no-plot"], cwd=helpers.ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # the installed `orchestrate` command calls orchestrate.__main__:main
    assert main(["run", str(path), "--out", str(tmp_path / "main"), "--no-plot"]) == 0
    assert (tmp_path / "m" / "tiny.csv").read_bytes() == (
        tmp_path / "main" / "tiny.csv").read_bytes()


# the console script pip installs next to the interpreter (bin/ of a venv), else on PATH
_COMMAND = (str(Path(sys.executable).with_name("orchestrate"))
            if Path(sys.executable).with_name("orchestrate").is_file()
            else shutil.which("orchestrate"))


@pytest.mark.skipif(_COMMAND is None, reason="package not installed (pip install -e .) so "
                    "there is no orchestrate command")
def test_installed_command(tmp_path: Path, helicopter_fmu: Path) -> None:
    path = helpers.write_scenario(tmp_path, {
        "fmus": {"heli": {"path": str(helicopter_fmu)}},
        "experiment": {"stop": 0.1, "step": 0.01}}, "tiny")
    assert _COMMAND is not None
    proc = subprocess.run([_COMMAND, "run", str(path), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_info_lists_variables(helicopter_fmu: Path, probe_fmu: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(helicopter_fmu)]) == 0
    out = capsys.readouterr().out
    assert "Helicopter (FMI 2.0 co-simulation" in out
    assert "theta" in out and "rad" in out and "corrected" in out
    assert "direct feedthrough from inputs: none" in out
    assert main(["info", str(probe_fmu)]) == 0
    assert "[depends on u]" in capsys.readouterr().out


def test_info_on_a_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path / "build" / "X.fmu")]) == 2
    assert "build the FMUs first: python build_fmu.py" in capsys.readouterr().err


# ---- the master equals a hand-written fmpy loop ------------------------------------------------


def _slave(fmu: Path, name: str) -> tuple[FMU2Slave, dict[str, int]]:
    md = read_model_description(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def test_composite_run_equals_hand_written_fmpy_loop(tmp_path: Path, helicopter_fmu: Path,
                                                     probe_fmu: Path) -> None:
    """heli -> p (Gauss-Seidel), u1 a step, u2 a square wave: every recorded number equals
    what the same fmpy calls produce in a plain loop."""
    h, n, start_theta = 0.01, 300, 0.1
    result = run_scenario(scenario_from_dict({
        "fmus": {"heli": {"path": str(helicopter_fmu), "start": {"theta": start_theta}},
                 "p": {"path": str(probe_fmu), "parameters": {"gain": -2.0}}},
        "connections": ["heli.theta -> p.u"],
        "stimuli": {"heli.u1": {"type": "step", "time": 1.0, "before": 0.0, "after": 2.79},
                    "heli.u2": {"type": "square", "period": 0.5, "first": -1.0, "second": 1.0}},
        "experiment": {"stop": n * h, "step": h, "tolerance": 1e-8},
        "output": {"record": ["heli.u1", "heli.u2", "heli.theta", "heli.phi", "p.u", "p.y"]},
    }, name="composite"), tmp_path, plot=False)
    assert result.ok

    def u(t: float) -> list[float]:
        frac = t / 0.5 - math.floor(t / 0.5 + 1e-9)
        return [2.79 if t >= 1.0 - 1e-9 else 0.0, -1.0 if frac < 0.5 - 1e-9 else 1.0]

    heli, hv = _slave(helicopter_fmu, "heli")
    probe, pv = _slave(probe_fmu, "p")
    for s in (heli, probe):
        s.setupExperiment(tolerance=1e-8, startTime=0.0, stopTime=n * h)
    heli.setReal([hv["theta"]], [start_theta])
    probe.setReal([pv["gain"]], [-2.0])
    for s in (heli, probe):
        s.enterInitializationMode()
    heli.setReal([hv["u1"], hv["u2"]], u(0.0))
    theta_phi = heli.getReal([hv["theta"], hv["phi"]])
    probe.setReal([pv["u"]], theta_phi[:1])
    probe.getReal([pv["y"]])
    for s in (heli, probe):
        s.exitInitializationMode()
    rows = []
    for k in range(n + 1):
        t = k * h
        theta, phi = heli.getReal([hv["theta"], hv["phi"]])
        y = probe.getReal([pv["y"]])[0]
        inputs = u(t)
        if k == n:
            rows.append((t, *inputs, theta, phi, theta, y))
            break
        heli.setReal([hv["u1"], hv["u2"]], inputs)
        heli.doStep(t, h)
        theta_next = heli.getReal([hv["theta"]])[0]
        probe.setReal([pv["u"]], [theta_next])
        probe.doStep(t, h)
        rows.append((t, *inputs, theta, phi, theta_next, y))
    for s in (heli, probe):
        s.terminate()
        s.freeInstance()
    expected = np.array(rows)
    got = np.column_stack([result.data[name] for name in result.data.dtype.names])
    assert got.shape == expected.shape
    assert np.array_equal(got, expected)
    with (tmp_path / "composite.csv").open() as handle:
        table = list(csv.reader(handle))
    assert [float(x) for x in table[-1]] == list(rows[-1])


def test_closed_loop_equals_hand_written_fmpy_loop(tmp_path: Path, fmus: dict[str, Path]
                                                   ) -> None:
    helpers.needs(fmus, "Helicopter", "SensorNoise", "Controller")
    h, n = 0.01, 200
    result = run_scenario(scenario_from_dict({
        "fmus": {"heli": {"path": str(fmus["Helicopter"]),
                          "start": {"omega1": 279.26, "omega2": -286.57}},
                 "sensor": {"path": str(fmus["SensorNoise"]), "parameters": {"seed": 3}},
                 "ctrl": {"path": str(fmus["Controller"])}},
        "connections": ["heli.phi -> sensor.phi", "heli.theta -> sensor.theta",
                        "sensor.phi_meas -> ctrl.phi_meas",
                        "sensor.theta_meas -> ctrl.theta_meas",
                        "ctrl.u1 -> heli.u1", "ctrl.u2 -> heli.u2"],
        "stimuli": {"ctrl.theta_ref": {"type": "step", "time": 0.5, "after": -0.2},
                    "ctrl.phi_ref": 0.0},
        "experiment": {"stop": n * h, "step": h},
        "output": {"record": ["heli.theta", "heli.phi", "sensor.theta_meas", "ctrl.u1",
                              "ctrl.u2"]},
    }, name="hand_closed"), tmp_path, plot=False)
    assert result.ok
    heli, hv = _slave(fmus["Helicopter"], "heli")
    sensor, sv = _slave(fmus["SensorNoise"], "sensor")
    ctrl, cv = _slave(fmus["Controller"], "ctrl")
    for s in (heli, sensor, ctrl):
        s.setupExperiment(startTime=0.0, stopTime=n * h)
    heli.setReal([hv["omega1"], hv["omega2"]], [279.26, -286.57])
    sensor.setInteger([sv["seed"]], [3])
    for s in (heli, sensor, ctrl):
        s.enterInitializationMode()

    md = read_model_description(str(fmus["Controller"]))
    starts = [float(v.start or 0.0) for name in ("u1", "u2")
              for v in md.modelVariables if v.name == name]

    def ref(t: float) -> list[float]:
        return [-0.2 if t >= 0.5 - 1e-9 else 0.0, 0.0]

    def pass_(t: float, step: bool) -> None:
        # in the initialisation pass ctrl comes after heli: heli gets ctrl's start values
        uu = ctrl.getReal([cv["u1"], cv["u2"]]) if step else starts
        heli.setReal([hv["u1"], hv["u2"]], uu)
        if step:
            heli.doStep(t, h)
        angles = heli.getReal([hv["phi"], hv["theta"]])
        sensor.setReal([sv["phi"], sv["theta"]], angles)
        if step:
            sensor.doStep(t, h)
        meas = sensor.getReal([sv["phi_meas"], sv["theta_meas"]])
        ctrl.setReal([cv["theta_ref"], cv["phi_ref"], cv["theta_meas"], cv["phi_meas"]],
                     [*ref(t), meas[1], meas[0]])
        if step:
            ctrl.doStep(t, h)

    pass_(0.0, step=False)
    for s in (heli, sensor, ctrl):
        s.exitInitializationMode()
    rows = []
    for k in range(n + 1):
        t = k * h
        rows.append((t, *heli.getReal([hv["theta"], hv["phi"]]),
                     sensor.getReal([sv["theta_meas"]])[0], *ctrl.getReal([cv["u1"], cv["u2"]])))
        if k < n:
            pass_(t, step=True)
    for s in (heli, sensor, ctrl):
        s.terminate()
        s.freeInstance()
    got = np.column_stack([result.data[name] for name in result.data.dtype.names])
    assert np.array_equal(got, np.array(rows))
