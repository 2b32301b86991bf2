"""FMI 3.0 UInt32, Int64 and UInt64 variables recorded, connected and stimulated exactly
(the wide bus), through the test-only Values3.fmu (tests/data/orchestrate/fmi3/values3.c:
its inputs u32, i64, u64 passed straight to the outputs y32, y64, yu64, its parameters w32,
w64, wu64 to o32, o64, ou64), in both step loops, against values written out by hand; the
connections that would lose a value and the stimuli that are no exact integers refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrate import UserError, run_scenario, scenario_from_dict
from orchestrate.results.formats import read_result
from tests.data.orchestrate import helpers
from tests.orchestrate.fmi.test_v3 import H, _both, gain3

__all__ = ["gain3"]   # the fixture

U64_MAX, I64_MIN, I64_MAX, U32_MAX = 2**64 - 1, -(2**63), 2**63 - 1, 2**32 - 1
BEYOND_DOUBLE = 2**53 + 1          # the first integer a double does not hold


@pytest.fixture(scope="module")
def values3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_fmi3(tmp_path_factory.mktemp("values3"), "Values3")


def _csv(path: Path) -> dict[str, list[str]]:
    """The CSV's columns as the text written (no float parsing: the digits themselves)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    names = [n.strip('"') for n in lines[0].split(",")]
    rows = [line.split(",") for line in lines[1:]]
    return {name: [row[i] for row in rows] for i, name in enumerate(names)}


def _texts(*values: int) -> list[str]:
    return [str(v) for v in values]


def test_wide_inputs_are_stimulated_and_their_outputs_recorded_exactly(values3, tmp_path):
    data = {"fmus": {"v": {"path": str(values3)}},
            "stimuli": {"v.u64": {"type": "step", "time": 0.02, "before": BEYOND_DOUBLE,
                                  "after": U64_MAX},
                        "v.i64": {"type": "square", "period": 0.04, "first": I64_MIN,
                                  "second": I64_MAX},
                        "v.u32": U32_MAX},
            "experiment": {"stop": 0.04, "step": H},
            "output": {"record": ["v.u32", "v.i64", "v.u64", "v.y32", "v.y64", "v.yu64"],
                       "format": ["csv", "parquet", "mat"]}}
    result = _both(data, tmp_path, "stimulated")
    cols = _csv(result.csv)
    # by hand: the inputs at t_k as written (step at 0.02; square: first for 0.02 s of each
    # 0.04 s); an output at t_k is the input of the step from t_k-1 (at t_0: the input set
    # before the initialisation ended)
    u64 = [BEYOND_DOUBLE, BEYOND_DOUBLE, U64_MAX, U64_MAX, U64_MAX]
    i64 = [I64_MIN, I64_MIN, I64_MAX, I64_MAX, I64_MIN]
    assert cols["v.u64"] == _texts(*u64) and cols["v.i64"] == _texts(*i64)
    assert cols["v.u32"] == _texts(*[U32_MAX] * 5)
    assert cols["v.yu64"] == _texts(*u64[:1], *u64[:-1])
    assert cols["v.y64"] == _texts(*i64[:1], *i64[:-1])
    assert cols["v.y32"] == _texts(*[U32_MAX] * 5)
    # Parquet and MAT hold them as uint64, int64 and uint32 columns, exactly
    for suffix in (".parquet", ".mat"):
        table, signals = read_result(result.csv.with_suffix(suffix))
        assert table["v.yu64"].dtype == np.uint64 and table["v.y64"].dtype == np.int64
        assert table["v.y32"].dtype == np.uint32
        assert [int(x) for x in table["v.yu64"]] == u64[:1] + u64[:-1], suffix
        assert [int(x) for x in table["v.i64"]] == i64, suffix
        assert {s.name: s.type for s in signals}["v.yu64"] == "UInt64"


def test_wide_parameters_are_recorded_exactly_through_outputs(values3, tmp_path):
    data = {"fmus": {"v": {"path": str(values3), "parameters": {
        "w32": U32_MAX, "w64": I64_MIN, "wu64": U64_MAX}}},
            "experiment": {"stop": 0.02, "step": H},
            "output": {"record": ["v.o*"]}}
    cols = _csv(_both(data, tmp_path, "parameters").csv)
    assert cols["v.o32"] == _texts(U32_MAX, U32_MAX, U32_MAX)
    assert cols["v.o64"] == _texts(I64_MIN, I64_MIN, I64_MIN)
    assert cols["v.ou64"] == _texts(U64_MAX, U64_MAX, U64_MAX)


def test_the_default_recording_leaves_wide_outputs_out_and_keeps_the_inputs_set(values3,
                                                                                  tmp_path):
    data = {"fmus": {"v": {"path": str(values3)}}, "stimuli": {"v.i64": 5},
            "experiment": {"stop": 0.02, "step": H}}
    names = _csv(_both(data, tmp_path, "default").csv)
    assert "v.i64" in names and "v.blen" in names
    assert not {"v.y64", "v.o64", "v.yu64", "v.y32"} & set(names)


@pytest.mark.parametrize(("algorithm", "interval", "rows"), [
    ("gauss-seidel", None, 5), ("jacobi", None, 5), ("gauss-seidel", 2 * H, 3)])
def test_a_chain_of_wide_connections_is_exact(values3, tmp_path, algorithm, interval, rows):
    data = {"fmus": {"g": {"path": str(values3), "parameters": {"w32": U32_MAX}},
                     "h": {"path": str(values3)}, "k": {"path": str(values3)}},
            "connections": ["g.yu64 -> h.u64",      # UInt64 -> UInt64
                            "g.blen -> h.i64",      # Int32 -> Int64 (from the Integer bus)
                            "g.o32 -> h.u32",       # UInt32 -> UInt32
                            "h.yu64 -> k.u64",      # ... and on
                            "h.y32 -> k.i64",       # UInt32 -> Int64
                            "g.y32 -> k.u32"],
            "stimuli": {"g.u64": U64_MAX, "g.u32": 0},
            "algorithm": algorithm, "experiment": {"stop": 0.04, "step": H},
            "output": {"interval": interval,
                       "record": ["h.u64", "h.i64", "h.u32", "k.yu64", "k.y64", "k.u64"]}}
    cols = _csv(_both(data, tmp_path, f"chain_{algorithm}_{rows}").csv)
    # by hand: the stimuli are constant and the initialisation (in Gauss-Seidel order in
    # both algorithms) passes every value on, so each column holds one value throughout:
    # every value arrives as it left, blen = 2 (the two bytes of blob)
    assert cols["h.u64"] == _texts(*[U64_MAX] * rows)
    assert cols["h.i64"] == _texts(*[2] * rows)
    assert cols["h.u32"] == _texts(*[U32_MAX] * rows)
    assert cols["k.u64"] == _texts(*[U64_MAX] * rows)
    assert cols["k.yu64"] == _texts(*[U64_MAX] * rows)
    assert cols["k.y64"] == _texts(*[U32_MAX] * rows)


@pytest.mark.parametrize(("connection", "message"), [
    ("g.yu64 -> h.i64", r"h\.i64 \(Int64\) cannot hold every value of g\.yu64 \(UInt64\)"),
    ("g.y64 -> h.u64", r"h\.u64 \(UInt64\) cannot hold every value of g\.y64 \(Int64\)"),
    ("g.blen -> h.u32", r"h\.u32 \(UInt32\) cannot hold every value of g\.blen \(Int32\)"),
    ("g.y64 -> a.ni", r"a\.ni \(Int32\) cannot hold every value of g\.y64 \(Int64\)"),
    ("g.y32 -> a.i8in", r"a\.i8in \(Int8\) cannot hold every value of g\.y32 \(UInt32\)"),
    ("g.y64 -> a.u", r"g\.y64 is Int64 but a\.u is Real"),
    ("a.y -> h.i64", r"a\.y is Real but h\.i64 is Int64"),
    ("a.bo -> h.i64", r"a\.bo is Boolean but h\.i64 is Int64"),
])
def test_a_connection_that_would_lose_a_wide_value_is_refused(values3, gain3, tmp_path,
                                                              connection, message):
    data = {"fmus": {"g": {"path": str(values3)}, "h": {"path": str(values3)},
                     "a": {"path": str(gain3)}},
            "connections": [connection], "experiment": {"stop": 0.02, "step": H}}
    with pytest.raises(UserError, match=message):
        run_scenario(scenario_from_dict(data, base_dir=tmp_path))


def test_a_lossy_connection_exits_2_naming_its_line(values3, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"fmus:\n  g: {{path: {values3}}}\n  h: {{path: {values3}}}\n"
                    "connections:\n  - g.yu64 -> h.i64\n"
                    "experiment: {stop: 0.1, step: 0.01}\n", encoding="utf-8")
    result = helpers.cli("run", str(path), "--no-plot", "--out", str(tmp_path / "o"),
                         cwd=tmp_path)
    text = result.stderr + result.stdout
    assert result.returncode == 2 and "Traceback" not in text
    assert "s.yaml:5:" in text and "h.i64 (Int64) cannot hold every value of g.yu64" in text


@pytest.mark.parametrize(("stimulus", "message"), [
    ({"v.u32": 2**32}, r"stimulus 'v\.u32' \(value\): v\.u32 = 4294967296 is outside the "
                       r"range the FMU declares, \[0, 4294967295\]"),
    ({"v.u64": -1}, r"\(value\): v\.u64 = -1 is outside the range"),
    ({"v.u64": 2**64}, r"v\.u64 = 18446744073709551616 is outside the range"),
    ({"v.i64": {"type": "step", "time": 0.01, "after": 2**63}},
     r"\(after\): v\.i64 = 9223372036854775808 is outside the range the FMU declares, "
     r"\[-9223372036854775808, 9223372036854775807\]"),
    ({"v.i64": 1.5}, r"\(value\): 1\.5 is no integer; v\.i64 is a Int64 input"),
    ({"v.i64": {"type": "square", "period": 0.1, "first": 0, "second": 0.25}},
     r"\(second\): 0\.25 is no integer"),
    ({"v.i64": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 10}},
     r"v\.i64 is a Int64 input, which takes exact integers; a ramp stimulus gives values "
     r"between the written ones"),
    ({"v.u32": {"type": "sine", "amplitude": 1.0, "frequency": 1.0}}, r"a sine stimulus"),
])
def test_a_stimulus_that_is_no_exact_integer_of_the_type_is_refused(values3, tmp_path,
                                                                    stimulus, message):
    data = {"fmus": {"v": {"path": str(values3)}}, "stimuli": stimulus,
            "experiment": {"stop": 0.02, "step": H}}
    with pytest.raises(UserError, match=message):
        run_scenario(scenario_from_dict(data, base_dir=tmp_path))


def test_a_held_table_drives_a_wide_input_exactly_and_a_linear_one_is_refused(values3,
                                                                             tmp_path):
    (tmp_path / "big.csv").write_text(f"time,n\n0,{BEYOND_DOUBLE}\n0.02,{U64_MAX}\n",
                                      encoding="utf-8")
    (tmp_path / "half.csv").write_text("time,n\n0,1\n0.02,2.5\n", encoding="utf-8")
    data = {"fmus": {"v": {"path": str(values3)}},
            "stimuli": {"v.u64": {"type": "table", "file": "big.csv",
                                  "interpolation": "hold"}},
            "experiment": {"stop": 0.03, "step": H}, "output": {"record": ["v.u64"]}}
    cols = _csv(_both(data, tmp_path, "table").csv)
    assert cols["v.u64"] == _texts(BEYOND_DOUBLE, BEYOND_DOUBLE, U64_MAX, U64_MAX)
    linear = {**data, "stimuli": {"v.u64": {"type": "table", "file": "big.csv"}}}
    with pytest.raises(UserError, match=r"a table interpolated linearly gives values between"):
        run_scenario(scenario_from_dict(linear, base_dir=tmp_path))
    half = {**data, "stimuli": {"v.u64": {"type": "table", "file": "half.csv",
                                          "interpolation": "hold"}}}
    with pytest.raises(UserError, match=r"table file half\.csv, data row 3: 2\.5 is no "
                                        r"integer"):
        run_scenario(scenario_from_dict(half, base_dir=tmp_path))


def test_an_out_of_range_stimulus_exits_2_naming_its_place(values3, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"fmus:\n  v: {{path: {values3}}}\n"
                    "stimuli:\n  v.u32: {type: step, time: 0.05, after: -3}\n"
                    "experiment: {stop: 0.1, step: 0.01}\n", encoding="utf-8")
    result = helpers.cli("run", str(path), "--no-plot", "--out", str(tmp_path / "o"),
                         cwd=tmp_path)
    text = result.stderr + result.stdout
    assert result.returncode == 2 and "Traceback" not in text
    assert "s.yaml:4:" in text and "v.u32 = -3 is outside the range the FMU declares" in text


def test_wide_arrays_are_connected_element_by_element_exactly(values3, tmp_path):
    """Eight Int64 elements and i64: g's set of them gathers nine stimuli in one call (the
    Python loop stages them into the output bus and takes them in one gather); h's set
    takes the elements from g and i64 from g's Int32 output, one by one."""
    values = [I64_MIN, I64_MAX, BEYOND_DOUBLE, -BEYOND_DOUBLE, 0, -1, 1, 2**62]
    data = {"fmus": {"g": {"path": str(values3)}, "h": {"path": str(values3)}},
            "connections": ["g.ao -> h.ai", "g.blen -> h.i64"],
            "stimuli": {**{f"g.ai[{i + 1}]": v for i, v in enumerate(values)},
                        "g.i64": {"type": "step", "time": 0.01, "after": I64_MAX}},
            "experiment": {"stop": 0.02, "step": H},
            "output": {"record": ["g.ai*", "h.ao*", "g.y64", "h.y64"]}}
    cols = _csv(_both(data, tmp_path, "arrays").csv)
    # by hand: ao = ai got and set as whole arrays (one value reference, eight values)
    for i, v in enumerate(values):
        assert cols[f"g.ai[{i + 1}]"] == cols[f"h.ao[{i + 1}]"] == _texts(v, v, v)
    assert cols["g.y64"] == _texts(0, 0, I64_MAX) and cols["h.y64"] == _texts(2, 2, 2)


def test_a_sweep_varies_a_uint64_parameter_exactly(values3, tmp_path):
    """The sweep's table holds the swept UInt64 values exactly (CSV digits, Parquet uint64);
    the metric is of an output computed from them by the FMU (mu64 = wu64 % 1000003)."""
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    helpers.write_scenario(tmp_path, {"fmus": {"v": {"path": str(values3)}},
                                      "experiment": {"stop": 0.02, "step": H},
                                      "output": {"plot": False}}, "v")
    (tmp_path / "sw.yaml").write_text(
        f"base: v.yaml\ngrid:\n  v.wu64: [{U64_MAX}, {BEYOND_DOUBLE}]\nmetrics:\n"
        "  - {name: m, kind: final_value, signal: v.mu64}\noutput: {plot: false}\n",
        encoding="utf-8")
    proc = helpers.cli("sweep", "sw.yaml", "--workers", "0", "--out", "sw", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = (tmp_path / "sw" / "sw.csv").read_text(encoding="utf-8").splitlines()
    rows = [line.split(",") for line in lines[1:]]
    assert [r[1] for r in rows] == _texts(U64_MAX, BEYOND_DOUBLE)
    assert [float(r[2]) for r in rows] == [U64_MAX % 1000003, BEYOND_DOUBLE % 1000003]
    table = pq.read_table(tmp_path / "sw" / "sw.parquet")
    assert table.column("v.wu64").to_pylist() == [U64_MAX, BEYOND_DOUBLE]
