"""What any third-party FMI 2.0 FMU may do, run through `orchestrate run` with the project's
test FMUs (tests/fmus/): requested termination, discarded steps with rollback, warnings,
Pending, capability flags, declared ranges, String and Enumeration variables, result size."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest

from orchestrate.run.recorder import read_csv
from tests.data.orchestrate import helpers


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def _ignore(*args: object) -> None:
    """A logger of our own for fmpy.simulate_fmu: its default callbacks go through fmpy's
    native logger proxy, which other tests may have left pointing at a freed callback."""


def _run(tmp_path: Path, scenario: dict[str, Any], *flags: str) -> tuple[Any, dict[str, Any]]:
    path = helpers.write_scenario(tmp_path, scenario, "s")
    proc = helpers.cli("run", str(path), "--out", str(tmp_path / "out"), "--no-plot", *flags,
                       cwd=tmp_path)
    assert "Traceback" not in proc.stderr, proc.stderr
    meta_file = tmp_path / "out" / "s.json"
    meta = json.loads(meta_file.read_text()) if meta_file.is_file() else {}
    return proc, meta


def _line_of(tmp_path: Path, text: str) -> int:
    """1-based line of the first line of s.yaml containing text."""
    lines = (tmp_path / "s.yaml").read_text().splitlines()
    return next(i for i, line in enumerate(lines, start=1) if text in line)


# ---- requested termination ------------------------------------------------------------------


def test_requested_termination_ends_the_run_as_a_success(tmp_path: Path,
                                                          test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": {"t_end": 0.305}}},
                "stimuli": {"term.u": 2.0},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, meta = _run(tmp_path, scenario)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "terminated by instance 'term' at t = 0.3 after 30 of 100 steps" in proc.stdout
    assert meta["status"] == "terminated"
    assert meta["terminated_by"] == {"instance": "term", "time": 0.3,
                                     "last_successful_time": 0.3}
    data = read_csv(tmp_path / "out" / "s.csv")
    # results up to and including that point, as fmpy's own master gives them
    reference = fmpy.simulate_fmu(str(test_fmus["Terminator"]), stop_time=1.0,
                                  output_interval=0.01, logger=_ignore, output=["x"],
                                  start_values={"u": 2.0, "t_end": 0.305})
    assert data["time"][-1] == pytest.approx(0.3, abs=1e-12)
    assert len(data) == 31
    np.testing.assert_allclose(data["term.x"], reference["x"][:31], rtol=0, atol=1e-15)
    assert reference["time"][-1] == pytest.approx(data["time"][-1])   # fmpy ends there too


@pytest.mark.parametrize("loop", ["c", "python"])
def test_termination_after_a_completed_step_records_its_end(
        tmp_path: Path, test_fmus: dict[str, Path], loop: str) -> None:
    # as the Reference-FMUs' Stair: the step from 0.29 is made, then the FMU ends the
    # simulation (Discard, Terminated, fmi2LastSuccessfulTime = 0.3); fmpy's own master
    # records the outputs at 0.3, and so does the run now (it used to stop at 0.29)
    parameters = {"t_end": 0.3, "complete_last_step": True}
    scenario = {"fmus": {"term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": parameters}},
                "stimuli": {"term.u": 2.0},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, meta = _run(tmp_path, scenario, "--loop", loop)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    reference = fmpy.simulate_fmu(str(test_fmus["Terminator"]), stop_time=1.0,
                                  output_interval=0.01, logger=_ignore, output=["x"],
                                  start_values={"u": 2.0, **parameters})
    data = read_csv(tmp_path / "out" / "s.csv")
    assert len(data) == len(reference) == 31
    np.testing.assert_array_equal(data["time"], reference["time"])
    np.testing.assert_allclose(data["term.x"], reference["x"], rtol=0, atol=1e-15)
    assert meta["status"] == "terminated"
    assert meta["terminated_by"] == {"instance": "term", "time": 0.3,
                                     "last_successful_time": 0.3}
    assert "terminated by instance 'term' at t = 0.3 after 29 of 100 steps" in proc.stdout


def test_termination_in_a_coupled_system(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"w": {"path": str(test_fmus["Warner"])},
                         "term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": {"t_end": 0.5}}},
                "connections": ["w.y -> term.u"],
                "stimuli": {"w.u": 0.5},
                "algorithm": "jacobi",
                "experiment": {"stop": 1.0, "step": 0.1}}
    proc, meta = _run(tmp_path, scenario)
    assert proc.returncode == 0 and meta["terminated_by"]["instance"] == "term"
    data = read_csv(tmp_path / "out" / "s.csv")
    assert data["time"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    assert data["term.x"][-1] == pytest.approx(0.5 * 0.5)


# ---- discarded steps ------------------------------------------------------------------------


def _loop(fmus: dict[str, Path], second: str = "Warner", **extra: Any) -> dict[str, Any]:
    """x' = y, y = x (x(0) = 1): the Discarder integrates what the second FMU passes back."""
    return {"fmus": {"d": {"path": str(fmus["Discarder"]), "start": {"x": 1.0}},
                     "w": {"path": str(fmus[second]), **extra}},
            "connections": ["d.x -> w.u", "w.y -> d.u"],
            "experiment": {"stop": 1.0, "step": 0.01}}


def test_discarded_steps_are_rolled_back_and_retried_in_halves(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    # h_max = 0.004: every macro step of 0.01 is refused, and so are halves of 0.005; in
    # quarters of 0.0025 the loop is exchanged at every substep (Gauss-Seidel, d first):
    # x(t_k+1/4) = 1.0025 x(t_k), so x(t_k) = 1.0025 ** (4k)
    proc, meta = _run(tmp_path, _loop(test_fmus, parameters={"u_max": 10.0}))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "retried steps   100 discarded macro steps" in proc.stdout
    assert meta["retried_steps"] == 100
    data = read_csv(tmp_path / "out" / "s.csv")
    k = np.arange(101)
    np.testing.assert_allclose(data["d.x"], 1.0025 ** (4 * k), rtol=1e-13)
    assert data["d.steps"][-1] == 400 and data["d.h_last"][-1] == pytest.approx(0.0025)
    log = (tmp_path / "out" / "run.log").read_text()
    assert "rolled back to t = 0.5" in log and "completed in 4 substeps" in log
    # row k holds the inputs of the step's first substep: y of w at t_k, i.e. x(t_k)
    np.testing.assert_allclose(data["d.u"][:-1], data["d.x"][:-1], rtol=1e-15)


def test_retried_jacobi_steps_exchange_data_at_every_substep(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    # Jacobi with every macro step in quarters is Jacobi at h/4: w's output is the x it got
    # one substep before, so x_n+1 = x_n + (h/4) x_n-1 (x_-1 = x_0: the initialisation)
    scenario = _loop(test_fmus, parameters={"u_max": 10.0})
    scenario["algorithm"] = "jacobi"
    proc, meta = _run(tmp_path, scenario)
    assert proc.returncode == 0 and meta["retried_steps"] == 100
    x, previous = [1.0], 1.0
    for _ in range(400):
        x.append(x[-1] + 0.0025 * previous)
        previous = x[-2]
    data = read_csv(tmp_path / "out" / "s.csv")
    np.testing.assert_allclose(data["d.x"], x[::4], rtol=1e-13)


def test_termination_inside_a_retried_step_ends_the_run_at_its_start(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    # every step of d is retried in quarters; in the one from 0.5 the terminator ends the
    # simulation after its first quarter (t_end = 0.5025): the run ends at t = 0.5
    scenario = {"fmus": {"d": {"path": str(test_fmus["Discarder"])},
                         "term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": {"t_end": 0.5025}}},
                "stimuli": {"d.u": 1.0, "term.u": 2.0},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, meta = _run(tmp_path, scenario)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert meta["status"] == "terminated" and meta["terminated_by"]["time"] == 0.5
    assert meta["retried_steps"] == 50
    data = read_csv(tmp_path / "out" / "s.csv")
    assert data["time"][-1] == pytest.approx(0.5) and len(data) == 51
    np.testing.assert_allclose(data["d.x"], data["time"], rtol=1e-12, atol=1e-15)


def test_no_retry_when_an_instance_cannot_vary_its_step(tmp_path: Path,
                                                        test_fmus: dict[str, Path]) -> None:
    proc, meta = _run(tmp_path, _loop(test_fmus, "FixedStep"))
    assert proc.returncode == 1
    assert ("d: fmi2DoStep at t = 0.0 returned Discard; the FMU said: the step of 0.01 s from "
            "t = 0 is longer than h_max = 0.004 s; its last successful time 0.0; not retried: "
            "instance 'w' (FixedStep.fmu) cannot vary its communication step") in proc.stdout
    assert meta["status"] == "failed"


def test_discard_beyond_the_retry_depth_fails(tmp_path: Path,
                                              test_fmus: dict[str, Path]) -> None:
    scenario = _loop(test_fmus, parameters={"u_max": 10.0})
    scenario["fmus"]["d"]["parameters"] = {"h_max": 1e-4}    # 0.01 / 32 > 1e-4
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 1
    assert "discarded also with 32 substeps" in proc.stdout


# ---- warnings and Pending -------------------------------------------------------------------


def test_warnings_are_logged_and_counted(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"w": {"path": str(test_fmus["Warner"]),
                               "parameters": {"u_max": 0.5, "warn_at_init": True}}},
                "stimuli": {"w.u": {"type": "ramp", "time": 0.0, "duration": 1.0,
                                    "after": 1.0}},
                "experiment": {"stop": 1.0, "step": 0.1}}
    proc, meta = _run(tmp_path, scenario)
    assert proc.returncode == 0
    # |u| > 0.5 at the steps from 0.6, 0.7, 0.8, 0.9; and once at initialisation
    assert meta["warnings"] == {"w": {"fmi2DoStep": 4, "fmi2ExitInitializationMode": 1}}
    assert "warnings        5 calls returned Warning" in proc.stdout
    assert "WARNING: [w] logStatusWarning: u = 0.6 at t = 0.6 is beyond u_max = 0.5" \
        in proc.stderr
    assert "initialised at t = 0 with warn_at_init = true" in \
        (tmp_path / "out" / "run.log").read_text()
    data = read_csv(tmp_path / "out" / "s.csv")
    # row k: y read after the step from t_k-1, with the input of that step (docs/scenario.md)
    np.testing.assert_allclose(data["w.y"][1:], np.minimum(data["w.u"][:-1], 0.5))


def test_pending_is_a_clear_error(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"w": {"path": str(test_fmus["Warner"]),
                               "parameters": {"pending_time": 0.2}}},
                "experiment": {"stop": 1.0, "step": 0.1}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 1
    assert "w: fmi2DoStep at t = 0.2 returned Pending" in proc.stdout
    assert "asynchronous steps are not supported" in proc.stdout
    assert len(read_csv(tmp_path / "out" / "s.csv")) == 3     # 0, 0.1 and 0.2


# ---- capability flags -----------------------------------------------------------------------


@pytest.mark.parametrize(("name", "extra", "words"), [
    ("NeedsTool", {}, "declares needsExecutionTool=\"true\""),
    ("FixedStep", {"step_multiple": 3}, "cannot vary its communication step"),
    ("MeOnly", {}, "declares Model Exchange only"),
])
def test_capability_flags_refused_before_the_run(tmp_path: Path, test_fmus: dict[str, Path],
                                                 name: str, extra: dict[str, Any],
                                                 words: str) -> None:
    scenario = {"fmus": {"a": {"path": str(test_fmus[name]), **extra}},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2
    assert words in proc.stderr and "fix: " in proc.stderr
    assert f"s.yaml:{_line_of(tmp_path, 'a:' if name != 'MeOnly' else 'path:')}:" \
        in proc.stderr
    assert not (tmp_path / "out" / "s.csv").exists()


def test_fixed_step_fmu_runs_when_its_step_does_not_vary(tmp_path: Path,
                                                         test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"a": {"path": str(test_fmus["FixedStep"]), "step_multiple": 4}},
                "stimuli": {"a.u": 0.5}, "experiment": {"stop": 1.0, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 0


def test_once_per_process_twice_refused(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    fmu = str(test_fmus["OncePerProcess"])
    scenario = {"fmus": {"a": {"path": fmu}, "b": {"path": fmu}},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2
    assert f"s.yaml:{_line_of(tmp_path, 'b:')}:" in proc.stderr
    assert "instances 'a', 'b' use OncePerProcess.fmu, which can be instantiated only once " \
           "per process" in proc.stderr
    scenario["fmus"] = {"a": {"path": fmu}}
    assert _run(tmp_path, scenario)[0].returncode == 0


# ---- values ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("value", "words"), [
    (11.0, "w.u_max = 11.0 is outside the range the FMU declares, [0.0, 10.0]"),
    (math.nan, "w.u_max = nan is not a finite number"),
    (math.inf, "w.u_max = inf is not a finite number"),
])
def test_bad_parameter_values_refused_with_the_place(tmp_path: Path, test_fmus: dict[str, Path],
                                                     value: float, words: str) -> None:
    scenario = {"fmus": {"w": {"path": str(test_fmus["Warner"]),
                               "parameters": {"u_max": value}}},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2
    line = _line_of(tmp_path, "u_max")
    assert f"s.yaml:{line}:" in proc.stderr and words in proc.stderr
    assert "fix: " in proc.stderr and "[0.0, 10.0]" in proc.stderr
    assert proc.stderr.count("\n") == 2        # one message and its fix


def test_integer_range_and_start_values(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"w": {"path": str(test_fmus["Warner"]), "parameters": {"level": 7}}},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2 and "w.level = 7 is outside" in proc.stderr
    assert "[0, 3]" in proc.stderr
    scenario = {"fmus": {"d": {"path": str(test_fmus["Discarder"]),
                               "start": {"x": -math.inf}}},
                "experiment": {"stop": 1.0, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2 and "d.x = -inf is not a finite number" in proc.stderr


def test_enumeration_by_item_name_recorded_as_integer(tmp_path: Path, probe_fmu: Path) -> None:
    scenario = {"fmus": {"p": {"path": str(probe_fmu), "parameters": {"mode": "fast"}}},
                "experiment": {"stop": 0.05, "step": 0.01},
                "output": {"record": ["p.mode", "p.y"]}}
    proc, meta = _run(tmp_path, scenario)
    assert proc.returncode == 0, proc.stderr
    data = read_csv(tmp_path / "out" / "s.csv")
    assert data["p.mode"].tolist() == [2.0] * 6
    column = next(c for c in meta["columns"] if c["name"] == "p.mode")
    assert column["type"] == "Integer"
    assert column["enumeration"] == {"type": "Mode", "items": {"slow": 1, "fast": 2, "off": 3}}
    scenario["fmus"]["p"]["parameters"] = {"mode": "medium"}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2 and "p.mode = 'medium' is no item of the enumeration Mode" \
        in proc.stderr


def test_string_parameters_are_set_but_never_recorded(tmp_path: Path, probe_fmu: Path) -> None:
    scenario = {"fmus": {"p": {"path": str(probe_fmu), "parameters": {"label": "hello"}}},
                "experiment": {"stop": 0.05, "step": 0.01}}
    proc, meta = _run(tmp_path, scenario, "--log-level", "info")
    assert proc.returncode == 0 and "label = hello" in proc.stderr   # the FMU got it
    assert all(c["name"] != "p.label" for c in meta["columns"])
    scenario["output"] = {"record": ["p.label"]}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2
    assert "output.record: p.label is a String variable" in proc.stderr
    assert "never" in proc.stderr


# ---- result size ------------------------------------------------------------------------------


def test_result_that_cannot_fit_is_refused(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    scenario = {"fmus": {"w": {"path": str(test_fmus["Warner"])}},
                "experiment": {"stop": 1.0e9, "step": 0.01}}
    proc, _ = _run(tmp_path, scenario)
    assert proc.returncode == 2
    assert "the result would hold 100000000001 rows x 2 columns" in proc.stderr
    assert f"s.yaml:{_line_of(tmp_path, 'stop:')}:" in proc.stderr
    assert "output.interval" in proc.stderr


@pytest.mark.parametrize("allowed", [False, True])
def test_validate_after_requested_termination(tmp_path: Path, test_fmus: dict[str, Path],
                                              allowed: bool) -> None:
    t = np.round(np.arange(101) * 0.01, 12)          # the reference: x = 2 t on [0, 1]
    (tmp_path / "ref.csv").write_text('"time","x"\n' + "".join(
        f"{a!r},{2.0 * a!r}\n" for a in t.tolist()))
    scenario = {"fmus": {"term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": {"t_end": 0.5}}},
                "stimuli": {"term.u": 2.0},
                "experiment": {"stop": 1.0, "step": 0.01},
                "validation": {"reference": "ref.csv", "instance": "term",
                               "tolerance": {"abs": 1e-12, "rel": 1e-12}, "tube": None,
                               "allow_early_termination": allowed}}
    path = helpers.write_scenario(tmp_path, scenario, "s")
    proc = helpers.cli("validate", str(path), "--out", str(tmp_path / "out"), "--no-plot",
                       cwd=tmp_path)
    assert "terminated by instance 'term' at t = 0.5" in proc.stdout
    if allowed:
        assert proc.returncode == 0, proc.stdout
        assert "compared up to that time (50 reference rows after it not compared" \
            in proc.stdout
        assert "validation passed: 1 of 1" in proc.stdout
    else:
        assert proc.returncode == 1
        assert "the reference's 50 rows after it have no result and fail" in proc.stdout
        assert "validation FAILED" in proc.stdout


def test_validate_compares_the_row_at_the_last_successful_time(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    # the step from 0.49 is made and the FMU ends the simulation: the reference's row at 0.5
    # is compared with the result's row there (before, the run ended at 0.49 and it was not)
    t = np.round(np.arange(101) * 0.01, 12)          # the reference: x = 2 t on [0, 1]
    (tmp_path / "ref.csv").write_text('"time","x"\n' + "".join(
        f"{a!r},{2.0 * a!r}\n" for a in t.tolist()))
    scenario = {"fmus": {"term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": {"t_end": 0.5, "complete_last_step": True}}},
                "stimuli": {"term.u": 2.0},
                "experiment": {"stop": 1.0, "step": 0.01},
                "validation": {"reference": "ref.csv", "instance": "term",
                               "tolerance": {"abs": 1e-12, "rel": 1e-12}, "tube": None,
                               "allow_early_termination": True}}
    path = helpers.write_scenario(tmp_path, scenario, "s")
    proc = helpers.cli("validate", str(path), "--out", str(tmp_path / "out"), "--no-plot",
                       cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "term ended the run at t = 0.5: compared up to that time (50 reference rows " \
        "after it not compared" in proc.stdout
    assert "validation passed: 1 of 1" in proc.stdout
