"""The compiled step loop (orchestrate/c_loop.py) against the Python one (algorithms.py):
every example scenario, both algorithms, step multiples (with a shortened last step),
Integer and Boolean connections, output intervals, FMU failures and Ctrl-C give results
identical to the byte; the library is built once per distinct source; without a C compiler
the Python loop runs and the run says so once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from orchestrate import Instances, build_system, run_scenario, scenario_from_dict, simulate
from orchestrate.run.runner import RunData
from tests.data.orchestrate import helpers
from tests.support import example_scenario

ROOT = Path(__file__).resolve().parents[3]
EXAMPLES = [p for p in sorted([*(ROOT / "scenarios").glob("*.yaml"),
                              *(ROOT / "scenarios" / "validation").glob("*.yaml")])
            if "fmus" in yaml.safe_load(p.read_text(encoding="utf-8"))]   # not the sweeps


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def both(data: dict[str, Any], base_dir: Path | None = None, **kw: Any
         ) -> tuple[RunData, RunData]:
    """The same system run with the Python loop and with the compiled loop (each on new
    instances: a run that ends in Fatal leaves instances that cannot be reset)."""
    system = build_system(scenario_from_dict(data, base_dir=base_dir, name="loops"))
    with Instances(system) as live:
        py = simulate(system, live, loop="python", **kw)
    with Instances(system) as live:
        c = simulate(system, live, loop="c", **kw)
    assert py.timing["loop"] == "python" and c.timing["loop"] == "c", c.timing
    return py, c


def assert_same(py: RunData, c: RunData) -> None:
    assert py.data.dtype == c.data.dtype
    assert len(py.data) == len(c.data)
    assert py.data.tobytes() == c.data.tobytes()
    assert (py.steps, py.ok, py.interrupted) == (c.steps, c.ok, c.interrupted)
    assert str(py.failure) == str(c.failure)


def _example(path: Path, fmus: dict[str, Path]) -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(path.read_text(encoding="utf-8"))
    for entry in data["fmus"].values():
        entry["path"] = str(fmus[Path(entry["path"]).stem])
    return data


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_scenario_is_identical(path: Path, fmus: dict[str, Path]) -> None:
    data = _example(path, fmus)
    helpers.needs(fmus, *{Path(e["path"]).stem for e in data["fmus"].values()})
    data["experiment"]["stop"] = min(float(data["experiment"]["stop"]), 20.0)
    py, c = both(data, base_dir=path.parent)
    assert py.ok and c.ok, (py.failure, c.failure)
    assert_same(py, c)


def _closed_loop(fmus: dict[str, Path], algorithm: str, multiples: dict[str, int],
                 stop: float, interval: float | None) -> dict[str, Any]:
    data = example_scenario("closed_loop", fmus)
    data["experiment"].update(step=0.005, stop=stop)
    for name, n in multiples.items():
        data["fmus"][name]["step_multiple"] = n
    data["algorithm"] = algorithm
    data["output"] = {"plot": False} if interval is None else {"interval": interval,
                                                                  "plot": False}
    return data


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize(("multiples", "stop", "interval"), [
    ({}, 1.0, None),
    ({"ctrl": 2}, 1.0, 0.015),
    ({"ctrl": 2, "sensor": 2}, 0.995, None),    # the last step of 2 shortened to one step
    ({"ctrl": 4, "heli": 3}, 1.0, 0.01),
], ids=["all-1", "ctrl-2-every-3rd", "shortened-last-step", "ctrl-4-heli-3"])
def test_closed_loop_algorithms_and_step_multiples(fmus: dict[str, Path], algorithm: str,
                                                   multiples: dict[str, int], stop: float,
                                                   interval: float | None) -> None:
    helpers.needs(fmus, "Helicopter", "SensorNoise", "Controller")
    py, c = both(_closed_loop(fmus, algorithm, multiples, stop, interval))
    assert py.ok and c.ok, (py.failure, c.failure)
    assert_same(py, c)


def _probes(probe: Path, algorithm: str, **extra: Any) -> dict[str, Any]:
    return {"fmus": {"a": {"path": str(probe), "step_multiple": 3},
                     "b": {"path": str(probe)},
                     "c": {"path": str(probe), "step_multiple": 2,
                           "parameters": {"gain": 2.5, "offset": 0.25}}},
            "connections": ["a.ko -> b.ki", "a.bo -> b.bi", "a.x -> b.u", "b.y -> c.u",
                            "c.q -> a.w", "b.ko -> c.ki", "c.bo -> a.bi"],
            "stimuli": {"a.u": {"type": "sine", "amplitude": 1.0, "frequency": 3.0},
                        "a.ki": {"type": "step", "time": 0.05, "before": 1, "after": 7},
                        "b.w": {"type": "ramp", "time": 0.02, "duration": 0.3, "after": 2},
                        "c.bi": {"type": "square", "period": 0.04, "first": 0, "second": 1},
                        "c.w": 0.5},
            "experiment": {"stop": 0.37, "step": 0.01}, "algorithm": algorithm, **extra}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("interval", [None, 0.02, 0.03])
def test_integer_boolean_stimuli_and_multiples(probe_fmu: Path, algorithm: str,
                                               interval: float | None) -> None:
    extra = {} if interval is None else {"output": {"interval": interval}}
    py, c = both(_probes(probe_fmu, algorithm, **extra))
    assert py.ok and c.ok
    assert_same(py, c)
    if interval is None:   # the compiled loop did step: a's multiple, b's counter
        assert c.data["a.steps"].tolist()[:7] == [0, 0, 0, 1, 1, 1, 2]
        assert c.data["b.steps"].tolist() == list(range(38))


@pytest.mark.parametrize("status", [2, 3, 4])
@pytest.mark.parametrize(("fail_time", "interval"), [(0.05, None), (0.05, 0.02),
                                                     (0.06, 0.03), (0.0, None)])
def test_fmu_failures_keep_the_same_partial_results(probe_fmu: Path, status: int,
                                                    fail_time: float,
                                                    interval: float | None) -> None:
    data = _probes(probe_fmu, "gauss-seidel")
    data["fmus"]["b"]["parameters"] = {"fail_time": fail_time, "fail_status": status}
    if interval is not None:
        data["output"] = {"interval": interval}
    py, c = both(data)
    assert c.failure is not None and c.failure.instance == "b"
    assert c.failure.status == status and c.failure.time == pytest.approx(fail_time)
    assert "failing on purpose" in str(c.failure)       # the FMU's log line, from C
    assert_same(py, c)


def _discarder_loop(fmus: dict[str, Path], second: str = "Warner",
                    **extra: Any) -> dict[str, Any]:
    """x' = y, y = x: the Discarder refuses steps longer than its h_max (0.004 s)."""
    return {"fmus": {"d": {"path": str(fmus["Discarder"]), "start": {"x": 1.0}},
                     "w": {"path": str(fmus[second]), **extra}},
            "connections": ["d.x -> w.u", "w.y -> d.u"],
            "experiment": {"stop": 1.0, "step": 0.01}}


@pytest.mark.parametrize("case", ["retried-gauss-seidel", "retried-jacobi", "warnings",
                                  "terminated-in-a-retry", "beyond-the-retry-depth",
                                  "not-retried"])
def test_rollback_termination_and_warnings_are_the_same(test_fmus: dict[str, Path],
                                                        case: str) -> None:
    """The behaviours of tests/orchestrate/run/test_behaviours.py, each run by both loops."""
    if case.startswith("retried"):
        data = _discarder_loop(test_fmus, parameters={"u_max": 10.0})
        data["algorithm"] = case.removeprefix("retried-")
    elif case == "warnings":
        data = {"fmus": {"w": {"path": str(test_fmus["Warner"]),
                               "parameters": {"u_max": 0.5, "warn_at_init": True}}},
                "stimuli": {"w.u": {"type": "ramp", "time": 0.0, "duration": 1.0,
                                    "after": 1.0}},
                "experiment": {"stop": 1.0, "step": 0.01}}
    elif case == "terminated-in-a-retry":
        data = {"fmus": {"d": {"path": str(test_fmus["Discarder"])},
                         "term": {"path": str(test_fmus["Terminator"]),
                                  "parameters": {"t_end": 0.5025}}},
                "stimuli": {"d.u": 1.0, "term.u": 2.0},
                "experiment": {"stop": 1.0, "step": 0.01}}
    elif case == "beyond-the-retry-depth":
        data = _discarder_loop(test_fmus, parameters={"u_max": 10.0})
        data["fmus"]["d"]["parameters"] = {"h_max": 1e-4}
    else:
        data = _discarder_loop(test_fmus, "FixedStep")
    py, c = both(data)
    assert_same(py, c)
    assert (py.retries, py.warnings, str(py.termination)) == \
        (c.retries, c.warnings, str(c.termination))
    expected = {"retried-gauss-seidel": c.retries == 100, "retried-jacobi": c.retries == 100,
                "warnings": c.warnings == {"w": {"fmi2DoStep": 49,
                                                 "fmi2ExitInitializationMode": 1}},
                "terminated-in-a-retry": c.termination is not None and c.retries == 50,
                "beyond-the-retry-depth": c.failure is not None and c.steps == 0,
                "not-retried": c.failure is not None and c.retries == 0}
    assert expected[case], (c.retries, c.warnings, c.termination, c.failure)


def _interrupt_after(seconds: float) -> threading.Timer:
    timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.mark.parametrize("loop", ["python", "c"])
def test_ctrl_c_keeps_the_rows_completed(fmus: dict[str, Path], loop: str) -> None:
    """SIGINT during a long run: the rows before the interruption are those of the same
    run left alone (a row begun when the interruption came has its outputs)."""
    helpers.needs(fmus, "Helicopter", "SensorNoise", "Controller")
    data = example_scenario("closed_loop", fmus)
    data["experiment"].update(step=0.001, stop=2000.0)
    data["output"] = {"interval": 0.1, "plot": False}
    system = build_system(scenario_from_dict(data, name="long"))
    with Instances(system) as live:
        timer = _interrupt_after(0.5)
        try:
            run = simulate(system, live, loop=loop)
        finally:
            timer.cancel()
    assert run.interrupted and not run.ok and 0 < run.steps < system.n_steps
    assert run.timing["steps"] == run.steps
    rows = len(run.data)
    assert rows >= 2 and float(run.data["time"][-1]) <= system.time(run.steps) + 1e-9
    # the same run left alone up to a little past that point (compiled: the other tests
    # show it identical to the Python loop)
    stop = 0.1 * (run.steps // 100 + 2)
    reference = build_system(scenario_from_dict(
        {**data, "experiment": {**data["experiment"], "stop": stop}}, name="long"))
    with Instances(reference) as live:
        full = simulate(reference, live, loop="c").data
    assert full[:rows - 1].tobytes() == run.data[:rows - 1].tobytes()
    outputs = [c.name for c in run.columns if c.causality == "output"]
    for name in outputs:
        assert full[name][rows - 1] == run.data[name][rows - 1], name


def test_ctrl_c_on_the_command_line_exits_130_with_partial_results(
        tmp_path: Path, fmus: dict[str, Path]) -> None:
    helpers.needs(fmus, "Helicopter", "SensorNoise", "Controller")
    data = example_scenario("closed_loop", fmus)
    data["experiment"].update(step=0.001, stop=20000.0)
    data["output"] = {"interval": 1.0, "plot": False}
    path = helpers.write_scenario(tmp_path, data, "long")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, str(ROOT / "orchestrate"), "run", str(path),
                             "--out", str(out), "--no-progress"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not ((out / "run.log").is_file() and "scenario long" in
                   (out / "run.log").read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr
    assert "interrupted after" in stdout
    meta = json.loads((out / "long.json").read_text())
    assert meta["status"] == "interrupted" and meta["timing"]["loop"] == "c"
    lines = (out / "long.csv").read_text().splitlines()
    assert 2 < len(lines) < 20002
    assert meta["timing"]["steps"] >= 1000 * (len(lines) - 2)


def test_the_library_is_built_once_per_source(probe_fmu: Path, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    from orchestrate.run.loop import ccompile

    monkeypatch.setenv("ORCHESTRATE_CACHE", str(tmp_path / "cache"))
    data = _probes(probe_fmu, "gauss-seidel")
    system = build_system(scenario_from_dict(data))
    with Instances(system) as live:
        first = simulate(system, live)
        built = sorted((tmp_path / "cache").glob("*.so"))
        assert len(built) == 1
        stamp = built[0].stat().st_mtime_ns
        # other parameter values, another stop time: the same source
        again = simulate(system, live, overrides={"c.gain": 3.0})
    longer = build_system(scenario_from_dict({**data, "experiment": {"stop": 0.5,
                                                                      "step": 0.01}}))
    with Instances(longer) as live:
        assert simulate(longer, live).ok
    assert sorted((tmp_path / "cache").glob("*.so")) == built
    assert built[0].stat().st_mtime_ns == stamp
    assert first.ok and again.ok and first.data.tobytes() != again.data.tobytes()
    # a new process finds it in the cache; another structure is another library
    ccompile._LOADED.clear()
    with Instances(system) as live:
        assert simulate(system, live).data.tobytes() == first.data.tobytes()
    assert built[0].stat().st_mtime_ns == stamp
    other = build_system(scenario_from_dict(_probes(probe_fmu, "jacobi")))
    with Instances(other) as live:
        assert simulate(other, live).ok
    assert len(list((tmp_path / "cache").glob("*.so"))) == 2
    assert not list((tmp_path / "cache").glob(".build-*"))


def test_without_a_compiler_the_python_loop_runs_and_says_so_once(
        probe_fmu: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("ORCHESTRATE_CACHE", str(tmp_path / "cache"))
    path = helpers.write_scenario(tmp_path, _probes(probe_fmu, "gauss-seidel"), "nocc")
    result = run_scenario(path, out_dir=tmp_path / "out", plot=False)
    assert result.ok and result.timing["loop"] == "python"
    summary = result.summary()
    assert summary.count("no C compiler") == 1, summary
    log = (tmp_path / "out" / "run.log").read_text()
    assert log.count("no C compiler") == 1, log
    assert json.loads(result.meta.read_text())["timing"]["loop"] == "python"  # type: ignore
    monkeypatch.delenv("CC")
    with_cc = run_scenario(path, out_dir=tmp_path / "out2", plot=False)
    assert with_cc.timing["loop"] == "c" and "no C compiler" not in with_cc.summary()
    assert with_cc.data.tobytes() == result.data.tobytes()


def test_validate_with_either_loop(fmus: dict[str, Path], tmp_path: Path) -> None:
    from orchestrate.validation.compare import validate_scenario

    helpers.needs(fmus, "Helicopter")
    path = ROOT / "scenarios" / "validation" / "helicopter_free_motion.yaml"
    scenario = scenario_from_dict(_example(path, fmus), base_dir=path.parent, name=path.stem)
    c = validate_scenario(scenario, tmp_path / "c", plot=False)
    py = validate_scenario(scenario, tmp_path / "py", plot=False, loop="python")
    assert c.passed and py.passed and c.run.loop == "c" and py.run.loop == "python"
    assert c.run.data.tobytes() == py.run.data.tobytes()


def test_timing_in_the_json_result_and_the_loop_flag(probe_fmu: Path, tmp_path: Path) -> None:
    path = helpers.write_scenario(tmp_path, _probes(probe_fmu, "jacobi"), "timed")
    for loop in ("c", "python"):
        out = tmp_path / loop
        proc = helpers.cli("run", str(path), "--out", str(out), "--no-plot", "--loop", loop,
                           cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        timing = json.loads((out / "timed.json").read_text())["timing"]
        assert set(timing) == {"loop_seconds", "init_seconds", "steps", "loop"}
        assert timing["loop"] == loop and timing["steps"] == 37
        assert 0 < timing["loop_seconds"] < 60 and 0 < timing["init_seconds"] < 60
    assert (tmp_path / "c" / "timed.csv").read_bytes() == \
        (tmp_path / "python" / "timed.csv").read_bytes()
    proc = helpers.cli("run", str(path), "--loop", "fortran", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_a_damaged_library_in_the_cache_is_built_again(probe_fmu: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Another process left a broken file in the cache (this one never loaded it)."""
    monkeypatch.setenv("ORCHESTRATE_CACHE", str(tmp_path / "cache"))
    path = helpers.write_scenario(tmp_path, _probes(probe_fmu, "jacobi"), "damaged")
    proc = helpers.cli("run", str(path), "--out", str(tmp_path / "out"), "--no-plot",
                       cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (built,) = (tmp_path / "cache").glob("*.so")
    built.write_bytes(b"not a shared library")
    system = build_system(scenario_from_dict(_probes(probe_fmu, "jacobi")))
    with Instances(system) as live:
        run = simulate(system, live)
    assert run.loop == "c" and run.loop_note is None and run.ok
    assert built.read_bytes()[:4] == b"\x7fELF"
    assert len(run.data) == len((tmp_path / "out" / "damaged.csv").read_text().splitlines()) - 1
