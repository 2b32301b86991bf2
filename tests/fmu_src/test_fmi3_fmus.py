"""The FMI 3.0 variants of the FMUs (build/fmi3/), checked with fmpy's own FMI 3.0 support
against the FMI 2.0 FMUs built from the same tables and model code: fmpy validate, the
model description against the interface, results (Co-Simulation and Model Exchange, the
closed loop stepped by a hand-written FMU3Slave loop against orchestrate's two step loops),
derivatives (directional and adjoint against the 2.0 FMU and finite differences), event
mode (SensorNoise and Controller sample exactly at their sample instants), misuse."""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import (
    FMU3Model,
    FMU3Slave,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
)
from fmpy.model_description import ModelDescription
from fmpy.util import read_csv
from fmpy.validation import validate_fmu
from support import Loaded3, assert_identical, load3

from helirig.fmubuild.compiler import fmi_headers
from helirig.fmubuild.interface import load_interface
from helirig.fmubuild.model_description import model_description_xml
from helirig.fmubuild.pipeline import INTERFACE_DIR, available_models, load_dependencies
from helirig.interop.case import Case, Instance, Trajectory, Value, split
from helirig.interop.master import run_orchestrate
from helirig.interop.replay import run_fmpy
from helirig.interop.rig import LOOP_OUTPUTS, closed_loop

ROOT = Path(__file__).resolve().parents[2]
MODELS = available_models()
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@pytest.fixture(scope="module", params=MODELS)
def loaded(request: pytest.FixtureRequest, fmus3: dict[str, Path]) -> Iterator[Loaded3]:
    fmu = load3(fmus3[request.param])
    yield fmu
    fmu.close()


# ---- the packages ----------------------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validate_finds_nothing(fmus3: dict[str, Path], model: str) -> None:
    assert validate_fmu(str(fmus3[model])) == []


def header_functions() -> list[str]:
    text = (fmi_headers() / "fmi3Functions.h").read_text(encoding="utf-8")
    return re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+)\s*;", text)


@pytest.mark.parametrize("model", MODELS)
def test_layout_build_description_and_exports(fmus3: dict[str, Path], model: str,
                                              tmp_path: Path) -> None:
    """binaries/x86_64-linux/<id>.so exporting exactly the functions of fmi3Functions.h;
    sources/buildDescription.xml listing every .c file of sources/."""
    with zipfile.ZipFile(fmus3[model]) as zf:
        names = set(zf.namelist())
        build = zf.read("sources/buildDescription.xml").decode()
        zf.extract(f"binaries/x86_64-linux/{model}.so", tmp_path)
    sources = sorted(n.removeprefix("sources/") for n in names
                     if n.startswith("sources/") and n.endswith(".c"))
    assert re.findall(r'<SourceFile name="([^"]+)"', build) == sources
    assert "fmi3_functions.c" in sources and "fmi3Functions.h" not in " ".join(names)
    out = subprocess.run(["nm", "-D", "--defined-only",
                          str(tmp_path / "binaries" / "x86_64-linux" / f"{model}.so")],
                         capture_output=True, text=True, check=True).stdout
    exported = sorted(line.split()[-1] for line in out.splitlines() if " T " in line)
    assert exported == sorted(header_functions())
    assert len(exported) > 70


def test_model_description_maps_the_interface_table(fmus: dict[str, Path],
                                                    fmus3: dict[str, Path]) -> None:
    """Every 2.0 variable is a 3.0 variable with the same value reference, causality,
    variability and start, Real/Integer/Boolean as Float64/Int32/Boolean, the Controller's
    mode an Enumeration with items pid = 0, lqg = 1; plus time (independent, vr 0)."""
    for model in MODELS:
        md2 = read_model_description(str(fmus[model]))
        md3 = read_model_description(str(fmus3[model]))
        v3 = {v.name: v for v in md3.modelVariables}
        assert v3["time"].causality == "independent" and v3["time"].valueReference == 0
        assert len(v3) == len(md2.modelVariables) + 1
        for v in md2.modelVariables:
            w = v3[v.name]
            assert (w.valueReference, w.causality, w.variability, w.start) == \
                (v.valueReference, v.causality, v.variability, v.start), v.name
            expected = "Enumeration" if (model, v.name) == ("Controller", "mode") \
                else TYPES[v.type]
            assert w.type == expected, v.name
        assert md3.guid != md2.guid
        with zipfile.ZipFile(fmus3[model]) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
        me, cs = root.find("ModelExchange"), root.find("CoSimulation")
        assert me is not None and cs is not None
        sampled = str(md2.numberOfContinuousStates == 0).lower()
        assert cs.get("hasEventMode") == sampled == cs.get("mightReturnEarlyFromDoStep")
        helicopter = str(model == "Helicopter").lower()
        for interface in (me, cs):
            assert interface.get("providesDirectionalDerivatives") == helicopter
            assert interface.get("providesAdjointDerivatives") == helicopter
    mode = next(v for v in read_model_description(str(fmus3["Controller"])).modelVariables
                if v.name == "mode")
    assert [(i.name, int(i.value)) for i in mode.declaredType.items] == [("pid", 0), ("lqg", 1)]


def test_the_items_line_leaves_the_fmi2_model_description_unchanged(tmp_path: Path) -> None:
    """Controller.toml without its FMI 3.0-only `items` line gives the same FMI 2.0 GUID and
    modelDescription.xml bytes (and an FMI 3.0 token of its own)."""
    source = INTERFACE_DIR / "Controller.toml"
    text = source.read_text(encoding="utf-8")
    assert re.search(r"^items = \[", text, re.MULTILINE)
    bare = tmp_path / "Controller.toml"
    bare.write_text(re.sub(r"^items = .*\n", "", text, flags=re.MULTILINE), encoding="utf-8")
    with_items, without = load_interface(source), load_interface(bare)
    assert with_items.guid == without.guid
    assert with_items.instantiation_token != without.instantiation_token
    files = ["model.c"]
    deps, where = load_dependencies(with_items)
    assert model_description_xml(with_items, files, deps, where) == \
        model_description_xml(without, files, deps, where)


# ---- results against the FMI 2.0 FMUs ----------------------------------------------------------

def _identical(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype.names == b.dtype.names and len(a) == len(b)
    bad = [n for n in a.dtype.names if not np.array_equal(a[n], b[n])]
    assert not bad, f"not bit-identical: {bad}"


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("case", ["helicopter_sine_voltages", "helicopter_voltage_steps"])
def test_helicopter_results_are_bit_identical_to_fmi2(fmus: dict[str, Path],
                                                      fmus3: dict[str, Path], fmi_type: str,
                                                      case: str) -> None:
    """fmpy.simulate_fmu with a validation scenario's input file, same settings."""
    signals = read_csv(str(ROOT / "references" / f"{case}_in.csv"))
    outputs = ["phi", "dphi", "theta", "dtheta", "omega1", "omega2", "F1", "tau_theta", "E"]
    kw: dict[str, Any] = dict(stop_time=min(float(signals["time"][-1]), 6.0),
                              output_interval=0.01, fmi_type=fmi_type, input=signals,
                              output=outputs, relative_tolerance=1e-8,
                              start_values={"theta": -0.3})
    _identical(simulate_fmu(str(fmus3["Helicopter"]), **kw),
               simulate_fmu(str(fmus["Helicopter"]), **kw))


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("model", ["SensorNoise", "Controller"])
def test_sampled_fmus_without_event_mode_equal_fmi2(fmus: dict[str, Path],
                                                    fmus3: dict[str, Path], model: str,
                                                    fmi_type: str) -> None:
    """Inputs from a table, output interval 0.013 s (not a multiple of Ts = 0.01 s): the
    3.0 FMU in Co-Simulation without event mode (and in Model Exchange, with its time
    events) gives the 2.0 FMU's result."""
    t = np.arange(0.0, 2.0005, 0.001)
    names = ["theta", "phi"] if model == "SensorNoise" else ["theta_meas", "phi_meas",
                                                             "theta_ref"]
    signals = np.array(list(zip(t, *(0.3 * np.sin((1 + i) * 2.1 * t) for i in range(len(names))),
                                strict=True)),
                       dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    kw: dict[str, Any] = dict(stop_time=2.0, output_interval=0.013, fmi_type=fmi_type,
                              input=signals)
    _identical(simulate_fmu(str(fmus3[model]), use_event_mode=False, **kw),
               simulate_fmu(str(fmus[model]), **kw))


def run_fmi3(case: Case, outputs: Sequence[str], algorithm: str = "gauss-seidel",
             tolerance: float | None = None) -> Trajectory:
    """helirig.interop.replay.run_fmpy's plain master (k*h grid, no tolerance unless given,
    no stop time, outputs copied N - 1 times in initialisation mode) through fmpy's
    FMU3Slave, without event mode."""
    n = case.n_steps
    times = [k * case.step for k in range(n + 1)]
    schedule = case.input_schedule(times)
    fmus: dict[str, tuple[Loaded3, FMU3Slave]] = {}
    try:
        for inst in case.instances:
            loaded3 = load3(inst.fmu)
            fmus[inst.name] = (loaded3, loaded3.slave(inst.name, logging_on=False))

        def put(name: str, value: Value) -> None:
            inst, var = split(name)
            fmus[inst][0].put(fmus[inst][1], var, value)

        def get(name: str) -> float:
            inst, var = split(name)
            return fmus[inst][0].get(fmus[inst][1], var)

        def copy(connections: Sequence[Any]) -> None:
            values = [get(c.source) for c in connections]
            for c, value in zip(connections, values, strict=True):
                put(c.target, value)

        for inst in case.instances:
            for var, value in inst.values.items():
                put(f"{inst.name}.{var}", value)
        for name, row in schedule.items():
            if row[0] is not None:
                put(name, row[0])
        for _, fmu in fmus.values():
            fmu.enterInitializationMode(tolerance=tolerance, startTime=times[0])
        for _ in range(len(case.instances) - 1):
            copy(case.connections)
        for _, fmu in fmus.values():
            fmu.exitInitializationMode()
        rows = [[times[0], *(get(o) for o in outputs)]]
        by_target: dict[str, list[Any]] = {i.name: [] for i in case.instances}
        for c in case.connections:
            by_target[split(c.target)[0]].append(c)
        for k in range(n):
            for name, row in schedule.items():
                if row[k] is not None:
                    put(name, row[k])
            if algorithm == "jacobi":
                copy(case.connections)
            for inst in case.instances:
                if algorithm == "gauss-seidel":
                    copy(by_target[inst.name])
                event, terminate, early, last = fmus[inst.name][1].doStep(
                    currentCommunicationPoint=times[k], communicationStepSize=case.step)
                assert not (event or terminate or early) and last == times[k] + case.step
            rows.append([times[k + 1], *(get(o) for o in outputs)])
        for _, fmu in fmus.values():
            fmu.terminate()
    finally:
        for loaded3, fmu in fmus.values():
            fmu.freeInstance()
            loaded3.close()
    return Trajectory(tuple(outputs), np.array(rows, dtype=np.float64))


def _with(case: Case, instance: str, **values: Value) -> Case:
    instances = tuple(Instance(i.name, i.fmu, {**i.values, **values}) if i.name == instance
                      else i for i in case.instances)
    return Case(instances, case.stop, case.step, case.connections, case.inputs)


@pytest.mark.parametrize("mode", [0, 1], ids=["pid", "lqg"])
def test_closed_loop_of_the_fmi3_fmus_equals_the_fmi2_closed_loop(
        fmus: dict[str, Path], fmus3: dict[str, Path], tmp_path: Path, mode: int) -> None:
    """Helicopter -> SensorNoise -> Controller -> Helicopter (Gauss-Seidel, 10 s from hover,
    reference steps): the three 3.0 FMUs in a hand-written FMU3Slave loop give, bit for bit,
    what the 2.0 FMUs give in the same loop written for FMU2Slave and in orchestrate with
    its C and its Python step loop."""
    fmi2 = _with(closed_loop(fmus["Helicopter"], fmus["SensorNoise"], fmus["Controller"]),
                 "ctrl", mode=mode)
    fmi3 = _with(closed_loop(fmus3["Helicopter"], fmus3["SensorNoise"], fmus3["Controller"]),
                 "ctrl", mode=mode)
    result3 = run_fmi3(fmi3, LOOP_OUTPUTS)
    assert np.ptp(result3["heli.theta"]) > 0.2          # the loop follows its steps
    assert_identical(result3, run_fmpy(fmi2, LOOP_OUTPUTS, algorithm="gauss-seidel",
                                       time_grid="multiplied"))
    for loop in ("c", "python"):
        assert_identical(result3, run_orchestrate(fmi2, LOOP_OUTPUTS, "gauss-seidel",
                                                  tmp_path / loop, loop=loop))


def _validation_case(name: str, fmus: dict[str, Path]) -> tuple[Case, dict[str, Any], float]:
    """scenarios/validation/<name>.yaml (a closed loop with step and square-wave stimuli) as
    a Case on the given FMUs, the scenario's data with its FMU paths pointing at them, and
    its tolerance."""
    import yaml

    from helirig.interop.case import Connection, InputStep

    data = yaml.safe_load((ROOT / "scenarios" / "validation" / f"{name}.yaml")
                          .read_text(encoding="utf-8"))
    instances = []
    for inst, entry in data["fmus"].items():
        path = fmus[Path(entry["path"]).stem]
        entry["path"] = str(path)
        instances.append(Instance(inst, path, {**entry.get("parameters", {}),
                                               **entry.get("start", {})}))
    stop, step = data["experiment"]["stop"], data["experiment"]["step"]
    steps = []
    for variable, stim in data["stimuli"].items():
        if stim["type"] == "step":
            steps += [InputStep(0.0, variable, stim["before"]),
                      InputStep(stim["time"], variable, stim["after"])]
        else:                                   # square, duty 0.5: first, second, first ...
            assert stim["type"] == "square" and stim.get("duty", 0.5) == 0.5
            n = int(2 * (stop - stim["time"]) / stim["period"]) + 1
            steps += [InputStep(stim["time"] + j * stim["period"] / 2, variable,
                                stim["first"] if j % 2 == 0 else stim["second"])
                      for j in range(n)]
    connections = tuple(Connection(*(side.strip() for side in c.split("->")))
                        for c in data["connections"])
    order = {"heli": 0, "sensor": 1, "ctrl": 2}               # the graph's order
    case = Case(tuple(sorted(instances, key=lambda i: order[i.name])), stop, step,
                connections, tuple(steps))
    data["output"] = {"record": data["output"]["record"], "plot": False}
    data.pop("validation", None)
    return case, data, data["experiment"]["tolerance"]


@pytest.mark.parametrize("scenario", ["closed_loop_nominal", "closed_loop_lqg_nominal"])
def test_validation_closed_loops_of_the_fmi3_fmus_equal_orchestrate_with_the_fmi2_fmus(
        fmus: dict[str, Path], fmus3: dict[str, Path], tmp_path: Path, scenario: str) -> None:
    """The project's closed-loop validation scenarios (60 s, square wave and step references,
    noise, tolerance 1e-8): the 3.0 FMUs in the hand-written FMU3Slave loop give what
    orchestrate gives with the 2.0 FMUs, C and Python step loop, bit for bit."""
    from orchestrate import run_scenario, scenario_from_dict

    case3, _, tolerance = _validation_case(scenario, fmus3)
    _, data, _ = _validation_case(scenario, fmus)
    outputs = data["output"]["record"]
    result3 = run_fmi3(case3, outputs, tolerance=tolerance)
    for loop in ("c", "python"):
        result = run_scenario(scenario_from_dict(data, base_dir=tmp_path, name=scenario),
                              out_dir=tmp_path / loop, plot=False, loop=loop)
        assert result.ok, result.failure
        orch = Trajectory(tuple(outputs), np.column_stack(
            [result.data["time"], *(result.data[o] for o in outputs)]).astype(np.float64))
        assert_identical(result3, orch)


def test_jacobi_closed_loop_equals_fmi2(fmus: dict[str, Path], fmus3: dict[str, Path]) -> None:
    fmi2 = closed_loop(fmus["Helicopter"], fmus["SensorNoise"], fmus["Controller"], stop=3.0)
    fmi3 = closed_loop(fmus3["Helicopter"], fmus3["SensorNoise"], fmus3["Controller"], stop=3.0)
    assert_identical(run_fmi3(fmi3, LOOP_OUTPUTS, "jacobi"),
                     run_fmpy(fmi2, LOOP_OUTPUTS, algorithm="jacobi", time_grid="multiplied"))


# ---- Model Exchange: derivatives ---------------------------------------------------------------

STATE = {"phi": 0.4, "dphi": -0.3, "theta": -0.6, "dtheta": 0.7, "omega1": 250.0,
         "omega2": -210.0}
INPUTS = {"u1": 3.2, "u2": -1.7}


@pytest.fixture
def heli_me(fmus: dict[str, Path], fmus3: dict[str, Path]
            ) -> Iterator[tuple[Loaded3, FMU3Model, FMU2Model]]:
    """The helicopter in continuous-time mode, in 3.0 and 2.0, at STATE and INPUTS."""
    loaded3 = load3(fmus3["Helicopter"])
    md2 = read_model_description(str(fmus["Helicopter"]))
    dir2 = extract(str(fmus["Helicopter"]))
    me3 = loaded3.model()
    me2 = FMU2Model(guid=md2.guid, unzipDirectory=dir2,
                    modelIdentifier=md2.modelExchange.modelIdentifier, instanceName="me2")
    me2.instantiate()
    vr2 = {v.name: v.valueReference for v in md2.modelVariables}
    me3.enterInitializationMode(startTime=0.0)
    me2.setupExperiment(startTime=0.0)
    me2.enterInitializationMode()
    for name, value in {**STATE, **INPUTS}.items():
        loaded3.put(me3, name, value)
        me2.setReal([vr2[name]], [value])
    me3.exitInitializationMode()
    me2.exitInitializationMode()
    me3.updateDiscreteStates()
    me2.newDiscreteStates()
    me3.enterContinuousTimeMode()
    me2.enterContinuousTimeMode()
    yield loaded3, me3, me2
    me3.freeInstance()
    me2.freeInstance()
    loaded3.close()
    shutil.rmtree(dir2, ignore_errors=True)


def _names(md: ModelDescription) -> tuple[list[str], list[str]]:
    """(unknowns: outputs and state derivatives, knowns: states and inputs) in vr order."""
    unknowns = [v.name for v in md.modelVariables
                if (v.causality == "output" and v.type == "Float64")
                or v.name.startswith("der(")]
    knowns = list(STATE) + list(INPUTS)
    return unknowns, knowns


def _jacobian3(loaded3: Loaded3, me3: FMU3Model, unknowns: list[str], knowns: list[str]
               ) -> np.ndarray:
    uvr = [loaded3.vr[n] for n in unknowns]
    return np.array([me3.getDirectionalDerivative(uvr, [loaded3.vr[k]], [1.0])
                     for k in knowns]).T


def test_derivatives_and_directional_derivatives_equal_fmi2(heli_me) -> None:
    loaded3, me3, me2 = heli_me
    n = len(STATE)
    dx3 = (ctypes.c_double * n)()
    dx2 = (ctypes.c_double * n)()
    me3.getContinuousStateDerivatives(dx3, n)
    me2.getDerivatives(dx2, n)
    assert list(dx3) == list(dx2) and any(dx3)
    unknowns, knowns = _names(loaded3.md)
    vr2 = loaded3.vr        # the same value references (test_model_description_maps...)
    seed = [0.3, -1.1, 0.7, 2.0, 1e-3, -2e-3, 0.5, -0.25]
    sens3 = me3.getDirectionalDerivative([loaded3.vr[u] for u in unknowns],
                                         [loaded3.vr[k] for k in knowns], seed)
    sens2 = me2.getDirectionalDerivative([vr2[u] for u in unknowns],
                                         [vr2[k] for k in knowns], seed)
    assert list(sens3) == list(sens2)


def test_adjoint_is_the_transposed_jacobian_product(heli_me) -> None:
    """fmi3GetAdjointDerivative = J^T w with J from the directional derivatives (columns),
    and both against central finite differences of the outputs and derivatives."""
    loaded3, me3, _ = heli_me
    unknowns, knowns = _names(loaded3.md)
    J = _jacobian3(loaded3, me3, unknowns, knowns)
    w = np.linspace(-1.0, 1.5, len(unknowns))
    # fmpy's getAdjointDerivative sizes sensitivity by the unknowns unless told otherwise
    adjoint = me3.getAdjointDerivative([loaded3.vr[u] for u in unknowns],
                                       [loaded3.vr[k] for k in knowns], list(w),
                                       nSensitivity=len(knowns))
    np.testing.assert_allclose(adjoint, J.T @ w, rtol=1e-13, atol=1e-12)
    # one unknown, one known at a time: exactly a Jacobian entry
    i, j = unknowns.index("der(dtheta)"), knowns.index("omega1")
    assert me3.getAdjointDerivative([loaded3.vr[unknowns[i]]], [loaded3.vr[knowns[j]]],
                                    [1.0]) == [J[i, j]]
    # finite differences: perturb each known, read the unknowns through fmi3GetFloat64
    uvr = [loaded3.vr[u] for u in unknowns]
    values = {**STATE, **INPUTS}
    for j, name in enumerate(knowns):
        h = 1e-6 * max(1.0, abs(values[name]))
        columns = []
        for sign in (1.0, -1.0):
            x = [values[s] for s in STATE]
            if name in STATE:
                x[list(STATE).index(name)] += sign * h
                me3.setContinuousStates((ctypes.c_double * len(x))(*x), len(x))
            else:
                loaded3.put(me3, name, values[name] + sign * h)
            columns.append(np.array(me3.getFloat64(uvr)))
            x0 = [values[s] for s in STATE]
            me3.setContinuousStates((ctypes.c_double * len(x0))(*x0), len(x0))
            for u, value in INPUTS.items():
                loaded3.put(me3, u, value)
        fd = (columns[0] - columns[1]) / (2.0 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max()),
                                   err_msg=name)


# ---- event mode ---------------------------------------------------------------------------------

def _sine(t: float) -> float:
    return 0.3 * math.sin(2.3 * t) + 0.1 * t


def _event_mode_run(loaded3: Loaded3, inputs: dict[str, Callable[[float], float]],
                    params: dict[str, Value], outputs: list[str], stop: float, step: float
                    ) -> list[tuple[float, list[float]]]:
    """A master that uses event mode with early return: inputs f(t) set at every
    communication point and at every time event; the outputs after every event."""
    fmu = loaded3.slave("events", event_mode=True, early_return=True)
    events: list[tuple[float, list[float]]] = []
    try:
        for name, value in params.items():
            loaded3.put(fmu, name, value)
        fmu.enterInitializationMode(startTime=0.0)
        for name, f in inputs.items():
            loaded3.put(fmu, name, f(0.0))
        fmu.exitInitializationMode()
        t = 0.0
        while True:
            need, terminate, *_rest, next_defined, next_time = fmu.updateDiscreteStates()
            assert not need and not terminate and next_defined
            events.append((t, [loaded3.get(fmu, o) for o in outputs]))
            fmu.enterStepMode()
            while True:
                target = min(stop, math.floor(t / step + 1e-9) * step + step)
                if target <= t + 1e-12:
                    return events
                for name, f in inputs.items():
                    loaded3.put(fmu, name, f(t))
                event, terminate, early, last = fmu.doStep(
                    currentCommunicationPoint=t, communicationStepSize=target - t)
                assert not terminate and early == (last < target - 1e-12)
                t = last
                if event:
                    assert t == next_time           # the step ended at the time event
                    break
            fmu.enterEventMode()
            for name, f in inputs.items():
                loaded3.put(fmu, name, f(t))
    finally:
        fmu.freeInstance()


def test_sensor_noise_in_event_mode_samples_exactly(fmus3: dict[str, Path]) -> None:
    """Communication step 0.013 s, Ts = 0.01 s: each sample instant k*Ts is a time event;
    there the (noise-free) measurement is the input's value at exactly k*Ts."""
    loaded3 = load3(fmus3["SensorNoise"])
    try:
        events = _event_mode_run(
            loaded3, {"phi": _sine, "theta": lambda t: -_sine(t)},
            {"Ts": 0.01, "sigma_phi": 0.0, "sigma_theta": 0.0}, ["phi_meas", "theta_meas",
                                                                  "sample_index"],
            stop=1.0, step=0.013)
    finally:
        loaded3.close()
    assert [t for t, _ in events] == [k * 0.01 for k in range(len(events))]
    assert len(events) == 101
    for k, (t, (phi, theta, index)) in enumerate(events):
        assert (phi, theta, index) == (_sine(t), -_sine(t), k)


@pytest.mark.parametrize("mode", [0, 1], ids=["pid", "lqg"])
def test_controller_in_event_mode_samples_exactly(fmus: dict[str, Path],
                                                  fmus3: dict[str, Path], mode: int) -> None:
    """Communication step 0.013 s, Ts = 0.01 s: the 3.0 controller in event mode shows after
    the event at t_k the sample of the inputs at t_k; the 2.0 controller stepped with
    h = Ts (communication points on the sample instants) shows the same voltages, bit for
    bit, at the end of the step from t_k."""
    inputs: dict[str, Callable[[float], float]] = {
        "theta_meas": lambda t: 0.2 * math.sin(3.0 * t), "phi_meas": lambda t: 0.1 * t,
        "theta_ref": lambda t: -0.3 if t >= 0.2 else 0.0}
    loaded3 = load3(fmus3["Controller"])
    try:
        events = _event_mode_run(loaded3, inputs, {"mode": mode}, ["u1", "u2"], stop=1.0,
                                 step=0.013)
    finally:
        loaded3.close()
    md2 = read_model_description(str(fmus["Controller"]))
    vr2 = {v.name: v.valueReference for v in md2.modelVariables}
    dir2 = extract(str(fmus["Controller"]))
    from fmpy.fmi2 import FMU2Slave
    cs2 = FMU2Slave(guid=md2.guid, unzipDirectory=dir2,
                    modelIdentifier=md2.coSimulation.modelIdentifier, instanceName="c2")
    cs2.instantiate()
    aligned: list[list[float]] = []
    try:
        cs2.setupExperiment(startTime=0.0)
        cs2.setInteger([vr2["mode"]], [mode])
        cs2.enterInitializationMode()
        for name, f in inputs.items():
            cs2.setReal([vr2[name]], [f(0.0)])
        cs2.exitInitializationMode()
        for k in range(len(events)):
            t = k * 0.01
            for name, f in inputs.items():
                cs2.setReal([vr2[name]], [f(t)])
            cs2.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
            aligned.append(cs2.getReal([vr2["u1"], vr2["u2"]]))
    finally:
        cs2.freeInstance()
        shutil.rmtree(dir2, ignore_errors=True)
    assert [t for t, _ in events] == [k * 0.01 for k in range(len(events))]
    assert [values for _, values in events] == aligned
    assert len({tuple(v) for v in aligned}) > 50          # the voltages move


@pytest.mark.parametrize("model", ["SensorNoise", "Controller"])
def test_event_mode_without_early_return_and_ignored_events_is_todays_behaviour(
        fmus3: dict[str, Path], model: str) -> None:
    """eventModeUsed but no early return, and a master that never handles the events it is
    told about: every step from then on says eventHandlingNeeded, none returns early, and
    the outputs are those of an instance without event mode, bit for bit."""
    loaded3 = load3(fmus3[model])
    inputs = [v.name for v in loaded3.md.modelVariables if v.causality == "input"]
    outputs = [loaded3.vr[v.name] for v in loaded3.md.modelVariables
               if v.causality == "output" and v.type == "Float64"]
    runs: list[list[float]] = []
    flags: list[bool] = []
    try:
        for event_mode in (True, False):
            fmu = loaded3.slave(event_mode=event_mode, early_return=False, logging_on=False)
            try:
                fmu.enterInitializationMode(startTime=0.0)
                fmu.exitInitializationMode()
                if event_mode:
                    fmu.updateDiscreteStates()
                    fmu.enterStepMode()
                values: list[float] = []
                for k in range(40):
                    t = k * 0.013
                    for i, name in enumerate(inputs):
                        loaded3.put(fmu, name, math.sin((i + 1) * t))
                    event, _, early, last = fmu.doStep(currentCommunicationPoint=t,
                                                       communicationStepSize=0.013)
                    assert not early and last == t + 0.013
                    if event_mode:
                        flags.append(event)
                    values += fmu.getFloat64(outputs)
                runs.append(values)
            finally:
                fmu.freeInstance()
    finally:
        loaded3.close()
    assert flags[0] and all(flags)
    assert runs[0] == runs[1]


@pytest.mark.parametrize("model", ["SensorNoise", "Controller"])
def test_fmpy_event_mode_simulation_runs(fmus3: dict[str, Path], model: str) -> None:
    """fmpy.simulate_fmu with use_event_mode (and early return) runs through the time
    events and records at every one of them."""
    result = simulate_fmu(str(fmus3[model]), stop_time=0.5, output_interval=0.013,
                          use_event_mode=True, early_return_allowed=True)
    times = result["time"]
    for k in range(1, 50):      # fmpy records its own time, within 1e-15 of the FMU's
        assert np.any(np.abs(times - k * 0.01) < 1e-12), k


# ---- misuse --------------------------------------------------------------------------------------

@pytest.fixture
def cs(loaded: Loaded3) -> Iterator[FMU3Slave]:
    loaded.messages.clear()
    fmu = loaded.slave()
    yield fmu
    fmu.freeInstance()


def _last_error(loaded: Loaded3) -> str:
    errors = loaded.errors()
    assert errors, "an error status must come with a log line"
    return errors[-1]


def _init(fmu: FMU3Slave | FMU3Model) -> None:
    assert fmu.dll.fmi3EnterInitializationMode(fmu.component, False, 0.0, 0.0, False, 0.0) == OK
    assert fmu.dll.fmi3ExitInitializationMode(fmu.component) == OK


def _out() -> tuple[ctypes.c_bool, ctypes.c_bool, ctypes.c_bool, ctypes.c_double]:
    return ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()


def _do_step(fmu: FMU3Slave, t: float, h: float) -> int:
    a, b, c, d = _out()
    return fmu.dll.fmi3DoStep(fmu.component, t, h, True, ctypes.byref(a), ctypes.byref(b),
                              ctypes.byref(c), ctypes.byref(d))


def test_wrong_order_is_an_error_and_reset_recovers(loaded: Loaded3, cs: FMU3Slave) -> None:
    assert _do_step(cs, 0.0, 0.1) == ERROR
    assert "fmi3DoStep: illegal call in state 'instantiated'" in _last_error(loaded)
    assert cs.dll.fmi3Reset(cs.component) == OK
    _init(cs)
    assert _do_step(cs, 0.0, 0.1) == OK
    assert cs.dll.fmi3EnterStepMode(cs.component) == ERROR          # already in step mode
    assert cs.dll.fmi3Reset(cs.component) == OK
    _init(cs)
    assert cs.dll.fmi3EnterEventMode(cs.component) == ERROR         # no eventModeUsed
    assert "eventModeUsed = false" in _last_error(loaded)


def test_null_arguments_and_wrong_sizes_are_errors(loaded: Loaded3, cs: FMU3Slave) -> None:
    assert cs.dll.fmi3SetFloat64(cs.component, None, 3, None, 3) == ERROR
    assert "is NULL but nvr = 3" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    real = next(v.valueReference for v in loaded.md.modelVariables
                if v.type == "Float64" and v.causality == "input")
    vr = (ctypes.c_uint32 * 1)(real)
    value = (ctypes.c_double * 2)(0.1, 0.2)
    assert cs.dll.fmi3SetFloat64(cs.component, vr, 1, value, 2) == ERROR
    assert "nValues = 2" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    _init(cs)
    _a, b, c, d = _out()
    assert cs.dll.fmi3DoStep(cs.component, 0.0, 0.1, True, None, ctypes.byref(b),
                             ctypes.byref(c), ctypes.byref(d)) == ERROR
    cs.dll.fmi3Reset(cs.component)
    _init(cs)
    assert _do_step(cs, 0.5, 0.1) == ERROR
    assert "does not match the FMU's time" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    _init(cs)
    assert _do_step(cs, 0.0, math.nan) == ERROR


def test_wrong_types_and_unsupported_functions(loaded: Loaded3, cs: FMU3Slave) -> None:
    real = next(v.valueReference for v in loaded.md.modelVariables if v.type == "Float64"
                and v.causality == "input")
    vr = (ctypes.c_uint32 * 1)(real)
    assert cs.dll.fmi3SetInt32(cs.component, vr, 1, (ctypes.c_int32 * 1)(1), 1) == ERROR
    assert "a Real variable" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    assert cs.dll.fmi3SetUInt16(cs.component, vr, 1, (ctypes.c_uint16 * 1)(), 1) == ERROR
    assert "has no UInt16 variables" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    assert cs.dll.fmi3EnterConfigurationMode(cs.component) == ERROR
    assert "not supported" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    assert cs.dll.fmi3GetIntervalDecimal(cs.component, vr, 1, None, None) == ERROR
    cs.dll.fmi3Reset(cs.component)
    assert cs.dll.fmi3GetVariableDependencies(cs.component, real, None, None, None, None,
                                              0) == ERROR
    cs.dll.fmi3Reset(cs.component)
    # a Model Exchange function on a co-simulation instance
    assert cs.dll.fmi3GetNumberOfContinuousStates(cs.component, ctypes.byref(
        ctypes.c_size_t())) == ERROR
    assert "called on a co-simulation instance" in _last_error(loaded)


def test_event_mode_is_refused_by_an_fmu_without_it(fmus3: dict[str, Path]) -> None:
    """eventModeUsed may only be true for an FMU with hasEventMode: the Helicopter (continuous
    states, hasEventMode="false") refuses it with a message; the sampled FMUs accept it."""
    for model in MODELS:
        loaded3 = load3(fmus3[model])
        try:
            if model == "Helicopter":
                with pytest.raises(Exception, match="Failed to instantiate"):
                    loaded3.slave(event_mode=True)
                assert "has no event mode" in loaded3.errors()[-1]
            else:
                loaded3.slave(event_mode=True).freeInstance()
        finally:
            loaded3.close()


def test_enumeration_is_int64_only(fmus3: dict[str, Path]) -> None:
    loaded3 = load3(fmus3["Controller"])
    fmu = loaded3.slave()
    try:
        vr = (ctypes.c_uint32 * 1)(loaded3.vr["mode"])
        assert fmu.dll.fmi3SetInt32(fmu.component, vr, 1, (ctypes.c_int32 * 1)(1), 1) == ERROR
        assert "an Enumeration variable" in loaded3.errors()[-1]
        fmu.dll.fmi3Reset(fmu.component)
        assert fmu.dll.fmi3SetInt64(fmu.component, vr, 1, (ctypes.c_int64 * 1)(2), 1) == ERROR
        assert "outside its range" in loaded3.errors()[-1]
        fmu.dll.fmi3Reset(fmu.component)
        assert fmu.dll.fmi3SetInt64(fmu.component, vr, 1, (ctypes.c_int64 * 1)(2**40), 1) \
            == ERROR
        fmu.dll.fmi3Reset(fmu.component)
        assert fmu.dll.fmi3SetInt64(fmu.component, vr, 1, (ctypes.c_int64 * 1)(1), 1) == OK
        out = (ctypes.c_int64 * 1)()
        fmu.dll.fmi3EnterInitializationMode(fmu.component, False, 0.0, 0.0, False, 0.0)
        assert fmu.dll.fmi3GetInt64(fmu.component, vr, 1, out, 1) == OK and out[0] == 1
    finally:
        fmu.freeInstance()
        loaded3.close()


def test_fmu_state_serialisation_round_trip_and_garbage(loaded: Loaded3, cs: FMU3Slave) -> None:
    """Serialise after one step, step on, deserialise, restore: the next step gives the
    same outputs as the first time; garbage and a short buffer are errors."""
    _init(cs)
    for name in (v.name for v in loaded.md.modelVariables if v.causality == "input"):
        loaded.put(cs, name, 0.3)
    assert _do_step(cs, 0.0, 0.05) == OK
    outputs = [v.valueReference for v in loaded.md.modelVariables
               if v.causality == "output" and v.type == "Float64"]
    state = cs.getFMUState()
    blob = cs.serializeFMUState(state)
    assert _do_step(cs, 0.05, 0.05) == OK
    first = cs.getFloat64(outputs)
    assert _do_step(cs, 0.1, 0.05) == OK
    restored = cs.deserializeFMUState(blob)
    cs.setFMUState(restored)
    assert _do_step(cs, 0.05, 0.05) == OK
    assert cs.getFloat64(outputs) == first
    cs.freeFMUState(restored)
    cs.freeFMUState(state)
    garbage = (ctypes.c_uint8 * len(blob))(*([7] * len(blob)))
    other = ctypes.c_void_p()
    assert cs.dll.fmi3DeserializeFMUState(cs.component, garbage, len(blob),
                                          ctypes.byref(other)) == ERROR
    assert "not a serialised state" in _last_error(loaded)
    cs.dll.fmi3Reset(cs.component)
    assert cs.dll.fmi3DeserializeFMUState(cs.component, garbage, len(blob) - 1,
                                          ctypes.byref(other)) == ERROR


def test_logging_goes_through_the_fmi3_callback(loaded: Loaded3) -> None:
    """Events are logged when logging is on; errors always; fmi3SetDebugLogging switches
    categories; an unknown token is refused at instantiation (NULL, with a message)."""
    loaded.messages.clear()
    quiet = loaded.slave("quiet", logging_on=False)
    try:
        quiet.dll.fmi3Reset(quiet.component)
        assert not loaded.messages
        assert _do_step(quiet, 0.0, 0.1) == ERROR
        assert len(loaded.errors()) == 1 and "fmi3DoStep" in loaded.errors()[0]
        events = (ctypes.c_char_p * 1)(b"logEvents")
        assert quiet.dll.fmi3SetDebugLogging(quiet.component, True, 1, events) == OK
        quiet.dll.fmi3Reset(quiet.component)
        assert any("fmi3Reset" in m for _, m in loaded.messages)
        # FMI 3.0 messages are plain text: no format-string escapes
        bad = (ctypes.c_char_p * 1)(b"50%#")
        assert quiet.dll.fmi3SetDebugLogging(quiet.component, True, 1, bad) == ERROR
        assert 'unknown log category "50%#"' in _last_error(loaded)
        callback = fmi3LogMessageCallback(loaded.logger)
        instance = quiet.dll.fmi3InstantiateCoSimulation(
            b"x", b"{not-the-token}", b"", False, False, False, False, None, 0, None, callback,
            fmi3IntermediateUpdateCallback())
        assert not instance and "instantiationToken does not match" in loaded.errors()[-1]
    finally:
        quiet.freeInstance()          # (fmpy unloads the library here)


def test_model_exchange_call_sequence_is_checked(loaded: Loaded3) -> None:
    loaded.messages.clear()
    me = loaded.model()
    n = loaded.md.numberOfContinuousStates
    try:
        c = me.component
        assert me.dll.fmi3EnterContinuousTimeMode(c) == ERROR           # instantiated
        me.dll.fmi3Reset(c)
        _init(me)                                                       # event mode
        x = (ctypes.c_double * 8)()
        assert me.dll.fmi3SetContinuousStates(c, x, n) == ERROR
        assert "illegal call in state 'event mode'" in _last_error(loaded)
        me.dll.fmi3Reset(c)
        _init(me)
        flags = [ctypes.c_bool() for _ in range(5)]
        assert me.dll.fmi3UpdateDiscreteStates(c, *map(ctypes.byref, flags), None) == ERROR
        me.dll.fmi3Reset(c)
        _init(me)
        assert me.dll.fmi3EnterStepMode(c) == ERROR
        me.dll.fmi3Reset(c)
        _init(me)
        assert me.dll.fmi3GetContinuousStateDerivatives(c, x, n + 1) == ERROR
        assert f"has {n + 1} elements" in _last_error(loaded)
        me.dll.fmi3Reset(c)
        _init(me)
        count = ctypes.c_size_t(99)
        assert me.dll.fmi3GetNumberOfContinuousStates(c, ctypes.byref(count)) == OK
        assert count.value == n
        # the count the <EventIndicator> elements declare (the Helicopter's two end stops)
        nz = loaded.md.numberOfEventIndicators
        assert nz == (2 if loaded.md.modelName == "Helicopter" else 0)
        assert me.dll.fmi3GetNumberOfEventIndicators(c, ctypes.byref(count)) == OK
        assert count.value == nz
        assert me.dll.fmi3EnterContinuousTimeMode(c) == OK
        z = (ctypes.c_double * 3)()
        assert me.dll.fmi3GetEventIndicators(c, z, nz + 1) == ERROR
        assert f"has {nz + 1} elements" in _last_error(loaded)
        me.dll.fmi3Reset(c)
        _init(me)
        assert me.dll.fmi3EnterContinuousTimeMode(c) == OK
        assert me.dll.fmi3GetEventIndicators(c, z, nz) == OK
        # the indicators are the values of the variables the elements name
        named = [u.variable.valueReference for u in loaded.md.eventIndicators]
        assert list(z)[:nz] == me.getFloat64(named)
        assert me.dll.fmi3SetTime(c, -1.0) == ERROR
        assert "before the start time" in _last_error(loaded)
    finally:
        me.freeInstance()


def test_derivative_references_and_sizes_are_checked(fmus3: dict[str, Path]) -> None:
    loaded3 = load3(fmus3["Helicopter"])
    me = loaded3.model()
    try:
        c = me.component
        _init(me)
        out, inp = loaded3.vr["theta"], loaded3.vr["u1"]
        uk, kn = (ctypes.c_uint32 * 1)(out), (ctypes.c_uint32 * 1)(inp)
        seed, sens = (ctypes.c_double * 2)(1.0, 1.0), (ctypes.c_double * 2)()
        assert me.dll.fmi3GetDirectionalDerivative(c, uk, 1, kn, 1, seed, 1, sens, 1) == OK
        assert me.dll.fmi3GetAdjointDerivative(c, uk, 1, kn, 1, seed, 1, sens, 1) == OK
        assert me.dll.fmi3GetDirectionalDerivative(c, uk, 1, kn, 1, seed, 2, sens, 1) == ERROR
        assert "nSeed = 2" in loaded3.errors()[-1]
        me.dll.fmi3Reset(c)
        _init(me)
        assert me.dll.fmi3GetAdjointDerivative(c, kn, 1, kn, 1, seed, 1, sens, 1) == ERROR
        assert "cannot be an unknown" in loaded3.errors()[-1]
        me.dll.fmi3Reset(c)
        _init(me)
        assert me.dll.fmi3GetAdjointDerivative(c, uk, 1, None, 1, seed, 1, sens, 1) == ERROR
        me.dll.fmi3Reset(c)
        _init(me)
        seed[0] = math.inf
        assert me.dll.fmi3GetAdjointDerivative(c, uk, 1, kn, 1, seed, 1, sens, 1) == ERROR
    finally:
        me.freeInstance()
        loaded3.close()
