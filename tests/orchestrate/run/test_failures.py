"""A run stopped by an FMU (Discard, Error, Fatal) keeps its partial results, exits with 1,
names the instance, the time and the FMU's own log line; FMU log messages reach the console
(per --log-level) and run.log."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from orchestrate import Instances, build_system, run_scenario, scenario_from_dict, simulate
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def rows(path: Path) -> list[list[str]]:
    with path.open(newline="") as handle:
        return list(csv.reader(handle))


def probe_scenario(probe: Path, status: int, fail_time: float = 0.05) -> dict[str, object]:
    return {
        "fmus": {"p": {"path": str(probe),
                       "parameters": {"fail_time": fail_time, "fail_status": status}}},
        "stimuli": {"p.u": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 1.0}},
        "experiment": {"stop": 0.1, "step": 0.01},
    }


def test_discard_keeps_partial_results_cli(tmp_path: Path, probe_fmu: Path) -> None:
    path = helpers.write_scenario(tmp_path, probe_scenario(probe_fmu, 2), "fails")
    proc = helpers.cli("run", str(path), "--out", str(tmp_path / "out"), cwd=helpers.ROOT)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    message = "p: fmi2DoStep at t = 0.05 returned Discard; the FMU said: probe p: failing on " \
              "purpose at t = 0.050000000000000003"
    assert message in proc.stdout
    assert "FAILED after 5 of 10 steps" in proc.stdout
    table = rows(tmp_path / "out" / "fails.csv")
    assert table[0][0] == "time"
    assert [float(r[0]) for r in table[1:]] == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    log = (tmp_path / "out" / "run.log").read_text()
    assert "failing on purpose" in log and "label = probe" in log
    assert '"status": "failed"' in (tmp_path / "out" / "fails.json").read_text()


@pytest.mark.parametrize(("status", "name"), [(3, "Error"), (4, "Fatal")])
def test_error_and_fatal_stop_the_run(probe_fmu: Path, status: int, name: str) -> None:
    system = build_system(scenario_from_dict(probe_scenario(probe_fmu, status)))
    with Instances(system) as live:
        result = simulate(system, live)
        assert result.failure is not None
        assert result.failure.status == status and result.failure.instance == "p"
        assert f"returned {name}" in str(result.failure)
        assert result.data["time"][-1] == 0.05 and result.steps == 5
        if status == 3:   # after an Error the instance can be reset and run again
            again = simulate(system, live, overrides={"p.fail_time": 1e300})
            assert again.ok and len(again.data) == 11


def test_helicopter_discard_after_some_steps(tmp_path: Path, helicopter_fmu: Path) -> None:
    """A voltage of 1e40 V from t = 0.5 s makes the rotor speed overflow: the FMU discards
    the step from 0.5 and the results up to 0.5 s are kept."""
    scenario = scenario_from_dict({
        "fmus": {"heli": {"path": str(helicopter_fmu)}},
        "stimuli": {"heli.u1": {"type": "step", "time": 0.5, "before": 2.0, "after": 1e40}},
        "experiment": {"stop": 1.0, "step": 0.01},
    }, name="blowup")
    result = run_scenario(scenario, tmp_path, plot=False)
    assert result.failure is not None and result.failure.function == "fmi2DoStep"
    assert result.failure.time == 0.5 and result.failure.status == 2
    assert "fmi2DoStep: the step from t = 0.5" in (result.failure.log_line or "")
    assert len(result.data) == 51 and np.all(np.isfinite(result.data["heli.theta"]))
    assert len(rows(tmp_path / "blowup.csv")) == 52


def test_parameter_rejected_at_initialisation(tmp_path: Path, helicopter_fmu: Path) -> None:
    """h = 0 with J_A = 0 makes the azimuth inertia vanish: fmi2ExitInitializationMode
    returns Error with the FMU's explanation; nothing is recorded, the CSV has its header."""
    path = helpers.write_scenario(tmp_path, {
        "fmus": {"heli": {"path": str(helicopter_fmu), "parameters": {"h": 0.0}}},
        "experiment": {"stop": 1.0, "step": 0.01}}, "bad_h")
    proc = helpers.cli("run", str(path), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "heli: fmi2ExitInitializationMode at t = 0.0 returned Error; the FMU said: the " \
           "azimuth inertia D11(theta)" in proc.stdout
    table = rows(tmp_path / "o" / "bad_h.csv")
    assert len(table) == 1 and table[0][:2] == ["time", "heli.phi"]


def test_parameter_rejected_when_set(tmp_path: Path, helicopter_fmu: Path) -> None:
    # l1 = 0 lies in the declared range [0, inf) but the FMU wants l1 > 0: it says so at set
    # time (values outside the declared range are refused before, test_orchestrate_checks)
    result = run_scenario(scenario_from_dict({
        "fmus": {"heli": {"path": str(helicopter_fmu), "parameters": {"l1": 0.0}}},
        "experiment": {"stop": 1.0, "step": 0.01}}), tmp_path, plot=False)
    assert result.failure is not None and result.failure.function == "fmi2SetReal"
    assert "l1" in (result.failure.log_line or "")


def test_log_level_flag(tmp_path: Path, probe_fmu: Path) -> None:
    path = helpers.write_scenario(tmp_path, probe_scenario(probe_fmu, 2, fail_time=1e300), "ok")
    quiet = helpers.cli("run", str(path), "--out", str(tmp_path / "q"), cwd=tmp_path)
    loud = helpers.cli("run", str(path), "--out", str(tmp_path / "l"), "--log-level", "info",
                       cwd=tmp_path)
    assert quiet.returncode == loud.returncode == 0
    assert "label = probe" not in quiet.stderr
    assert "INFO: [p] logEvents: label = probe" in loud.stderr
    for folder in ("q", "l"):
        assert "[p] logEvents: label = probe" in (tmp_path / folder / "run.log").read_text()
