"""The framework's FMI 3.0 test FMUs (tests/fmus/fmi3/: Types3, Bounce3, Sampler3), built on
the project's C framework from FMI 3.0-only interface tables: fmpy finds nothing to report
in them, and they behave as their tables say, to the value, seen through fmpy.

Types3: every FMI 3.0 type in and out, a String and a Binary parameter, an Enumeration, a
fixed-size array and one sized by a structural parameter. Bounce3: event mode with time
events and a state event, early return, termination at a parameterised time, discards.
Sampler3: a periodic input clock with a clocked input and output, an output clock with a
clocked output."""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterator
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3IntervalQualifier, fmi3ValueReference
from fmpy.validation import validate_fmu
from support import Loaded3, assert_clean_under_sanitizers, load3

from helirig.fmubuild.compiler import BuildError
from helirig.fmubuild.pipeline import (
    TEST_FMUS3_DIR,
    available_models,
    build_fmu,
    build_test_fmus3,
    fmi3_test_fmu_names,
)

NAMES = ("Bounce3", "Sampler3", "Types3")
FMI3_DISCARD, FMI3_ERROR = 2, 3
INTERVAL_CHANGED = 2   # fmi3IntervalChanged


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_test_fmus3(tmp_path_factory.mktemp("fmi3_test_fmus"))


@pytest.fixture()
def types3(fmus: dict[str, Path]) -> Iterator[Loaded3]:
    loaded = load3(fmus["Types3"])
    yield loaded
    loaded.close()


@pytest.fixture()
def bounce3(fmus: dict[str, Path]) -> Iterator[Loaded3]:
    loaded = load3(fmus["Bounce3"])
    yield loaded
    loaded.close()


@pytest.fixture()
def sampler3(fmus: dict[str, Path]) -> Iterator[Loaded3]:
    loaded = load3(fmus["Sampler3"])
    yield loaded
    loaded.close()


def _ignore(*args: object) -> None:
    """fmpy.simulate_fmu's logger (its default goes through fmpy's shared logger proxy)."""


# ---- the builds -------------------------------------------------------------------------


def test_the_test_fmus_are_built_only_on_request() -> None:
    assert tuple(fmi3_test_fmu_names()) == NAMES
    assert set(NAMES).isdisjoint(available_models())   # python build_fmu.py builds products


def test_an_fmi3_only_table_refuses_an_fmi2_build(tmp_path: Path) -> None:
    with pytest.raises(BuildError, match=r"FMI 3\.0-only"):
        build_fmu("Types3", tmp_path, interface_dir=TEST_FMUS3_DIR, fmi_version=2)


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_finds_nothing(fmus: dict[str, Path], name: str) -> None:
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_co_simulation_only_with_event_mode(fmus: dict[str, Path], name: str) -> None:
    md = fmpy.read_model_description(str(fmus[name]))
    assert md.fmiVersion == "3.0" and md.modelExchange is None
    assert md.coSimulation.hasEventMode and md.coSimulation.mightReturnEarlyFromDoStep


@pytest.mark.skipif(shutil.which("nm") is None, reason="needs nm (binutils)")
@pytest.mark.parametrize("name", NAMES)
def test_only_the_fmi3_api_is_exported(fmus: dict[str, Path], name: str,
                                       tmp_path: Path) -> None:
    with zipfile.ZipFile(fmus[name]) as z:
        library = tmp_path / f"{name}.so"
        library.write_bytes(z.read(f"binaries/x86_64-linux/{name}.so"))
    out = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True,
                         text=True, check=True).stdout
    symbols = [line.split()[-1] for line in out.splitlines() if line.strip()]
    assert symbols and all(s.startswith("fmi3") for s in symbols), symbols
    assert {"fmi3GetClock", "fmi3SetBinary", "fmi3EnterConfigurationMode"} <= set(symbols)


# ---- Types3: every type, arrays, a structural parameter ---------------------------------

INTEGERS = {  # name -> (type, start, setter/getter suffix)
    "i8": ("Int8", -8), "u8": ("UInt8", 200), "i16": ("Int16", -300),
    "u16": ("UInt16", 60000), "i32": ("Int32", -70000), "u32": ("UInt32", 4000000000),
    "i64": ("Int64", -5000000000), "u64": ("UInt64", 10000000000),
}
RANGES = {"Int8": 8, "UInt8": 8, "Int16": 16, "UInt16": 16, "Int32": 32, "UInt32": 32,
          "Int64": 64, "UInt64": 64}


def _plus_one(kind: str, value: int) -> int:
    """value + 1 modulo the type's range."""
    bits = RANGES[kind]
    out = (value + 1) % 2**bits
    return out - 2**bits if kind.startswith("Int") and out >= 2**(bits - 1) else out


def _get(fmu: FMU3Slave, kind: str, vr: int, n: int = 1) -> list:
    return getattr(fmu, f"get{kind}")([vr], nValues=n)


def _set(fmu: FMU3Slave, kind: str, vr: int, values: list) -> None:
    getattr(fmu, f"set{kind}")([vr], values)


def _started(loaded: Loaded3, event_mode: bool = False, early_return: bool = False,
             **structural: int) -> FMU3Slave:
    fmu = loaded.slave(event_mode=event_mode, early_return=early_return)
    if structural:
        fmu.enterConfigurationMode()
        for name, value in structural.items():
            fmu.setUInt64([loaded.vr[name]], [value])
        fmu.exitConfigurationMode()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    return fmu


def test_types3_outputs_of_the_start_values(types3: Loaded3) -> None:
    fmu = _started(types3)
    vr = types3.vr
    assert fmu.getFloat32([vr["f32_out"]]) == [2.5]
    assert fmu.getFloat64([vr["f64_out"]]) == [3.25]
    for short, (kind, start) in INTEGERS.items():
        assert _get(fmu, kind, vr[f"{short}_out"]) == [start + 1], short
    assert fmu.getBoolean([vr["bool_out"]]) == [True]
    assert fmu.getInt64([vr["enum_in"], vr["enum_out"]]) == [0, 1]   # red -> green
    assert fmu.getString([vr["label"]]) == ["hello"]
    assert fmu.getBinary([vr["blob"]]) == [b"\x01\x02\xff"]
    assert fmu.getUInt32([vr["label_length"], vr["blob_size"], vr["blob_sum"]]) == [5, 3, 258]
    assert fmu.getFloat64([vr["y_fixed"]], nValues=3) == [2.0, 4.0, 6.0]
    assert fmu.getFloat64([vr["y_n"]], nValues=3) == [2.0, 2.0, 2.0]
    assert fmu.getFloat64([vr["y_n_sum"]]) == [6.0]
    assert fmu.getFloat64([0]) == [0.0]                                  # time
    fmu.terminate()
    fmu.freeInstance()
    assert types3.errors() == []


@pytest.mark.parametrize("edge", ["max", "min"])
def test_types3_every_integer_type_wraps_at_its_range(types3: Loaded3, edge: str) -> None:
    fmu = _started(types3)
    for short, (kind, _) in INTEGERS.items():
        bits = RANGES[kind]
        lo, hi = (-2**(bits - 1), 2**(bits - 1) - 1) if kind.startswith("Int") else (0, 2**bits - 1)
        value = hi if edge == "max" else lo
        _set(fmu, kind, types3.vr[f"{short}_in"], [value])
        assert _get(fmu, kind, types3.vr[f"{short}_in"]) == [value], short
        assert _get(fmu, kind, types3.vr[f"{short}_out"]) == [_plus_one(kind, value)], short
    fmu.freeInstance()
    assert types3.errors() == []


def test_types3_float_bool_enum_string_binary_in_step_mode(types3: Loaded3) -> None:
    fmu = _started(types3)
    vr = types3.vr
    fmu.doStep(0.0, 0.1)
    fmu.setFloat32([vr["f32_in"]], [0.1])
    expected = np.float32(np.float32(0.1) + np.float32(1.0))
    assert fmu.getFloat32([vr["f32_out"]]) == [pytest.approx(float(expected), abs=0.0)]
    fmu.setFloat64([vr["f64_in"]], [-1e300])
    assert fmu.getFloat64([vr["f64_out"]]) == [-1e300 + 1.0]
    fmu.setBoolean([vr["bool_in"]], [True])
    assert fmu.getBoolean([vr["bool_out"]]) == [False]
    fmu.setInt64([vr["enum_in"]], [2])                                  # blue -> red
    assert fmu.getInt64([vr["enum_out"]]) == [0]
    fmu.setString([vr["label"]], ["a longer label"])                   # tunable parameters
    fmu.setBinary([vr["blob"]], [bytes(range(200, 210))])
    assert fmu.getString([vr["label"]]) == ["a longer label"]
    assert fmu.getBinary([vr["blob"]]) == [bytes(range(200, 210))]
    assert fmu.getUInt32([vr["label_length"], vr["blob_size"], vr["blob_sum"]]) == \
        [14, 10, sum(range(200, 210))]
    fmu.setBinary([vr["blob"]], [b""])
    assert fmu.getUInt32([vr["blob_size"], vr["blob_sum"]]) == [0, 0]
    fmu.doStep(0.1, 0.1)
    assert fmu.getFloat64([0]) == [pytest.approx(0.2, abs=1e-15)]
    fmu.freeInstance()
    assert types3.errors() == []


@pytest.mark.parametrize(("kind", "name", "value", "why"), [
    ("Int64", "enum_in", 3, "not an item"),
    ("UInt64", "n", 9, "outside its range"),
    ("String", "label", "x" * 256, "more than"),
    ("Int32", "enum_in", 1, "an Enumeration variable"),
    ("Int64", "i32_in", 1, "is i32_in, a Integer variable"),
    ("Float64", "y_fixed", 1.0, "nValues"),
])
def test_types3_refuses_what_its_table_does_not_allow(types3: Loaded3, kind: str, name: str,
                                                      value: object, why: str) -> None:
    fmu = types3.slave()
    with pytest.raises(FMICallException) as info:
        _set(fmu, kind, types3.vr[name], [value])
    assert info.value.status == FMI3_ERROR
    assert any(why in m for m in types3.errors()), types3.errors()
    fmu.freeInstance()


def test_types3_fixed_array_follows_gain(types3: Loaded3) -> None:
    fmu = _started(types3)
    vr = types3.vr
    fmu.setFloat64([vr["u_fixed"]], [0.5, -1.0, 4.0])
    fmu.setFloat64([vr["gain"]], [-3.0])
    assert fmu.getFloat64([vr["y_fixed"]], nValues=3) == [-1.5, 3.0, -12.0]
    # several variables in one call: the values one after the other
    assert fmu.getFloat64([vr["gain"], vr["y_fixed"], 0], nValues=5) == [-3.0, -1.5, 3.0, -12.0,
                                                                           0.0]
    fmu.freeInstance()


@pytest.mark.parametrize("n", [1, 5, 8])
def test_types3_structural_parameter_sizes_the_arrays(types3: Loaded3, n: int) -> None:
    fmu = _started(types3, n=n)
    vr = types3.vr
    assert fmu.getUInt64([vr["n"]]) == [n]
    assert fmu.getFloat64([vr["u_n"]], nValues=n) == [1.0] * n
    u = [float(k + 1) for k in range(n)]
    fmu.setFloat64([vr["u_n"]], u)
    assert fmu.getFloat64([vr["y_n"]], nValues=n) == [2.0 * x for x in u]
    assert fmu.getFloat64([vr["y_n_sum"]]) == [2.0 * sum(u)]
    # the n x 2 matrix, row-major: mat[i][j] = gain * u_n[i] * (j + 1)
    assert fmu.getFloat64([vr["mat"]], nValues=2 * n) == [
        2.0 * x * (j + 1) for x in u for j in range(2)]
    with pytest.raises(FMICallException):                 # the wrong size for n elements
        fmu.setFloat64([vr["u_n"]], [1.0] * (n + 1))
    fmu.freeInstance()


def test_types3_structural_parameter_is_set_before_initialisation_only(types3: Loaded3) -> None:
    fmu = types3.slave()
    fmu.setUInt64([types3.vr["n"]], [4])            # instantiated: allowed (as fmpy does)
    fmu.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException):
        fmu.setUInt64([types3.vr["n"]], [5])
    assert any("structural parameter" in m for m in types3.errors())
    fmu.freeInstance()


def test_types3_configuration_mode_sets_only_structural_parameters(types3: Loaded3) -> None:
    fmu = types3.slave()
    fmu.enterConfigurationMode()
    with pytest.raises(FMICallException):
        fmu.setFloat64([types3.vr["gain"]], [1.0])
    assert any("configuration mode sets structural parameters only" in m
               for m in types3.errors())
    fmu.freeInstance()


def test_types3_model_description_declares_the_arrays_and_types(types3: Loaded3) -> None:
    md = types3.md
    by_name = {v.name: v for v in md.modelVariables}
    assert [by_name[f"{s}_in"].type for s in INTEGERS] == [k for k, _ in INTEGERS.values()]
    assert by_name["f32_in"].type == "Float32" and by_name["label"].type == "String"
    assert by_name["blob"].type == "Binary" and by_name["enum_in"].type == "Enumeration"
    assert [i.name for i in by_name["enum_in"].declaredType.items] == ["red", "green", "blue"]
    assert by_name["u_fixed"].shape == (3,) and by_name["u_fixed"].dimensions[0].start == 3
    n = by_name["n"]
    assert n.causality == "structuralParameter" and n.variability == "fixed" and n.type == "UInt64"
    for name in ("u_n", "y_n"):
        assert by_name[name].dimensions[0].valueReference == n.valueReference
        assert by_name[name].shape == (3,)
    mat = by_name["mat"]
    assert mat.dimensions[0].valueReference == n.valueReference
    assert mat.dimensions[1].start == 2 and mat.shape == (3, 2)
    assert by_name["label"].start == "hello"


def test_types3_fmu_state_keeps_strings_binaries_and_arrays(types3: Loaded3) -> None:
    fmu = _started(types3, n=4)
    vr = types3.vr
    state = fmu.getFMUState()
    serialized = fmu.serializeFMUState(state)
    fmu.setString([vr["label"]], ["changed"])
    fmu.setBinary([vr["blob"]], [b"\x00"])
    fmu.setFloat64([vr["u_n"]], [9.0] * 4)
    fmu.setFMUState(fmu.deserializeFMUState(serialized))
    assert fmu.getString([vr["label"]]) == ["hello"]
    assert fmu.getBinary([vr["blob"]]) == [b"\x01\x02\xff"]
    assert fmu.getFloat64([vr["y_n"]], nValues=4) == [2.0] * 4
    fmu.freeFMUState(state)
    fmu.freeInstance()
    assert types3.errors() == []


def test_types3_through_fmpy_simulate(fmus: dict[str, Path]) -> None:
    result = fmpy.simulate_fmu(str(fmus["Types3"]), stop_time=0.2, output_interval=0.1,
                               logger=_ignore,
                               start_values={"u8_in": 255, "i16_in": 5, "enum_in": 2,
                                             "bool_in": True, "label": "xyz", "gain": 3.0})
    last = result[-1]
    assert last["time"] == pytest.approx(0.2)
    assert (last["u8_out"], last["i16_out"], last["enum_out"], last["bool_out"]) == (0, 6, 0, False)
    assert last["label_length"] == 3 and last["u64_out"] == 10000000001
    assert list(last["y_fixed"]) == [3.0, 6.0, 9.0] and list(last["y_n"]) == [3.0, 3.0, 3.0]
    assert last["mat"].tolist() == [[3.0, 6.0]] * 3


# ---- Bounce3: time and state events, early return, termination, discards ----------------

RESETS = (0.33, 0.66, 0.99)        # threshold 0.33 at rate 1: x reaches it every 0.33 s
TICKS = (0.25, 0.5, 0.75)          # period 0.25, before t_end = 0.9


def _bounce(loaded: Loaded3, event_mode: bool, early_return: bool, **values: float) -> FMU3Slave:
    fmu = loaded.slave(event_mode=event_mode, early_return=early_return)
    values = {"threshold": 0.33, **values}
    fmu.enterInitializationMode(startTime=0.0)
    for name, value in values.items():
        fmu.setFloat64([loaded.vr[name]], [value])
    fmu.exitInitializationMode()
    return fmu


def _run_with_events(loaded: Loaded3, fmu: FMU3Slave, h: float,
                     stop: float = 2.0) -> list[tuple[float, bool, bool]]:
    """Steps of h (each from where the last one ended), event mode whenever asked; the
    (time, earlyReturn, eventHandlingNeeded) of every step until the FMU asks to terminate."""
    vr = loaded.vr
    start = fmu.updateDiscreteStates()
    assert start[4] and start[5] == pytest.approx(0.25)              # next time event
    fmu.enterStepMode()
    t, steps = 0.0, []
    while t < stop:
        event, terminate, early, t = fmu.doStep(t, min(h, stop - t))
        steps.append((round(t, 12), early, event))
        assert not terminate
        if event:
            fmu.enterEventMode()
            _, terminate, _, _, _, _ = fmu.updateDiscreteStates()
            if terminate:
                break
            fmu.enterStepMode()
    assert fmu.getFloat64([0]) == [pytest.approx(t, abs=1e-15)]
    assert fmu.getFloat64([vr["t_reset"], vr["t_tick"]]) == [pytest.approx(0.66),
                                                            pytest.approx(0.75)]
    return steps


def test_bounce3_returns_early_at_time_and_state_events(bounce3: Loaded3) -> None:
    fmu = _bounce(bounce3, event_mode=True, early_return=True)
    steps = _run_with_events(bounce3, fmu, 0.1)
    assert steps == [
        (0.1, False, False), (0.2, False, False), (0.25, True, True),   # tick
        (0.33, True, True),                                              # reset (state event)
        (0.43, False, False), (0.5, True, True), (0.6, False, False),
        (0.66, True, True), (0.75, True, True), (0.85, False, False),
        (0.9, True, True),                                               # t_end: terminate
    ]
    vr = bounce3.vr
    assert fmu.getInt32([vr["resets"], vr["ticks"]]) == [2, 3]
    assert fmu.getFloat64([vr["x"]]) == [pytest.approx(0.9 - 0.66, abs=1e-12)]
    fmu.terminate()
    fmu.freeInstance()
    assert bounce3.errors() == []


def test_bounce3_without_early_return_handles_events_inside_the_steps(bounce3: Loaded3) -> None:
    fmu = _bounce(bounce3, event_mode=True, early_return=False)
    steps = _run_with_events(bounce3, fmu, 0.1)
    # every step ends on the grid; those that passed or reached a time event ask for event
    # mode (the tick counted inside the step), the resets happen inside the steps
    assert [t for t, _, _ in steps] == [round(0.1 * k, 12) for k in range(1, 10)]
    assert [event for _, _, event in steps] == [False, False, True, False, True, False, False,
                                                True, True]
    assert not any(early for _, early, _ in steps)
    vr = bounce3.vr
    assert fmu.getInt32([vr["resets"], vr["ticks"]]) == [2, 3]
    assert fmu.getFloat64([vr["x"]]) == [pytest.approx(0.9 - 0.66, abs=1e-12)]
    fmu.freeInstance()
    assert bounce3.errors() == []


def test_bounce3_without_event_mode_terminates_in_the_step_reaching_t_end(
        bounce3: Loaded3) -> None:
    fmu = _bounce(bounce3, event_mode=False, early_return=False)
    vr, t = bounce3.vr, 0.0
    for _ in range(100):
        event, terminate, early, t = fmu.doStep(t, 0.05)
        assert not event and not early
        if terminate:
            break
    assert t == pytest.approx(0.9)
    assert fmu.getInt32([vr["resets"], vr["ticks"]]) == [2, 3]
    assert fmu.getFloat64([vr["t_reset"], vr["t_tick"], vr["x"]]) == [
        pytest.approx(0.66), pytest.approx(0.75), pytest.approx(0.24, abs=1e-12)]
    event, terminate, early, last = fmu.doStep(t, 0.05)    # no further step (fmi3Warning)
    assert terminate and last == pytest.approx(0.9)
    assert fmu.getFloat64([0]) == [pytest.approx(0.9)]
    fmu.terminate()
    fmu.freeInstance()


def test_bounce3_t_end_is_a_parameter(bounce3: Loaded3) -> None:
    fmu = _bounce(bounce3, event_mode=True, early_return=True, t_end=0.4)
    fmu.updateDiscreteStates()
    fmu.enterStepMode()
    t, ended = 0.0, None
    while ended is None:
        event, _, _, t = fmu.doStep(t, 0.3)
        if event:
            fmu.enterEventMode()
            if fmu.updateDiscreteStates()[1]:
                ended = t
            else:
                fmu.enterStepMode()
    assert ended == pytest.approx(0.4)
    fmu.freeInstance()


def test_bounce3_discards_a_long_step_across_t_discard_then_takes_shorter_ones(
        bounce3: Loaded3) -> None:
    fmu = _bounce(bounce3, event_mode=False, early_return=False, t_discard=0.5, h_max=0.01,
                  t_end=10.0)
    vr = bounce3.vr
    fmu.doStep(0.0, 0.4)
    state = fmu.getFMUState()
    with pytest.raises(FMICallException) as info:
        fmu.doStep(0.4, 0.2)
    assert info.value.status == FMI3_DISCARD
    assert any("crosses t_discard" in m for s, m in bounce3.messages if s == FMI3_DISCARD)
    assert fmu.getFloat64([0, vr["x"]]) == [pytest.approx(0.4), pytest.approx(0.4 - 0.33)]
    fmu.setFMUState(state)                                 # the master's retry
    fmu.doStep(0.4, 0.1)                                   # up to t_discard: not across it
    fmu.doStep(0.5, 0.01)                                  # across it, short enough
    fmu.doStep(0.51, 0.09)                                 # past it: any length
    assert fmu.getFloat64([0, vr["x"]]) == [pytest.approx(0.6), pytest.approx(0.6 - 0.33)]
    fmu.freeFMUState(state)
    fmu.freeInstance()
    assert bounce3.errors() == []


def test_bounce3_through_fmpy_simulate(fmus: dict[str, Path]) -> None:
    plain = fmpy.simulate_fmu(str(fmus["Bounce3"]), stop_time=2.0, output_interval=0.05,
                              start_values={"threshold": 0.33}, logger=_ignore,
                              output=["x", "resets", "ticks"])
    assert plain["time"][-1] == pytest.approx(0.9)
    assert (plain["resets"][-1], plain["ticks"][-1]) == (2, 3)
    events = fmpy.simulate_fmu(str(fmus["Bounce3"]), stop_time=2.0, output_interval=0.1,
                               start_values={"threshold": 0.33}, logger=_ignore,
                               use_event_mode=True, early_return_allowed=True,
                               output=["x", "resets", "ticks"])
    times = [round(float(t), 12) for t in events["time"]]
    for t in (*TICKS, *RESETS[:2], 0.9):
        assert t in times, t                                 # sampled at every event
    at = times.index(0.33)
    assert events["x"][at] == pytest.approx(0.33) and events["x"][at + 1] == 0.0


# ---- Sampler3: an input periodic clock and an output clock ------------------------------


def _interval(fmu: FMU3Slave, vr: int) -> tuple[float, int]:
    intervals, qualifiers = (fmi3Float64 * 1)(), (fmi3IntervalQualifier * 1)()
    fmu.getIntervalDecimal((fmi3ValueReference * 1)(vr), intervals, qualifiers)
    return intervals[0], int(qualifiers[0])


def test_sampler3_declares_its_clocks(sampler3: Loaded3) -> None:
    by_name = {v.name: v for v in sampler3.md.modelVariables}
    in_clock, out_clock = by_name["in_clock"], by_name["out_clock"]
    assert (in_clock.type, in_clock.causality, in_clock.intervalVariability) == \
        ("Clock", "input", "constant")
    with zipfile.ZipFile(sampler3.path) as z:
        xml = ET.fromstring(z.read("modelDescription.xml"))
    clock = xml.find("ModelVariables/Clock[@name='in_clock']")
    assert clock is not None and clock.get("intervalDecimal") == "0.1"
    assert (out_clock.type, out_clock.causality, out_clock.intervalVariability) == \
        ("Clock", "output", "triggered")
    assert [c.name for c in by_name["u_c"].clocks] == ["in_clock"]
    assert [c.name for c in by_name["y_c"].clocks] == ["in_clock"]
    assert [c.name for c in by_name["z_c"].clocks] == ["out_clock"]


def test_sampler3_clock_ticks(sampler3: Loaded3) -> None:
    """Steps of 0.05 s; in_clock ticks every 0.1 s from 0 with u_c = k + 0.5 at tick k,
    out_clock every 0.25 s from 0.25."""
    vr = sampler3.vr
    fmu = sampler3.slave(event_mode=True, early_return=True)
    fmu.enterInitializationMode(startTime=0.0)
    assert _interval(fmu, vr["in_clock"]) == (0.1, INTERVAL_CHANGED)
    fmu.exitInitializationMode()
    seen: list[tuple[float, bool, int, float, int]] = []

    def event(t: float) -> None:
        k = round(t / 0.1)
        if abs(t - 0.1 * k) < 1e-9:                     # an in_clock tick
            fmu.setClock([vr["in_clock"]], [True])
            fmu.setFloat64([vr["u_c"]], [k + 0.5])
        out = fmu.getClock([vr["out_clock"]])[0]
        assert fmu.getClock([vr["out_clock"]]) == [False]   # reported once
        _, _, _, _, defined, next_time = fmu.updateDiscreteStates()
        assert defined and next_time == pytest.approx(0.25 * (int(t / 0.25 + 1e-9) + 1))
        seen.append((round(t, 12), out, fmu.getInt32([vr["in_ticks"]])[0],
                     fmu.getFloat64([vr["y_c"]])[0], fmu.getInt32([vr["z_c"]])[0]))

    event(0.0)
    fmu.enterStepMode()
    t = 0.0
    while t < 0.6 - 1e-9:
        need, _, _, t = fmu.doStep(t, 0.05)
        if need or abs(t / 0.1 - round(t / 0.1)) < 1e-9:
            fmu.enterEventMode()
            event(t)
            fmu.enterStepMode()
    assert seen == [
        (0.0, False, 1, 1.0, 0), (0.1, False, 2, 3.0, 0), (0.2, False, 3, 5.0, 0),
        (0.25, True, 3, 5.0, 3),                   # out_clock: z_c = in_ticks
        (0.3, False, 4, 7.0, 3), (0.4, False, 5, 9.0, 3),
        (0.5, True, 6, 11.0, 6),                   # both clocks: z_c after the in tick
        (0.6, False, 7, 13.0, 6),
    ]
    assert fmu.getFloat64([vr["in_sum"]]) == [sum(k + 0.5 for k in range(7))]
    assert fmu.getInt32([vr["out_ticks"]]) == [2]
    fmu.terminate()
    fmu.freeInstance()
    assert sampler3.errors() == []


def test_sampler3_clocked_input_needs_its_active_clock(sampler3: Loaded3) -> None:
    fmu = sampler3.slave(event_mode=True)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setFloat64([sampler3.vr["u_c"]], [1.0])       # in event mode, clock inactive
    assert any("its clock is not active" in m for m in sampler3.errors())
    fmu.freeInstance()


def test_sampler3_input_clock_is_set_in_event_mode_only(sampler3: Loaded3) -> None:
    fmu = sampler3.slave(event_mode=True)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.updateDiscreteStates()
    fmu.enterStepMode()
    with pytest.raises(FMICallException):
        fmu.setClock([sampler3.vr["in_clock"]], [True])
    fmu.freeInstance()


def test_sampler3_output_clock_is_not_settable(sampler3: Loaded3) -> None:
    fmu = sampler3.slave(event_mode=True)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setClock([sampler3.vr["out_clock"]], [True])
    with pytest.raises(FMICallException):
        _interval(fmu, sampler3.vr["out_clock"])            # triggered: no interval
    fmu.freeInstance()


def test_sampler3_without_the_importer_driving_clocks(fmus: dict[str, Path]) -> None:
    result = fmpy.simulate_fmu(str(fmus["Sampler3"]), stop_time=1.0, output_interval=0.05,
                               logger=_ignore, use_event_mode=True)
    assert result["out_ticks"][-1] == 4 and result["in_ticks"][-1] == 0


# ---- sanitizers -------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux") or shutil.which("cc") is None,
                    reason="needs a Linux C compiler with the sanitizer runtimes")
@pytest.mark.parametrize("name", NAMES)
def test_clean_under_address_and_undefined_behaviour_sanitizers(
        fmus: dict[str, Path], name: str, tmp_path: Path) -> None:
    """The test FMU's own sources plus tests/c/fmu3_test_fmus_driver.c (a normal event-mode
    run, 200000 random calls of every accessor, clocks, configuration mode, steps and FMU
    states over a plain and an event-mode instance) under ASan + UBSan."""
    subprocess.run(["unzip", "-q", str(fmus[name]), "sources/*", "-d", str(tmp_path)],
                   check=True)
    assert_clean_under_sanitizers(tmp_path / "sources", tmp_path, ("1", "2"),
                                  "fmu3_test_fmus_driver.c")
