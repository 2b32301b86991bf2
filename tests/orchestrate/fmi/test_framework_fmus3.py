"""orchestrate's FMI 3.0 import on the framework's own FMI 3.0 test FMUs (tests/fmus/fmi3/:
Types3, Bounce3, Sampler3, built once a session by the fixture fw3 of conftest.py;
docs/fmi3.md, "The framework's FMI 3.0 test FMUs"), each run against hand-computed values
and, where the generated C loop applies, with the C and the Python loop writing
byte-identical CSVs.
fmpy.simulate_fmu on the same FMUs: test_framework_fmus3_fmpy.py."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from orchestrate import UserError, run_scenario, scenario_from_dict
from orchestrate.fmi.description import read_model
from orchestrate.run.recorder import read_csv

TOL = 1e-9


def _run(data: dict[str, Any], tmp: Path, name: str, loop: str) -> Any:
    output = {**data.get("output", {}), "dir": str(tmp / f"{name}_{loop}"), "plot": False}
    return run_scenario(scenario_from_dict({**data, "output": output}, base_dir=tmp), loop=loop)


def _both(data: dict[str, Any], tmp: Path, name: str, c_loop: bool = True) -> Any:
    """The run asked for the C loop and for the Python loop: byte-identical CSVs; the C
    loop ran when c_loop (otherwise the clock loop, in Python, for both)."""
    c, py = _run(data, tmp, name, "c"), _run(data, tmp, name, "python")
    assert c.loop == ("c" if c_loop else "python") and py.loop == "python"
    assert c.csv.read_bytes() == py.csv.read_bytes()
    return c


def _text(result: Any) -> dict[str, list[str]]:
    """The CSV's columns as written (exact decimal digits of the wide integers)."""
    with result.csv.open(newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[i] for r in rows[1:]] for i, name in enumerate(rows[0])}


# ---- Types3: every scalar type, String and Binary, arrays ---------------------------------

def _types(fmu: Path, **fmu_keys: Any) -> dict[str, Any]:
    return {"fmus": {"t": {"path": str(fmu), **fmu_keys}},
            "experiment": {"stop": 0.2, "step": 0.1}, "output": {"record": ["t.*"]}}


def test_types3_every_scalar_type_set_and_recorded_exactly(fw3, tmp_path):
    """Start values at the ends of each type's range: outputs = input + 1 modulo the type's
    width (Int8 127 -> -128, ..., UInt64 2^64 - 2 -> 2^64 - 1), Float32 rounded as the FMU
    computes it in float, Boolean negated, the Enumeration given by item name (blue -> red)."""
    start = {"f32_in": 0.1, "f64_in": 2.5, "i8_in": 127, "u8_in": 255, "i16_in": 32767,
             "u16_in": 65535, "i32_in": 2147483647, "u32_in": 4294967294,
             "i64_in": -9223372036854775808, "u64_in": 18446744073709551614,
             "bool_in": True, "enum_in": "blue"}
    result = _both(_types(fw3["Types3"], start=start), tmp_path, "scalars")
    cols = _text(result)
    expected = {"i8": ("127", "-128"), "u8": ("255", "0"), "i16": ("32767", "-32768"),
                "u16": ("65535", "0"), "i32": ("2147483647", "-2147483648"),
                "u32": ("4294967294", "4294967295"),
                "i64": ("-9223372036854775808", "-9223372036854775807"),
                "u64": ("18446744073709551614", "18446744073709551615"),
                "enum": ("2", "0")}
    for name, (given, out) in expected.items():
        assert set(cols[f"t.{name}_in"]) == {given}, name
        assert set(cols[f"t.{name}_out"]) == {out}, name
    data = read_csv(result.csv)
    f32 = np.float32(0.1)
    assert set(data["t.f32_in"]) == {float(f32)}
    assert set(data["t.f32_out"]) == {float(f32 + np.float32(1.0))}   # float arithmetic
    assert set(data["t.f64_out"]) == {3.5}
    assert set(data["t.bool_in"]) == {1} and set(data["t.bool_out"]) == {0}


def test_types3_wide_and_narrow_inputs_stimulated_exactly(fw3, tmp_path):
    """Step stimuli at 0.1 s into the extremes: the outputs wrap exactly (UInt64 2^64 - 1 ->
    0, Int64 2^63 - 1 -> -2^63, UInt32 2^32 - 1 -> 0, UInt8 255 -> 0). A row's inputs are
    those set at its time, its outputs those got after the step to it (one row later); a
    Float32 input is recorded as the FMU gets it, rounded to float, in the last row too."""
    data = _types(fw3["Types3"])
    data["stimuli"] = {
        "t.u64_in": {"type": "step", "time": 0.1, "after": 18446744073709551615},
        "t.i64_in": {"type": "step", "time": 0.1, "after": 9223372036854775807},
        "t.u32_in": {"type": "step", "time": 0.1, "after": 4294967295},
        "t.u8_in": {"type": "step", "time": 0.1, "after": 255},
        "t.f32_in": {"type": "step", "time": 0.1, "after": 0.3}}
    cols = _text(_both(data, tmp_path, "stimulated"))
    assert cols["t.u64_in"] == ["0", "18446744073709551615", "18446744073709551615"]
    assert cols["t.u64_out"] == ["1", "1", "0"]
    assert cols["t.i64_in"] == ["0", "9223372036854775807", "9223372036854775807"]
    assert cols["t.i64_out"] == ["1", "1", "-9223372036854775808"]
    assert cols["t.u32_out"] == ["1", "1", "0"] and cols["t.u8_out"] == ["1", "1", "0"]
    f32 = np.float32(0.3)
    assert [float(v) for v in cols["t.f32_in"]] == [0.0, float(f32), float(f32)]
    assert [float(v) for v in cols["t.f32_out"]] == [1.0, 1.0, float(f32 + np.float32(1.0))]


def test_types3_string_binary_and_arrays(fw3, tmp_path):
    """label and blob set as parameters (label_length, blob_size, blob_sum prove it); the
    fixed array from a list, the n-sized one (n = 3, its start value) element by element:
    columns y_n[1] ... y_n[3] and mat[i,j] (row-major, from 1), mat[i,j] = gain u_n[i] j."""
    data = _types(fw3["Types3"], parameters={"label": "abcd", "blob": {"hex": "0102ff10"},
                                             "gain": 3.0},
                  start={"u_fixed": [1.5, -2.0, 4.0]})
    data["stimuli"] = {f"t.u_n[{i}]": {"type": "step", "time": 0.1, "after": float(i)}
                       for i in (1, 2, 3)}
    result = _both(data, tmp_path, "arrays")
    rows = read_csv(result.csv)
    names = rows.dtype.names
    assert "t.y_n[3]" in names and "t.y_n[4]" not in names and "t.mat[3,2]" in names
    assert set(rows["t.label_length"]) == {4}
    assert set(rows["t.blob_size"]) == {4} and set(rows["t.blob_sum"]) == {1 + 2 + 255 + 16}
    for i, y in enumerate((4.5, -6.0, 12.0), start=1):
        assert set(rows[f"t.y_fixed[{i}]"]) == {y}
    assert [list(rows[f"t.u_n[{i}]"]) for i in (1, 2, 3)] == [[0.0, i, i] for i in (1, 2, 3)]
    # the outputs got after the step from the previous row (row 0: after the initialisation)
    for k, u_n in enumerate(([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 2.0, 3.0])):
        for i in (1, 2, 3):
            assert rows[f"t.y_n[{i}]"][k] == 3.0 * u_n[i - 1]
            for j in (1, 2):
                assert rows[f"t.mat[{i},{j}]"][k] == 3.0 * u_n[i - 1] * j
        assert rows["t.y_n_sum"][k] == 3.0 * sum(u_n)


def test_types3_structural_parameter_sizes_the_arrays(fw3, tmp_path):
    """n = 5 (a structural parameter, set in Configuration Mode): u_n, y_n and mat have 5
    elements, columns y_n[1] ... y_n[5] and mat[1,1] ... mat[5,2]; u_n set from a list of
    5, two elements stimulated; y_n = gain u_n, mat[i,j] = gain u_n[i] j."""
    assert read_model(fw3["Types3"]).structural == frozenset({"n"})
    data = _types(fw3["Types3"], parameters={"n": 5, "gain": 3.0},
                  start={"u_n": [1.0, 2.0, 3.0, 4.0, 5.0]})
    data["stimuli"] = {"t.u_n[2]": {"type": "constant", "value": -1.0},
                       "t.u_n[5]": {"type": "constant", "value": 0.5}}
    data["stimuli"].update({f"t.u_n[{i}]": {"type": "constant", "value": float(i)}
                            for i in (1, 3, 4)})   # an array input is set as a whole
    rows = read_csv(_both(data, tmp_path, "n5").csv)
    names = rows.dtype.names
    assert [n for n in names if n.startswith("t.y_n[")] == [f"t.y_n[{i}]" for i in range(1, 6)]
    assert [n for n in names if n.startswith("t.mat[")] == [
        f"t.mat[{i},{j}]" for i in range(1, 6) for j in (1, 2)]
    u_n = [1.0, -1.0, 3.0, 4.0, 0.5]
    assert set(rows["t.n"]) == {5}
    for i in range(1, 6):
        assert set(rows[f"t.y_n[{i}]"]) == {3.0 * u_n[i - 1]}
        for j in (1, 2):
            assert set(rows[f"t.mat[{i},{j}]"]) == {3.0 * u_n[i - 1] * j}
    assert set(rows["t.y_n_sum"]) == {3.0 * sum(u_n)}


@pytest.mark.parametrize(("section", "value", "message"), [
    ("parameters", 9, r"t\.n = 9 is outside the range the FMU declares, \[1, 8\]"),
    ("parameters", 2.5, r"t\.n is a structural parameter: it takes an integer"),
    ("start", 4, r"t\.n is a structural parameter")])
def test_types3_structural_parameter_refused_values(fw3, tmp_path, section, value, message):
    with pytest.raises(UserError, match=message):
        _run(_types(fw3["Types3"], **{section: {"n": value}}), tmp_path, "n_bad", "python")


def test_types3_to_types3_lossless_connections(fw3, tmp_path):
    """a -> b: an array element by element, and across integer widths that lose nothing
    (Int8 -> Int16, UInt16 -> Int32, UInt32 -> Int64, Float32 -> Float64, UInt8 -> UInt64)."""
    data = {"fmus": {"a": {"path": str(fw3["Types3"]),
                           "start": {"u_fixed": [1.0, 2.0, 3.0], "i8_in": 126,
                                     "u16_in": 65534, "u32_in": 4294967294, "u8_in": 254}},
                     "b": {"path": str(fw3["Types3"])}},
            "connections": ["a.y_fixed -> b.u_fixed", "a.i8_out -> b.i16_in",
                            "a.u16_out -> b.i32_in", "a.u32_out -> b.i64_in",
                            "a.f32_out -> b.f64_in", "a.u8_out -> b.u64_in"],
            "experiment": {"stop": 0.2, "step": 0.1}, "output": {"record": ["a.*", "b.*"]}}
    cols = _text(_both(data, tmp_path, "connected"))
    # Gauss-Seidel, a before b: b gets a's outputs of this step from the first step on
    assert cols["b.i16_in"][1:] == ["127", "127"] and cols["b.i16_out"][1:] == ["128", "128"]
    assert cols["b.i32_out"][1:] == ["65536", "65536"]
    assert cols["b.i64_out"][1:] == ["4294967296", "4294967296"]
    assert cols["b.u64_out"][1:] == ["256", "256"]
    assert [float(v) for v in cols["b.f64_out"][1:]] == [3.5, 3.5]    # a.f32_out = 2.5
    for i, u in enumerate((1.0, 2.0, 3.0), start=1):   # y_fixed = 2 u_fixed (gain 2)
        assert [float(v) for v in cols[f"b.y_fixed[{i}]"][1:]] == [4.0 * u] * 2


@pytest.mark.parametrize(("connection", "message"), [
    ("a.f64_out -> b.f32_in", r"b\.f32_in \(Float32\) cannot hold every value of a\.f64_out "
                              r"\(Float64\)"),
    ("a.u64_out -> b.i64_in", r"b\.i64_in \(Int64\) cannot hold every value of a\.u64_out "
                              r"\(UInt64\)"),
    ("a.i16_out -> b.u16_in", r"b\.u16_in \(UInt16\) cannot hold every value of a\.i16_out "
                              r"\(Int16\)")])
def test_types3_lossy_connection_is_refused(fw3, tmp_path, connection, message):
    data = {"fmus": {"a": {"path": str(fw3["Types3"])}, "b": {"path": str(fw3["Types3"])}},
            "connections": [connection], "experiment": {"stop": 0.2, "step": 0.1}}
    with pytest.raises(UserError, match=message):
        _run(data, tmp_path, "lossy", "python")


# ---- Bounce3: state and time events, termination, Discard ----------------------------------

def _bounce(fmu: Path, step: float = 0.1, **parameters: float) -> dict[str, Any]:
    return {"fmus": {"b": {"path": str(fmu), "parameters": {"threshold": 0.33, **parameters}}},
            "experiment": {"stop": 2.0, "step": step}}


def _bounce_by_hand(times: np.ndarray, threshold: float = 0.33, period: float = 0.25,
                    t_end: float = 0.9) -> dict[str, list[float]]:
    """x ramps at rate 1 from 0 and is reset at every multiple of threshold (a state event
    the FMU handles inside the step, earlyReturnAllowed being false); ticks at multiples of
    period before t_end, counted in the step that passes or reaches them."""
    out: dict[str, list[float]] = {"x": [], "resets": [], "t_reset": [], "ticks": [],
                                   "t_tick": []}
    for t in times:
        resets = int(np.floor(t / threshold + TOL))
        ticks = min(int(np.floor(t / period + TOL)), int(np.ceil(t_end / period - TOL)) - 1)
        out["x"].append(t - resets * threshold)
        out["resets"].append(resets)
        out["t_reset"].append(resets * threshold)
        out["ticks"].append(ticks)
        out["t_tick"].append(ticks * period)
    return out


@pytest.mark.parametrize("step", [0.1, 0.05])
def test_bounce3_state_and_time_events_without_early_return(fw3, tmp_path, step):
    """orchestrate instantiates with earlyReturnAllowed = false: the FMU then resets x at
    the state event inside the step (t_reset = 0.33, 0.66 exactly) and counts the ticks at
    0.25, 0.5, 0.75 in the step that passes them (eventHandlingNeeded: Event Mode at the
    step's end); at t_end = 0.9, its time event, fmi3UpdateDiscreteStates asks to terminate:
    the run ends there, its last row at 0.9."""
    result = _both(_bounce(fw3["Bounce3"], step), tmp_path, f"bounce_{step}")
    assert result.status == "terminated" and result.termination.instance == "b"
    assert result.termination.time == pytest.approx(0.9)
    assert "fmi3UpdateDiscreteStates returned terminateSimulation = true" in \
        str(result.termination)
    rows = read_csv(result.csv)
    assert len(rows) == round(0.9 / step) + 1 and rows["time"][-1] == pytest.approx(0.9)
    hand = _bounce_by_hand(rows["time"])
    for name, values in hand.items():
        np.testing.assert_allclose(rows[f"b.{name}"], values, rtol=0, atol=1e-12, err_msg=name)


def test_bounce3_terminate_between_communication_points(fw3, tmp_path):
    """t_end = 0.55 inside the step from 0.5: the FMU, not allowed to return early, ends
    that step at 0.6 and asks to terminate in the Event Mode there; the last row is 0.6."""
    result = _both(_bounce(fw3["Bounce3"], t_end=0.55), tmp_path, "bounce_end")
    assert result.status == "terminated"
    rows = read_csv(result.csv)
    assert rows["time"][-1] == pytest.approx(0.6)
    assert list(rows["b.ticks"]) == [0, 0, 0, 1, 1, 2, 2]


def test_bounce3_discard_is_rolled_back_and_retried(fw3, tmp_path):
    """t_discard = 0.65 and h_max = 0.06: the step 0.6 -> 0.7 (across 0.65, longer than
    0.06) is discarded; orchestrate rolls back and retries it in two halves 0.6 -> 0.65 ->
    0.7 (neither across 0.65), which succeed: one retried step, the rows those of the run
    without a discard up to rounding (the reset at 0.66 inside the second half)."""
    plain = _both(_bounce(fw3["Bounce3"]), tmp_path, "bounce_plain")
    retried = _both(_bounce(fw3["Bounce3"], t_discard=0.65, h_max=0.06), tmp_path,
                    "bounce_discard")
    assert retried.status == "terminated" and retried.retries == 1 and plain.retries == 0
    a, b = read_csv(plain.csv), read_csv(retried.csv)
    assert a.dtype.names == b.dtype.names and len(a) == len(b) == 10
    for name in a.dtype.names:   # x differs by rounding only (two steps of 0.05, not one)
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=1e-12, err_msg=name)
    assert list(b["b.resets"]) == list(a["b.resets"]) and b["b.t_reset"][-1] == a["b.t_reset"][-1]
    assert "retried" in retried.log.read_text(encoding="utf-8")


# ---- Sampler3: a periodic input clock, a triggered output clock ------------------------------

def _sampler(fmu: Path, step: float, stop: float, stimulated: bool) -> dict[str, Any]:
    data: dict[str, Any] = {"fmus": {"s": {"path": str(fmu)}},
                            "experiment": {"stop": stop, "step": step}}
    if stimulated:
        data["stimuli"] = {"s.u_c": {"type": "ramp", "time": 0.0, "duration": 1.0,
                                     "after": 1.0}}
    return data


def _sampler_by_hand(step: float, stop: float, stimulated: bool) -> dict[str, list[float]]:
    """in_clock ticks at m 0.1 (from the start, where the initialisation ends): u_c the
    ramp sampled there, y_c = 2 u_c, in_ticks and in_sum; the steps end at the
    communication points and, split by the clock loop, at the in_clock ticks between them.
    out_clock ticks at k 0.25: the FMU (no early return) counts the tick in the step that
    reaches or passes it and reports it in the Event Mode at that step's end tau, where z_c
    = in_ticks (with an in_clock tick at tau). Rows at the communication points."""
    n = round(stop / step)
    grid = [k * step for k in range(n + 1)]
    in_ticks = [m * 0.1 for m in range(round(stop / 0.1) + 1) if m * 0.1 <= stop + TOL]
    ends = sorted({round(t, 9) for t in grid + in_ticks})
    events = []                                   # (tau, z_c) of each out_clock tick
    for k in range(1, int(stop / 0.25 + TOL) + 1):
        tau = min(e for e in ends if e >= k * 0.25 - TOL)
        events.append((tau, sum(1 for t in in_ticks if t <= tau + TOL)))
    out: dict[str, list[float]] = {c: [] for c in ("u_c", "y_c", "in_ticks", "in_sum", "z_c",
                                                    "out_ticks")}
    for t in grid:
        seen = [m for m in in_ticks if m <= t + TOL]
        u = seen[-1] if stimulated else 0.0
        out["u_c"].append(u)
        out["y_c"].append(2.0 * u)
        out["in_ticks"].append(len(seen))
        out["in_sum"].append(sum(seen) if stimulated else 0.0)
        done = [z for tau, z in events if tau <= t + TOL]
        out["z_c"].append(done[-1] if done else 0)
        out["out_ticks"].append(len(done))
    return out


@pytest.mark.parametrize(("step", "stop", "stimulated", "c_loop"), [
    (0.1, 1.0, False, True),     # every tick on the communication points: the C loop
    (0.05, 1.0, False, True),
    (0.1, 1.0, True, False),     # a stimulated clocked input: the clock loop
    (0.05, 1.0, True, False),
    (0.03, 0.9, True, False),    # in_clock between the points: split steps
    (0.03, 0.9, False, False)])
def test_sampler3_input_clock_and_triggered_output_clock(fw3, tmp_path, step, stop,
                                                         stimulated, c_loop):
    """The input clock ticks every 0.1 s (u_c set only at its ticks), the triggered output
    clock's ticks at 0.25 s are read with fmi3GetClock in the Event Mode (before the
    updates) and its clocked output z_c is got there: out_ticks and z_c as by hand."""
    result = _both(_sampler(fw3["Sampler3"], step, stop, stimulated), tmp_path,
                   f"sampler_{step}_{stimulated}", c_loop=c_loop)
    assert result.ok
    rows = read_csv(result.csv)
    hand = _sampler_by_hand(step, stop, stimulated)
    assert len(rows) == len(hand["z_c"])
    for name, values in hand.items():
        if name == "u_c" and not stimulated:
            continue
        np.testing.assert_allclose(rows[f"s.{name}"], values, rtol=0, atol=1e-12,
                                   err_msg=name)
    assert rows["s.out_ticks"][-1] == int(stop / 0.25 + TOL)


def test_a_triggered_input_clock_is_refused(fw3, tmp_path):
    """Only output clocks may be triggered: a triggered input clock is refused when the FMU
    is read (exit 2), naming the clock."""
    import zipfile

    edited = tmp_path / "TriggeredIn.fmu"
    with zipfile.ZipFile(fw3["Sampler3"]) as zin:
        files = {n: zin.read(n) for n in zin.namelist()}
    text = files["modelDescription.xml"].decode()
    old = 'intervalVariability="constant"'
    assert old in text
    files["modelDescription.xml"] = text.replace(old, 'intervalVariability="triggered"',
                                                 1).encode()
    with zipfile.ZipFile(edited, "w") as zout:
        for name, content in files.items():
            zout.writestr(name, content)
    with pytest.raises(UserError, match=r'the input clock in_clock with intervalVariability '
                                        r'"triggered"; orchestrate activates time-based '
                                        r"periodic input clocks only"):
        _run(_sampler(edited, 0.1, 1.0, False), tmp_path, "trig_in", "python")


def test_a_triggered_clock_s_output_connected_and_described(fw3, tmp_path):
    """z_c, clocked by the triggered out_clock, is got in the Event Mode where it ticked
    and moves on from there as any output: s.z_c -> t.i32_in (Gauss-Seidel, s first: t
    sees it in the same macro step), t.i32_out = z_c + 1; ``describe`` (orchestrate info)
    names the clock as triggered."""
    from orchestrate.fmi.info import describe

    data = {"fmus": {"s": {"path": str(fw3["Sampler3"])}, "t": {"path": str(fw3["Types3"])}},
            "connections": ["s.z_c -> t.i32_in"], "experiment": {"stop": 1.0, "step": 0.1},
            "output": {"record": ["s.z_c", "s.out_ticks", "t.i32_in", "t.i32_out"]}}
    rows = read_csv(_both(data, tmp_path, "z_c_connected").csv)
    z_c = [0, 0, 0, 4, 4, 6, 6, 6, 9, 9, 11]
    assert list(rows["s.z_c"]) == z_c
    # the row of t_k holds the input set for the step from t_k, after s stepped to t_k+1
    # (the last row: from the last outputs); t's output at t_k+1 is that input + 1
    assert list(rows["t.i32_in"]) == z_c[1:] + z_c[-1:]
    assert list(rows["t.i32_out"][1:]) == [z + 1 for z in z_c[1:]]
    text = describe(fw3["Sampler3"])
    assert "clock out_clock: output, triggered, the FMU ticks it" in text
    assert "clock in_clock: input, constant, ticks at 0.0 + n * 0.1 s" in text
