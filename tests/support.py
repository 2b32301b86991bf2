"""Helpers for tests that drive an FMU directly through fmpy (no orchestrator)."""

from __future__ import annotations

import copy
import re
import shutil
import subprocess
import sys
from collections.abc import Callable, Sequence
from ctypes import byref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.model_description import ModelDescription

from helirig.fmubuild.compiler import fmi_headers
from helirig.interop.case import Trajectory, Value, mismatches
from orchestrate import run_scenario, scenario_from_dict
from orchestrate.results import metrics

Input = Callable[[float], dict[str, float]]
ROOT = Path(__file__).resolve().parent.parent


def example_scenario(name: str, fmus: dict[str, Path], **changes: Any) -> dict[str, Any]:
    """scenarios/<name>.yaml as data, its FMU paths pointing at the freshly built FMUs;
    changes: 'a/b': value sets data['a']['b']."""
    data = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text(encoding="utf-8"))
    data = copy.deepcopy(data)
    for entry in data["fmus"].values():
        entry["path"] = str(fmus[Path(entry["path"]).stem])
    for dotted, value in changes.items():
        target = data
        *keys, last = dotted.split("/")
        for key in keys:
            target = target.setdefault(key, {})
        target[last] = value
    return data


def controller_or_skip(fmus: dict[str, Path]) -> Path:
    if "Controller" not in fmus:
        pytest.skip("the closed loop needs Controller.fmu, which is not among the project's "
                    "FMUs yet (the fmus fixture has no 'Controller')")
    return fmus["Controller"]


def run_example(name: str, fmus: dict[str, Path], tmp: Path, **changes: Any) -> np.ndarray:
    """example_scenario run by the orchestrator with its output in tmp (skipped when the
    build has no Controller.fmu); the run's data."""
    controller_or_skip(fmus)
    data = example_scenario(name, fmus, **changes)
    data.setdefault("output", {})["dir"] = str(tmp)
    result = run_scenario(scenario_from_dict(data, name=name), plot=False)
    assert result.ok, result.failure
    return result.data


def assert_clean_under_sanitizers(sources: Path, tmp: Path, seeds: Sequence[str],
                                  driver_source: str = "fmu_driver.c") -> None:
    """An FMU's C sources plus tests/c/<driver_source> (fmu_driver.c for FMI 2.0,
    fmu3_driver.c for FMI 3.0: misuse, corrupt serialised states, 200000 random calls per
    seed) built with ASan + UBSan: every run exits 0, silent."""
    driver = tmp / "driver"
    subprocess.run(["cc", "-std=c99", "-g", "-O1",
                    "-fsanitize=address,undefined,float-cast-overflow",
                    "-fno-sanitize-recover=all", "-fno-omit-frame-pointer",
                    f"-I{sources}", f"-I{fmi_headers()}", *map(str, sorted(sources.glob("*.c"))),
                    str(ROOT / "tests" / "c" / driver_source), "-o", str(driver), "-lm"],
                   check=True)
    for seed in seeds:
        run = subprocess.run([str(driver), "200000", seed], capture_output=True, text=True,
                             env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                                  "UBSAN_OPTIONS": "print_stacktrace=1"})
        assert run.returncode == 0, run.stdout + run.stderr
        assert run.stderr == "", run.stderr
        assert run.stdout.startswith("ok:")


def assert_identical(a: Trajectory, b: Trajectory) -> None:
    """Two importers' trajectories (helirig.interop.case.Trajectory) bit for bit."""
    bad = mismatches(a, b)
    assert not bad, "not bit-identical: " + "; ".join(bad)


def assert_close(a: Trajectory, b: Trajectory, tol: float = 1e-9) -> None:
    """... within tol * max(1, |signal|)."""
    bad = mismatches(a, b, tol)
    assert not bad, f"differ by more than {tol:g} * max(1, |signal|): " + "; ".join(bad)


def run_doc_snippet(name: str, fmus: dict[str, Path], tmp: Path,
                    doc: str = "interop.md") -> str:
    """Run the python block marked <!-- tested: name --> in docs/<doc> in a folder whose
    build/ holds the FMUs, exactly as a user would paste it; return what it printed."""
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    found = re.search(rf"<!-- tested: {name} -->\s*```python\n(.*?)```", text, re.DOTALL)
    assert found, f"docs/{doc} has no block marked 'tested: {name}'"
    (tmp / "build").mkdir()
    for fmu in fmus.values():
        shutil.copy(fmu, tmp / "build" / fmu.name)
    (tmp / "snippet.py").write_text(found.group(1), encoding="utf-8")
    proc = subprocess.run([sys.executable, "snippet.py"], cwd=tmp, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def scenarios_with_fmus(fmus: dict[str, Path], tmp: Path) -> Path:
    """A copy of scenarios/ with a build/ beside it holding the freshly built FMUs, so that
    files naming ../build/*.fmu load as they do after python build_fmu.py; the copy's
    scenarios/ folder."""
    folder = tmp / "repo"
    shutil.copytree(ROOT / "scenarios", folder / "scenarios")
    (folder / "build").mkdir()
    for path in fmus.values():
        shutil.copy(path, folder / "build" / path.name)
    return folder / "scenarios"


def scenario_file(name: str, fmus: dict[str, Path], tmp: Path, **changes: Any) -> Path:
    """example_scenario written to tmp/<name>.yaml."""
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(example_scenario(name, fmus, **changes), sort_keys=False),
                    encoding="utf-8")
    return path


@dataclass
class LoadedFmu:
    """An extracted FMU and its model description; instances are made with `slave()`."""

    path: Path
    unzipdir: str
    md: ModelDescription
    vr: dict[str, int] = field(init=False)
    messages: list[tuple[str, int, str]] = field(default_factory=list)
    callbacks: fmi2CallbackFunctions = field(init=False)

    def __post_init__(self) -> None:
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}

        def log(_env: object, instance: bytes, status: int, _category: bytes,
                message: bytes) -> None:
            self.messages.append((instance.decode(), status, message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))

    def type_of(self, name: str) -> str:
        return next(v.type for v in self.md.modelVariables if v.name == name)

    def slave(self, name: str = "instance", logging_on: bool = False) -> FMU2Slave:
        """A new instance whose log messages are collected in self.messages."""
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=name)
        fmu.instantiate(loggingOn=logging_on, callbacks=self.callbacks)
        return fmu

    def model(self, name: str = "instance", logging_on: bool = False) -> FMU2Model:
        """A new Model Exchange instance (same binary), messages in self.messages."""
        fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.modelExchange.modelIdentifier,
                        instanceName=name)
        fmu.instantiate(loggingOn=logging_on, callbacks=self.callbacks)
        return fmu

    def errors(self) -> list[str]:
        """Messages logged with status fmi2Error or worse."""
        return [m for _, status, m in self.messages if status >= 3]

    def close(self) -> None:
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def load(path: Path) -> LoadedFmu:
    return LoadedFmu(path=path, unzipdir=extract(str(path)), md=read_model_description(str(path)))


def set_values(fmu: FMU2Slave, loaded: LoadedFmu, values: dict[str, float | bool | int]) -> None:
    for name, value in values.items():
        vr = [loaded.vr[name]]
        kind = loaded.type_of(name)
        if kind == "Real":
            fmu.setReal(vr, [float(value)])
        elif kind == "Boolean":
            fmu.setBoolean(vr, [bool(value)])
        else:
            fmu.setInteger(vr, [int(value)])


def simulate(loaded: LoadedFmu, stop: float, step: float, outputs: Sequence[str],
             start_values: dict[str, float | bool | int] | None = None,
             inputs: Input | None = None, tolerance: float | None = None) -> np.ndarray:
    """Run one instance from 0 to stop with a fixed communication step; inputs are evaluated
    at each step's start and held. Returns an array of shape (n_steps + 1, 1 + len(outputs))
    with time in column 0."""
    fmu = loaded.slave()
    try:
        fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
        set_values(fmu, loaded, start_values or {})
        fmu.enterInitializationMode()
        n = round(stop / step)
        if inputs is not None:
            set_values(fmu, loaded, inputs(0.0))
        fmu.exitInitializationMode()
        vrs = [loaded.vr[o] for o in outputs]
        rows = np.empty((n + 1, 1 + len(outputs)))
        rows[0] = [0.0, *fmu.getReal(vrs)]
        for k in range(n):
            t = k * step
            if inputs is not None:
                set_values(fmu, loaded, inputs(t))
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            rows[k + 1] = [(k + 1) * step, *fmu.getReal(vrs)]
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return rows


# ---- the closed loop's round-one targets (scenarios/closed_loop*.yaml) -------------------------

THETA_STEPS = ((15.0, 0.0, -0.5), (30.0, -0.5, 0.0), (45.0, 0.0, -0.5))
PHI_STEP = (5.0, 0.0, 0.5)


def assert_theta_targets(data: np.ndarray) -> None:
    """Each θ step: rise ≤ 1 s, overshoot ≤ 5 %, settling ≤ 2.5 s, RMS ≤ 1 mrad (10–15 s after)."""
    t, theta = data["time"], data["heli.theta"]
    for time, before, after in THETA_STEPS:
        step = metrics.step_response(t, theta, time, before, after, end=time + 15.0)
        assert step.rise_time <= 1.0, step
        assert step.overshoot <= 5.0, step
        assert step.settling_time <= 2.5, step
        reference = np.full_like(t, after)
        assert metrics.rms_error(t, theta, reference, time + 10.0, time + 15.0) <= 1e-3


def assert_phi_targets(data: np.ndarray) -> None:
    """The φ step: rise ≤ 2 s, overshoot ≤ 5 %, settling ≤ 3.5 s; the θ steps move φ ≤ 5 mrad."""
    t, phi = data["time"], data["heli.phi"]
    time, before, after = PHI_STEP
    step = metrics.step_response(t, phi, time, before, after, end=15.0)
    assert step.rise_time <= 2.0 and step.overshoot <= 5.0 and step.settling_time <= 3.5, step
    assert metrics.peak_deviation(t, phi, 15.0, 60.0, after) <= 5e-3


def assert_in_range(data: np.ndarray) -> None:
    """θ within the rig's stops [−0.98, 0.9] rad, u1 in [0, 10] V, u2 in [−10, 0] V."""
    theta = data["heli.theta"]
    assert theta.min() >= -0.98 and theta.max() <= 0.9
    assert data["ctrl.u1"].min() >= 0.0 and data["ctrl.u1"].max() <= 10.0
    assert data["ctrl.u2"].min() >= -10.0 and data["ctrl.u2"].max() <= 0.0


# ---- FMI 3.0 ------------------------------------------------------------------------------


@dataclass
class Loaded3:
    """An extracted FMI 3.0 FMU, its model description and the log messages of its
    instances (made with `slave()` and `model()`); put/get by name and FMI 3.0 type."""

    path: Path
    unzipdir: str
    md: ModelDescription
    messages: list[tuple[int, str]] = field(default_factory=list)
    vr: dict[str, int] = field(init=False)
    kind: dict[str, str] = field(init=False)

    def __post_init__(self) -> None:
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.kind = {v.name: v.type for v in self.md.modelVariables}

        def log(_env: object, status: int, _category: bytes, message: bytes) -> None:
            self.messages.append((status, message.decode()))

        self.logger = log

    def slave(self, name: str = "cs", event_mode: bool = False, early_return: bool = False,
              logging_on: bool = True) -> FMU3Slave:
        fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=name)
        fmu.instantiate(loggingOn=logging_on, eventModeUsed=event_mode,
                        earlyReturnAllowed=early_return, logMessage=self.logger)
        return fmu

    def model(self, name: str = "me", logging_on: bool = True) -> FMU3Model:
        fmu = FMU3Model(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.modelExchange.modelIdentifier,
                        instanceName=name)
        fmu.instantiate(loggingOn=logging_on, logMessage=self.logger)
        return fmu

    def put(self, fmu: FMU3Slave | FMU3Model, name: str, value: Value) -> None:
        vr, kind = [self.vr[name]], self.kind[name]
        if kind == "Float64":
            fmu.setFloat64(vr, [float(value)])
        elif kind == "Boolean":
            fmu.setBoolean(vr, [bool(value)])
        elif kind == "Enumeration":
            fmu.setInt64(vr, [int(value)])
        else:
            fmu.setInt32(vr, [int(value)])

    def get(self, fmu: FMU3Slave | FMU3Model, name: str) -> float:
        vr, kind = [self.vr[name]], self.kind[name]
        if kind == "Float64":
            return fmu.getFloat64(vr)[0]
        if kind == "Enumeration":
            return float(fmu.getInt64(vr)[0])
        return float(fmu.getInt32(vr)[0])

    def errors(self) -> list[str]:
        return [m for status, m in self.messages if status >= 3]   # fmi3Error or worse

    def close(self) -> None:
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def load3(path: Path) -> Loaded3:
    return Loaded3(path, extract(str(path)), read_model_description(str(path)))
