"""Result files as CSV, Parquet and MAT: the same columns, values and units in each, read
back by the one reader, and readable by pyarrow and scipy without it."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet
import pytest
import scipy.io

from orchestrate.results.formats import ResultError, matlab_field, read_result, write_result
from orchestrate.run.signals import Signal

SIGNALS = [Signal("time", "s", "independent"), Signal("heli.theta", "rad"),
           Signal("ctrl.u1", "V"), Signal("heli.u1", "V", "input"),
           Signal("sensor.sample_index", None, "output", "Integer"),
           Signal("ctrl.saturated", None, "output", "Boolean"),
           Signal("odd.der(x)", "m/s")]


def _data(n: int = 50) -> np.ndarray:
    rng = np.random.default_rng(3)
    data = np.zeros(n, dtype=[("time", np.float64), ("heli.theta", np.float64),
                              ("ctrl.u1", np.float64), ("heli.u1", np.float64),
                              ("sensor.sample_index", np.int32), ("ctrl.saturated", np.bool_),
                              ("odd.der(x)", np.float64)])
    data["time"] = np.arange(n) * 0.01
    data["heli.theta"] = rng.normal(size=n) * 1e-3 + 1 / 3   # digits beyond short reprs
    data["ctrl.u1"] = rng.uniform(0, 10, n)
    data["heli.u1"] = data["ctrl.u1"]
    data["sensor.sample_index"] = np.arange(n)
    data["ctrl.saturated"] = data["ctrl.u1"] > 8
    data["odd.der(x)"] = -data["heli.theta"]
    return data


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".mat"])
def test_each_format_reads_back_the_same_names_values_and_units(tmp_path, suffix):
    data = _data()
    path = write_result(tmp_path / f"run{suffix}", data, SIGNALS)
    if suffix == ".csv":   # the CSV's units are in the run's JSON next to it
        (tmp_path / "run.json").write_text(json.dumps({"columns": [
            {"name": s.name, "unit": s.unit, "causality": s.causality, "type": s.type}
            for s in SIGNALS]}), encoding="utf-8")
    back, signals = read_result(path)
    assert back.dtype.names == data.dtype.names
    assert signals == SIGNALS
    for name in data.dtype.names:
        np.testing.assert_array_equal(back[name].astype(np.float64),
                                      data[name].astype(np.float64))


def test_parquet_keeps_types_and_units_for_other_readers(tmp_path):
    path = write_result(tmp_path / "run.parquet", _data(), SIGNALS)
    table = pyarrow.parquet.read_table(path)
    assert table.column_names == [s.name for s in SIGNALS]
    assert str(table.schema.field("sensor.sample_index").type) == "int32"
    assert str(table.schema.field("ctrl.saturated").type) == "bool"
    assert table.schema.field("heli.theta").metadata[b"unit"] == b"rad"


def test_mat_is_instance_structs_for_matlab(tmp_path):
    data = _data()
    path = write_result(tmp_path / "run.mat", data, SIGNALS)
    content = scipy.io.loadmat(path, simplify_cells=True)
    np.testing.assert_array_equal(content["time"], data["time"])
    np.testing.assert_array_equal(content["heli"]["theta"], data["heli.theta"])
    np.testing.assert_array_equal(content["odd"][matlab_field("der(x)")], data["odd.der(x)"])
    assert matlab_field("der(x)") == "der_x_"
    meta = content["orchestrate"]
    assert list(meta["names"]) == [s.name for s in SIGNALS]
    assert list(meta["units"])[1] == "rad"


def test_a_file_that_is_no_result_is_said_so(tmp_path):
    bad = tmp_path / "x.mat"
    bad.write_bytes(b"not a mat file")
    with pytest.raises(ResultError, match=r"x\.mat"):
        read_result(bad)
    csv = tmp_path / "y.csv"
    csv.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(ResultError, match='first column is not "time"'):
        read_result(csv)
    taken = np.zeros(3, dtype=[("time", np.float64), ("orchestrate.theta", np.float64)])
    with pytest.raises(ResultError, match=r"'orchestrate' cannot be stored in a \.mat file"):
        write_result(tmp_path / "z.mat", taken, [Signal("time"), Signal("orchestrate.theta")])
