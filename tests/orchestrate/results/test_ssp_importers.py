"""The SSP packages orchestrate writes, loaded and run by libcosim and Ecos (docs/ssp.md).

What is shown:

* libcosim (libcosimpy 0.0.6) loads a package with ``CosimExecution.from_ssp_file(path)``
  and no step size: the communication step comes from the OSP annotation, the components,
  connections and parameter sets from SystemStructure.ssd;
* libcosim applies the bound parameters and input start values but drops (with a warning)
  the bound start values of every other variable -- the helicopter's initial state, outputs
  with initial="exact", which SSP 1.0 allows to bind; here they are applied again through
  ``real_initial_value``;
* Ecos (ecospy 0.7.2) loads the package with ``EcosSimulation(step_size, ssp_path=...)``
  (it reads no step from the package) and applies the bindings only when ``init`` names the
  parameter set ("initial"): without the name it silently applies none;
* neither knows the scenario's stimuli (they are in orchestrate's annotation); the package
  binds each stimulated input's first value, and the tests apply the later values through
  the importer's API (libcosim: override manipulator, Ecos: set_real) before the step from
  the communication point at which the stimulus changes;
* so run, the open loop and the closed loop (Jacobi) agree with orchestrate's run of the
  same scenario to better than 1e-9 (measured: 2.3e-11 at most, from the importers' time
  grids), except the sensor's recorded outputs in Ecos (Ecos records a direct-feedthrough
  output after its input update, see docs/interop.md); and they are bit-identical to the
  same system built through each importer's API (helirig.interop.libcosim, helirig.interop.ecos);
* a step multiple becomes libcosim's decimation (osp:StepSizeHint): the FMU steps at the
  same points with the same step and inputs, but libcosim passes its outputs on n - 1 base
  steps later than orchestrate does, so multi-rate runs differ (shown, not hidden);
* the libcosim and Ecos steps of docs/ssp.md run and give these results.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support import scenario_file

from helirig.interop.case import (
    NS,
    Case,
    Connection,
    InputStep,
    Instance,
    Trajectory,
    differences,
    mismatches,
)
from orchestrate import build_system, load_scenario, run_scenario
from orchestrate.results.ssp_export import export_ssp
from orchestrate.scenario.ssp import PARAMETER_SET
from orchestrate.scenario.stimuli import evaluate

ROOT = Path(__file__).resolve().parents[3]
TOL = 1e-9
OPEN = ("heli.phi", "heli.dphi", "heli.theta", "heli.dtheta", "heli.omega1", "heli.omega2",
        "heli.F1", "heli.E")
LOOP = ("heli.theta", "heli.phi", "heli.dtheta", "heli.dphi", "heli.omega1", "heli.omega2",
        "sensor.theta_meas", "sensor.phi_meas", "ctrl.u1", "ctrl.u2")
FEEDTHROUGH = ("sensor.theta_meas", "sensor.phi_meas")   # Ecos records them after the update


# ---- the importers, from the package ----------------------------------------------------------


def stimulus_changes(system: Any) -> dict[str, dict[int, float]]:
    """Per stimulated input, {k: value} at k = 0 and wherever the value changes, on
    orchestrate's communication points t_k = start + k*step."""
    t = system.start + np.arange(system.n_steps + 1) * system.step
    out: dict[str, dict[int, float]] = {}
    for s in system.stimuli:
        v = evaluate(s.spec, t, s.table)
        out[str(s.target)] = {0: float(v[0])} | {
            k: float(v[k]) for k in np.flatnonzero(v[1:] != v[:-1]) + 1}
    return out


def dropped_by_libcosim(system: Any) -> list[tuple[str, str, float]]:
    """Bound values libcosim ignores: those of variables that are neither parameters nor
    inputs (Real only here)."""
    return [(name, var.name, float(value)) for name, inst in system.instances.items()
            for var, value in inst.values if var.causality not in ("parameter", "input")]


def run_libcosim_ssp(package: Path, system: Any, outputs: tuple[str, ...], *,
                     reapply: bool = True, log_level: str = "ERROR") -> Trajectory:
    """The package in libcosim: from_ssp_file without a step, the dropped start values
    through real_initial_value (reapply), stimuli through an override manipulator; outputs
    at every communication point (held between the steps of a decimated instance)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel[log_level])
    execution = CosimExecution.from_ssp_file(str(package))
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in index.items()}

    def ref(name: str) -> tuple[int, int]:
        inst, var = name.split(".", 1)
        return index[inst], refs[inst][var]

    if reapply:
        for inst, var, value in dropped_by_libcosim(system):
            assert execution.real_initial_value(index[inst], refs[inst][var], value)
    n = system.n_steps
    observer = CosimObserver.create_time_series(buffer_size=n + 2)
    assert execution.add_observer(observer)
    for name in outputs:
        assert observer.start_time_series(*ref(name), CosimVariableType.REAL)
    override = CosimManipulator.create_override()
    assert execution.add_manipulator(override)
    changes = stimulus_changes(system)
    for k in range(n):
        for name, at in changes.items():
            if k > 0 and k in at:               # the first value is bound in the package
                i, vr = ref(name)
                assert override.slave_real_values(i, [vr], [at[k]])
        assert execution.step(1)
        if k == 0:   # the step of the scenario, from the package's OSP annotation
            assert execution.status().current_time == round(system.step * NS)
    data = np.empty((n + 1, 1 + len(outputs)))
    data[:, 0] = [k * round(system.step * NS) / NS for k in range(n + 1)]
    for j, name in enumerate(outputs):
        # libcosimpy 0.0.6 drops one sample per step number 0 it returns: take step 0 from a
        # request over every step (its first sample) and the rest from step 1 on
        _, _, first = observer.time_series_real_samples(*ref(name), from_step=0,
                                                        sample_count=n + 1)
        _, steps, values = observer.time_series_real_samples(*ref(name), from_step=1,
                                                             sample_count=n)
        column = np.full(n + 1, np.nan)
        column[0] = first[0]
        column[np.asarray(steps, dtype=int)] = values
        for k in range(1, n + 1):      # a decimated instance has samples at its steps only
            if np.isnan(column[k]):
                column[k] = column[k - 1]
        data[:, 1 + j] = column
    del override, observer, execution
    return Trajectory(outputs, data)


def run_ecos_ssp(package: Path, system: Any, outputs: tuple[str, ...],
                 parameter_set: str | None = PARAMETER_SET) -> Trajectory:
    """The package in Ecos: the step given to EcosSimulation, the parameter set named in
    init, stimuli through set_real before the step they apply to."""
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=system.step, ssp_path=str(package))
    try:
        assert sim.init(system.start, parameter_set)
        ids = ["::".join(o.split(".", 1)) for o in outputs]
        rows = [[sim.get_time(), *(sim.get_real(i) for i in ids)]]
        changes = stimulus_changes(system)
        for k in range(system.n_steps):
            for name, at in changes.items():
                if k > 0 and k in at:
                    sim.set_real("::".join(name.split(".", 1)), at[k])
            t = sim.step(1)
            rows.append([t, *(sim.get_real(i) for i in ids)])
        sim.terminate()
    finally:
        sim.free()
    return Trajectory(outputs, np.array(rows, dtype=np.float64))


def run_orchestrate(yml: Path, outputs: tuple[str, ...], tmp: Path) -> Trajectory:
    result = run_scenario(yml, tmp / "orchestrate", plot=False)
    assert result.ok, result.failure
    return Trajectory(outputs, np.column_stack([result.data["time"],
                                                *(result.data[o] for o in outputs)]))


def api_case(system: Any) -> Case:
    """The same system as a helirig.interop.libcosim Case (built through the importers' APIs):
    values as bound in the package, stimulus changes as input steps."""
    changes = stimulus_changes(system)
    instances = []
    for name, inst in system.instances.items():
        values = {var.name: value for var, value in inst.values}
        for target, at in changes.items():
            if target.startswith(f"{name}."):
                values[target.split(".", 1)[1]] = at[0]
        instances.append(Instance(name, inst.model.path, values))
    inputs = tuple(InputStep(system.time(k), target, value)
                   for target, at in changes.items() for k, value in at.items() if k > 0)
    return Case(tuple(instances), stop=system.stop - system.start, step=system.step,
                connections=tuple(Connection(str(c.src), str(c.dst))
                                  for c in system.connections), inputs=inputs)


def agreement(a: Trajectory, b: Trajectory, names: tuple[str, ...] | None = None) -> float:
    """Largest |a - b| / max(1, |signal|) over the signals."""
    return max(d.max_abs / max(1.0, d.scale) for d in differences(a, b, names))


# ---- fixtures ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cases(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
          ) -> dict[str, tuple[Path, Path, Any]]:
    """name -> (scenario YAML, package, system): the open loop, and the closed loop with
    the Jacobi algorithm (the algorithm libcosim and Ecos run)."""
    if "Controller" not in fmus:
        pytest.skip("the closed loop needs Controller.fmu")
    tmp = tmp_path_factory.mktemp("importers")
    out = {}
    for name, changes in (("open_loop", {}), ("closed_loop", {"algorithm": "jacobi"})):
        yml = scenario_file(name, fmus, tmp, **{"output/plot": False}, **changes)
        scenario = load_scenario(yml)
        out[name] = (yml, export_ssp(scenario, tmp / f"{name}.ssp"), build_system(scenario))
    return out


@pytest.fixture(scope="module")
def libcosim_runs(cases):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    return {"open_loop": run_libcosim_ssp(cases["open_loop"][1], cases["open_loop"][2], OPEN),
            "closed_loop": run_libcosim_ssp(cases["closed_loop"][1], cases["closed_loop"][2],
                                            LOOP)}


@pytest.fixture(scope="module")
def ecos_runs(cases):
    pytest.importorskip("ecospy", reason="ecospy is not installed")
    return {"open_loop": run_ecos_ssp(cases["open_loop"][1], cases["open_loop"][2], OPEN),
            "closed_loop": run_ecos_ssp(cases["closed_loop"][1], cases["closed_loop"][2],
                                        LOOP)}


# ---- libcosim ----------------------------------------------------------------------------------


def test_libcosim_reads_components_and_step_from_the_package(cases):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    _, package, _ = cases["closed_loop"]
    execution = CosimExecution.from_ssp_file(str(package))
    assert sorted(s.name.decode() for s in execution.slave_infos()) == ["ctrl", "heli",
                                                                          "sensor"]
    assert execution.step(1)
    assert execution.status().current_time == 10_000_000     # 0.01 s from osp:Algorithm


def test_libcosim_drops_bound_start_values_of_outputs(cases, capfd):
    """Reproducer: the helicopter's initial state is bound in the package (SSP 1.0 allows
    start values of variables with initial exact), libcosim warns and ignores it."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    _, package, system = cases["open_loop"]
    capfd.readouterr()
    as_packed = run_libcosim_ssp(package, system, ("heli.theta", "heli.omega1"),
                                 reapply=False, log_level="WARNING")
    log = capfd.readouterr()
    assert "SSP parameter set initial: Non-input causality for variable heli:theta" in (
        log.out + log.err)
    assert as_packed["heli.theta"][0] == 0.0          # the FMU's default, not -2.2293
    assert as_packed["heli.omega1"][0] == 0.0         # not 200
    reapplied = run_libcosim_ssp(package, system, ("heli.theta", "heli.omega1"))
    assert reapplied["heli.theta"][0] == -2.2293 and reapplied["heli.omega1"][0] == 200.0


@pytest.mark.parametrize("name", ["open_loop", "closed_loop"])
def test_libcosim_agrees_with_orchestrate(cases, libcosim_runs, name, tmp_path):
    yml, _, _ = cases[name]
    outputs = OPEN if name == "open_loop" else LOOP
    orch = run_orchestrate(yml, outputs, tmp_path)
    run = libcosim_runs[name]
    bad = mismatches(run, orch, TOL)
    assert not bad, bad
    assert agreement(run, orch) < 1e-10


@pytest.mark.parametrize("name", ["open_loop", "closed_loop"])
def test_libcosim_from_the_package_is_libcosim_built_through_its_api(cases, libcosim_runs,
                                                                   name):
    from helirig.interop.libcosim import run_libcosim

    _, _, system = cases[name]
    outputs = OPEN if name == "open_loop" else LOOP
    bad = mismatches(libcosim_runs[name], run_libcosim(api_case(system), outputs))
    assert not bad, "not bit-identical: " + "; ".join(bad)


def test_a_step_multiple_is_libcosims_decimation(fmus, tmp_path):
    """ctrl with step multiple 2 (Ts = 0.02 s): osp:StepSizeHint 0.02 makes libcosim step
    it every second base step with 0.02 s and pass its outputs on when that step is over;
    orchestrate does the same, so the closed loops agree."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    if "Controller" not in fmus:
        pytest.skip("the closed loop needs Controller.fmu")
    yml = scenario_file("closed_loop", fmus, tmp_path, algorithm="jacobi",
                        **{"fmus/ctrl/step_multiple": 2, "fmus/ctrl/parameters/Ts": 0.02,
                           "experiment/stop": 2.0, "output/plot": False})
    scenario = load_scenario(yml)
    system = build_system(scenario)
    package = export_ssp(scenario, tmp_path / "mr.ssp")
    outputs = ("ctrl.u1", "ctrl.u2", "heli.omega1", "heli.theta")
    lc = run_libcosim_ssp(package, system, outputs)
    orch = run_orchestrate(yml, outputs, tmp_path)
    for name in ("ctrl.u1", "ctrl.u2"):
        assert lc[name][1] == lc[name][0] == orch[name][1]   # u(0.02 s) shown from 0.02 s
    assert agreement(lc, orch, outputs) < TOL


# ---- Ecos --------------------------------------------------------------------------------------


def test_ecos_applies_the_bindings_only_when_init_names_the_set(cases):
    pytest.importorskip("ecospy", reason="ecospy is not installed")
    _, package, system = cases["open_loop"]
    unnamed = run_ecos_ssp(package, system, ("heli.theta", "heli.omega1"), parameter_set=None)
    named = run_ecos_ssp(package, system, ("heli.theta", "heli.omega1"))
    assert unnamed["heli.theta"][0] == 0.0 and unnamed["heli.omega1"][0] == 0.0
    assert named["heli.theta"][0] == -2.2293 and named["heli.omega1"][0] == 200.0


@pytest.mark.parametrize("name", ["open_loop", "closed_loop"])
def test_ecos_agrees_with_orchestrate(cases, ecos_runs, name, tmp_path):
    yml, _, _ = cases[name]
    outputs = OPEN if name == "open_loop" else LOOP
    orch = run_orchestrate(yml, outputs, tmp_path)
    run = ecos_runs[name]
    compared = tuple(o for o in outputs if o not in FEEDTHROUGH)
    assert agreement(run, orch, compared) < TOL
    if name == "closed_loop":   # the recorded feedthrough: the sensor after its update
        assert agreement(run, orch, FEEDTHROUGH) > 1e-3


@pytest.mark.parametrize("name", ["open_loop", "closed_loop"])
def test_ecos_from_the_package_is_ecos_built_through_its_api(cases, ecos_runs, name):
    from helirig.interop.ecos import run_ecos

    _, _, system = cases[name]
    outputs = OPEN if name == "open_loop" else LOOP
    bad = mismatches(ecos_runs[name], run_ecos(api_case(system), outputs))
    assert not bad, "not bit-identical: " + "; ".join(bad)


def test_libcosim_and_ecos_agree_on_the_package(libcosim_runs, ecos_runs):
    for name, outputs in (("open_loop", OPEN), ("closed_loop", LOOP)):
        compared = tuple(o for o in outputs if o not in FEEDTHROUGH)
        assert agreement(libcosim_runs[name], ecos_runs[name], compared) < TOL


# ---- docs/ssp.md -------------------------------------------------------------------------------


def doc_block(marker: str) -> str:
    text = (ROOT / "docs" / "ssp.md").read_text(encoding="utf-8")
    found = re.search(rf"<!-- tested: {re.escape(marker)} -->\s*```\w*\n(.*?)```", text,
                      re.DOTALL)
    assert found, f"docs/ssp.md has no block marked 'tested: {marker}'"
    return found.group(1)


@pytest.fixture(scope="module")
def doc_dir(fmus, tmp_path_factory):
    """A copy of the repository's scenarios with build/ holding the test's FMUs, and the
    shell commands of docs/ssp.md run in it."""
    if "Controller" not in fmus:
        pytest.skip("the closed loop needs Controller.fmu")
    tmp = tmp_path_factory.mktemp("docs")
    shutil.copytree(ROOT / "scenarios", tmp / "scenarios")
    (tmp / "build").mkdir()
    for fmu in fmus.values():
        shutil.copy(fmu, tmp / "build" / fmu.name)
    for line in doc_block("ssp-commands").splitlines():
        command = line.split("#", 1)[0].split()
        if not command or command[1:2] == ["build_fmu.py"]:
            continue
        assert command[0] == "python"
        command[1] = str(ROOT / command[1])
        proc = subprocess.run([sys.executable, *command[1:], *(
            ["--no-plot", "--no-progress"] if command[2] == "run" else [])],
            cwd=tmp, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
    return tmp


def run_doc_python(marker: str, cwd: Path) -> list[str]:
    (cwd / f"{marker}.py").write_text(doc_block(marker), encoding="utf-8")
    proc = subprocess.run([sys.executable, f"{marker}.py"], cwd=cwd, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1].split()


def test_docs_commands_write_and_run_the_package(doc_dir):
    assert (doc_dir / "closed_loop.ssp").is_file()
    assert (doc_dir / "results" / "closed_loop" / "closed_loop.csv").is_file()


def test_docs_libcosim_steps_give_the_tests_result(doc_dir):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    printed = run_doc_python("ssp-libcosim", doc_dir)
    package = doc_dir / "closed_loop.ssp"
    system = build_system(load_scenario(package))
    expected = run_libcosim_ssp(package, system, ("heli.theta",))
    assert float(printed[0]) == system.stop
    assert float(printed[1]) == expected["heli.theta"][-1]


def test_docs_ecos_steps_give_the_tests_result(doc_dir):
    pytest.importorskip("ecospy", reason="ecospy is not installed")
    printed = run_doc_python("ssp-ecos", doc_dir)
    package = doc_dir / "closed_loop.ssp"
    system = build_system(load_scenario(package))
    expected = run_ecos_ssp(package, system, ("heli.theta",))
    assert float(printed[0]) == expected.time[-1]
    assert float(printed[1]) == expected["heli.theta"][-1]
