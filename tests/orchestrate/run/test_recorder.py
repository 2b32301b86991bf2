"""Results: the preallocated structured array, the cross-check CSV (quoted names, time
first, full precision), byte-identical reruns, and the plot command."""

from __future__ import annotations

import json
from pathlib import Path

import fmpy.util
import numpy as np
import pytest

from orchestrate import run_scenario, scenario_from_dict
from orchestrate.__main__ import main
from orchestrate.run.recorder import POST, PRE, Column, Recorder, read_csv, write_csv
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def test_recorder_writes_rows_into_the_structured_array() -> None:
    buses = {(PRE, "real"): np.array([0.0, 1.5, 2.5]), (PRE, "int"): np.array([7, 1], np.int32),
             (POST, "real"): np.array([9.0]), (POST, "int"): np.array([0], np.int32)}
    columns = [Column("time", "Real", PRE, 0), Column("a.b", "Boolean", PRE, 1),
               Column("a.u", "Real", POST, 0), Column("a.y", "Real", PRE, 2),
               Column("a.k", "Integer", PRE, 0)]
    rec = Recorder(columns, 2, buses)
    rec.write_pre(0.25)
    rec.write_post()
    buses[(PRE, "real")][2] = -1.0
    buses[(POST, "real")][0] = 3.0
    rec.write_pre(0.5)
    assert rec.pending
    rec.write_post()
    data = rec.result()
    assert data.dtype.names == ("time", "a.b", "a.u", "a.y", "a.k")
    assert data.dtype["a.b"] == np.bool_ and data.dtype["a.k"] == np.int32
    assert data["time"].tolist() == [0.25, 0.5]
    assert data["a.u"].tolist() == [9.0, 3.0] and data["a.y"].tolist() == [2.5, -1.0]
    assert data["a.b"].tolist() == [True, True] and data["a.k"].tolist() == [7, 7]


def test_csv_layout(tmp_path: Path) -> None:
    data = np.zeros(2, dtype=[("time", "f8"), ('a."q"', "f8"), ("a.k", "i4"), ("a.b", "?")])
    data["time"] = [0.0, 0.1]
    data['a."q"'] = [1 / 3, -2.5e-300]
    data["a.k"] = [3, -4]
    data["a.b"] = [True, False]
    write_csv(tmp_path / "r.csv", data)
    text = (tmp_path / "r.csv").read_text()
    assert text == ('"time","a.""q""","a.k","a.b"\n'
                    '0.0,0.3333333333333333,3,1\n'
                    '0.1,-2.5e-300,-4,0\n')


def scenario(probe: Path, heli: Path) -> dict[str, object]:
    return {
        "fmus": {"heli": {"path": str(heli)}, "p": {"path": str(probe)}},
        "connections": ["heli.theta -> p.u"],
        "stimuli": {"heli.u1": {"type": "ramp", "time": 0.1, "duration": 0.5, "after": 3.0},
                    "p.bi": {"type": "square", "period": 0.1, "first": 0, "second": 1}},
        "experiment": {"stop": 1.0, "step": 0.01},
    }


def test_csv_round_trips_every_value(tmp_path: Path, probe_fmu: Path, helicopter_fmu: Path
                                     ) -> None:
    result = run_scenario(scenario_from_dict(scenario(probe_fmu, helicopter_fmu), name="rt"),
                          tmp_path, plot=False)
    back = read_csv(tmp_path / "rt.csv")
    assert back.dtype.names == result.data.dtype.names
    assert back.dtype.names[0] == "time"
    header = (tmp_path / "rt.csv").read_text().splitlines()[0]
    assert header.startswith('"time","heli.u1","heli.phi",')
    for name in result.data.dtype.names:
        assert np.array_equal(back[name], result.data[name].astype(np.float64)), name
    # fmpy reads it too (the cross-check convention)
    theirs = fmpy.util.read_csv(str(tmp_path / "rt.csv"))
    assert np.array_equal(theirs["heli.theta"], result.data["heli.theta"])


def test_same_scenario_twice_gives_identical_files(tmp_path: Path, probe_fmu: Path,
                                                   helicopter_fmu: Path) -> None:
    path = helpers.write_scenario(tmp_path, scenario(probe_fmu, helicopter_fmu), "twice")
    for out in ("one", "two"):
        proc = helpers.cli("run", str(path), "--out", str(tmp_path / out), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    for name in ("twice.csv", "twice.png"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()
    # the JSON files too, but for the wall-clock seconds in their "timing"
    one, two = (json.loads((tmp_path / out / "twice.json").read_text()) for out in ("one", "two"))
    assert set(one.pop("timing")) == set(two.pop("timing")) == {
        "loop_seconds", "init_seconds", "steps", "loop"}
    assert one == two


def test_plot_command(tmp_path: Path, probe_fmu: Path, helicopter_fmu: Path,
                      capsys: pytest.CaptureFixture[str]) -> None:
    result = run_scenario(scenario_from_dict(scenario(probe_fmu, helicopter_fmu), name="pl"),
                          tmp_path, plot=True)
    assert result.png is not None and result.png.read_bytes()[:4] == b"\x89PNG"
    assert main(["plot", str(tmp_path / "pl.csv"), "--out", str(tmp_path / "again.png")]) == 0
    assert (tmp_path / "again.png").read_bytes() == result.png.read_bytes()
    (tmp_path / "pl.json").unlink()       # without the units file: still a plot
    assert main(["plot", str(tmp_path / "pl.csv")]) == 0
    assert "wrote" in capsys.readouterr().out


def test_plot_command_on_a_file_that_is_no_result(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    assert main(["plot", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "first column is not \"time\"" in err and "Traceback" not in err
