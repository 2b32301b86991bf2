"""Sweeps (orchestrate sweep, docs/sweeps.md): mistakes in the sweep file exit 2 with
file:line:col; grid and samples expand as documented; the table is the same bytes on one
worker, two workers and in-process; a failing run is recorded and the sweep goes on; a
worker killed mid-sweep loses no run and duplicates none; trajectories, the summary plot and
the command line.

The closed loop runs for a few seconds of simulated time only, so that the whole file stays
well under a minute (most of it is starting local dask clusters)."""

from __future__ import annotations

import csv
import os
import signal
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from support import scenario_file

from orchestrate.__main__ import main
from orchestrate.errors import UserError
from orchestrate.sweep import expand, load_sweep, parameter_stream, run_sweep

ROOT = Path(__file__).resolve().parents[3]

METRICS = [
    {"name": "theta_rms", "kind": "rms_error", "signal": "heli.theta",
     "reference": "ctrl.theta_ref", "start": 1.0, "end": 2.0},
    {"name": "theta_overshoot", "kind": "overshoot", "signal": "heli.theta", "time": 0.5,
     "before": 0.0, "after": 0.2},
    {"name": "theta_rise", "kind": "rise_time", "signal": "heli.theta", "time": 0.5,
     "before": 0.0, "after": 0.2},
    {"name": "u1_peak", "kind": "peak_abs", "signal": "ctrl.u1"},
    {"name": "u1_saturated", "kind": "saturation_time", "signal": "ctrl.u1", "low": 0.0,
     "high": 10.0},
    {"name": "phi_end", "kind": "final_value", "signal": "heli.phi"},
    {"name": "theta_min", "kind": "min", "signal": "heli.theta", "start": 0.3},
    {"name": "theta_max", "kind": "max", "signal": "heli.theta", "end": 1.5},
    {"name": "u1_noise", "kind": "std", "signal": "ctrl.u1", "start": 1.25, "end": 2.0},
]


def base_scenario(fmus: dict[str, Path], folder: Path, stop: float = 2.0,
                  step: float = 0.01) -> Path:
    """The closed loop of scenarios/closed_loop.yaml on the freshly built FMUs, with a
    theta reference step to 0.2 rad at 0.5 s."""
    if "Controller" not in fmus:
        pytest.skip("Controller.fmu is not part of this build")
    data = yaml.safe_load((ROOT / "scenarios" / "closed_loop.yaml").read_text())
    for entry in data["fmus"].values():
        entry["path"] = str(fmus[Path(entry["path"]).stem])
    data["stimuli"] = {"ctrl.theta_ref": {"type": "step", "time": 0.5, "after": 0.2},
                       "ctrl.phi_ref": 0.0}
    data["experiment"].update({"stop": stop, "step": step})
    data["output"] = {"interval": step}
    path = folder / "base.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def write_sweep(folder: Path, data: dict[str, Any], name: str = "sweep") -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"base": "base.yaml", **data}, sort_keys=False),
                    encoding="utf-8")
    return path


def small(**extra: Any) -> dict[str, Any]:
    return {"grid": {"heli.l_w": [0.0705, 0.119]},
            "samples": {"count": 3, "seed": 7, "parameters": {
                "ctrl.Kp_theta": {"normal": [13.28, 1.0]},
                "sensor.seed": {"integers": [0, 1000]}}},
            "metrics": METRICS, **extra}


def table(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


# ---- mistakes in the sweep file --------------------------------------------------------------

BAD = [
    ("gird:\n  heli.l_w: [0.1]\n", "2:1", "unknown key 'gird' in the sweep",
     "did you mean 'grid'?"),
    ("grid:\n  heli.l_w: 0.1\n", "3:13", "grid['heli.l_w']: Input should be a valid list",
     None),
    ("samples:\n  count: 3\n  seed: 1\n  parameters:\n    heli.l_w: {unifrm: [0, 1]}\n",
     "6:15", "unknown distribution 'unifrm'", "did you mean 'uniform' or 'loguniform'?"),
    ("samples:\n  count: 3\n  seed: 1\n  parameters:\n    heli.l_w: {uniform: [0, 1, 2]}\n",
     "6:25", "List should have at most 2 items", None),
    ("samples:\n  count: 0\n  seed: 1\n  parameters:\n    heli.l_w: {uniform: [0, 1]}\n",
     "3:10", "samples.count: Input should be greater than or equal to 1", None),
    ("grid:\n  heli.l_w: [0.1]\nmetrics:\n  - {name: a, kind: rms_eror, signal: heli.theta}\n",
     "5:21", "unknown metric kind 'rms_eror'", "did you mean 'rms_error'?"),
    ("grid:\n  heli.l_w: [0.1]\nmetrics:\n  - {name: a, kind: peak_abs, signal: heli.theta,"
     " strt: 1}\n", "5:51", "unknown key 'strt' in metrics[0]", "did you mean 'start'?"),
    ("grid:\n  heli.lw: [0.1]\n", "3:3", "instance 'heli' (Helicopter.fmu) has no variable "
     "'lw'", "did you mean 'l_w'?"),
    ("grid:\n  hel.l_w: [0.1]\n", "3:3", "unknown instance 'hel'", "did you mean 'heli'?"),
    ("grid:\n  heli.corrected: [true, 2]\n", "3:26", "heli.corrected is a Boolean variable; "
     "2 is not true or false", None),
    ("samples:\n  count: 3\n  seed: 1\n  parameters:\n    sensor.seed: {uniform: [0, 9]}\n",
     "6:18", "sensor.seed is an Integer variable", "use {integers: [low, high]}"),
    ("grid:\n  heli.l_w: [0.1]\nsamples:\n  count: 3\n  seed: 1\n  parameters:\n"
     "    heli.l_w: {uniform: [0.07, 0.12]}\n", "8:5", "heli.l_w is both in the grid and "
     "sampled", None),
    ("grid:\n  heli.l_w: [0.1]\nmetrics:\n  - {name: a, kind: peak_abs, signal: heli.thet}\n",
     "5:39", "metrics[0].signal: instance 'heli' (Helicopter.fmu) has no variable 'thet'",
     "did you mean 'theta' or"),
    ("grid:\n  heli.l_w: [0.1]\nmetrics:\n  - {name: run, kind: peak_abs, signal: heli.theta}"
     "\n", "5:12", "metric name 'run' is a column of every table", None),
    ("description: nothing to sweep\n", "1:1", "the sweep has neither grid nor samples",
     None),
    ("grid:\n  heli.l_w: [0.1]\nstop: 1.005\n", "4:7", "stop: stop - start = 1.005 is not "
     "a whole number of steps", None),
]


@pytest.mark.parametrize(("text", "place", "message", "fix"), BAD,
                         ids=[b[2][:40] for b in BAD])
def test_mistakes_exit_2_with_file_line_col(tmp_path: Path, fmus: dict[str, Path], text: str,
                                            place: str, message: str, fix: str | None,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    base_scenario(fmus, tmp_path)
    path = tmp_path / "bad.yaml"
    path.write_text("base: base.yaml\n" + text, encoding="utf-8")
    assert main(["sweep", str(path), "--workers", "0", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}:{place}: "), err
    assert message in err, err
    assert fix is None or f"fix: {fix}" in err, err
    assert "Traceback" not in err and err.count("error: ") == 1


def test_missing_base_scenario(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("base: nowhere.yaml\ngrid: {heli.l_w: [0.1]}\n", encoding="utf-8")
    with pytest.raises(UserError) as info:
        load_sweep(path)
    assert str(info.value.where) == f"{path}:1:7"
    assert "base scenario nowhere.yaml" in info.value.message


# ---- expansion ----------------------------------------------------------------------------------


def test_grid_is_a_full_factorial_last_key_fastest(tmp_path: Path, fmus: dict[str, Path]
                                                   ) -> None:
    base_scenario(fmus, tmp_path)
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"heli.l_w": [0.07, 0.12],
                                                       "sensor.seed": [1, 2, 3]}}))
    assert sweep.parameters == ["heli.l_w", "sensor.seed"]
    assert [(r.index, r.values["heli.l_w"], r.values["sensor.seed"]) for r in sweep.runs] == [
        (0, 0.07, 1), (1, 0.07, 2), (2, 0.07, 3), (3, 0.12, 1), (4, 0.12, 2), (5, 0.12, 3)]


def test_samples_are_reproducible_per_parameter_and_combine_with_the_grid(
        tmp_path: Path, fmus: dict[str, Path]) -> None:
    base_scenario(fmus, tmp_path)
    sweep = load_sweep(write_sweep(tmp_path, small()))
    assert len(sweep.runs) == 2 * 3 and [r.index for r in sweep.runs] == list(range(6))
    # every grid point with every sample: run = grid_point * count + sample
    kp = [r.values["ctrl.Kp_theta"] for r in sweep.runs]
    assert kp[:3] == kp[3:] and [r.values["heli.l_w"] for r in sweep.runs] == [0.0705] * 3 + [
        0.119] * 3
    stream = parameter_stream(7, "ctrl.Kp_theta").normal(13.28, 1.0, 3)
    assert kp[:3] == stream.tolist()
    seeds = [r.values["sensor.seed"] for r in sweep.runs]
    assert all(type(s) is int and 0 <= s < 1000 for s in seeds)
    # the draws of one parameter do not depend on the others
    alone = small()
    del alone["samples"]["parameters"]["sensor.seed"]
    _, runs = expand(load_sweep(write_sweep(tmp_path, alone, "alone")).spec)
    assert [r.values["ctrl.Kp_theta"] for r in runs] == kp
    # a Real parameter given as an integer in the grid is a float in the table
    grid_int = load_sweep(write_sweep(tmp_path, {"grid": {"heli.J_A": [0, 1e-4]}}, "ints"))
    assert [type(r.values["heli.J_A"]) for r in grid_int.runs] == [float, float]


# ---- running ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def reference(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
              ) -> tuple[Path, Any]:
    """The small sweep, in this process (no dask): the table the clusters must reproduce."""
    folder = tmp_path_factory.mktemp("sweep")
    base_scenario(fmus, folder)
    path = write_sweep(folder, small(trajectories=["heli.theta", "ctrl.u1"]))
    return path, run_sweep(path, workers=0, out_dir=folder / "in_process")


def test_in_process_sweep_writes_table_trajectories_and_plot(reference: tuple[Path, Any]
                                                              ) -> None:
    _, result = reference
    assert result.ok and result.n_runs == 6
    rows = table(result.csv)
    assert list(rows[0]) == ["run", "heli.l_w", "ctrl.Kp_theta", "sensor.seed",
                             *(m["name"] for m in METRICS), "status", "error"]
    assert [r["run"] for r in rows] == [str(i) for i in range(6)]
    assert {r["status"] for r in rows} == {"ok"} and {r["error"] for r in rows} == {""}
    for r in rows:   # the step to 0.2 rad is tracked; voltages stay in their limits
        assert float(r["theta_rise"]) < 1.5 and float(r["theta_rms"]) < 0.15
        assert 0.0 < float(r["u1_peak"]) <= 10.0
    # the larger counterweight distance needs more lift: a different loop, other figures
    assert rows[0]["u1_peak"] != rows[3]["u1_peak"]
    with np.load(result.npz) as npz:
        assert sorted(npz.files) == ["ctrl.u1", "heli.theta", "run", "time"]
        assert npz["heli.theta"].shape == (6, 201) and npz["time"][-1] == 2.0
        assert npz["run"].tolist() == list(range(6))
        assert np.all(np.isfinite(npz["heli.theta"]))
    assert result.png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pq = pytest.importorskip("pyarrow.parquet")
    parquet = pq.read_table(result.parquet)
    assert parquet.column_names == list(rows[0])
    assert parquet.column("sensor.seed").type == "int64"
    assert parquet.column("theta_rms").to_pylist() == [float(r["theta_rms"]) for r in rows]


def test_min_max_std_metrics_match_the_stored_trajectories(reference: tuple[Path, Any]
                                                           ) -> None:
    """min, max and std over their windows, recomputed with numpy from the trajectories
    (recorded at the same interval as the metrics' signals)."""
    _, result = reference
    rows = table(result.csv)
    with np.load(result.npz) as npz:
        t, theta, u1 = npz["time"], npz["heli.theta"], npz["ctrl.u1"]
    late, early, steady = t >= 0.3 - 1e-9, t <= 1.5 + 1e-9, t >= 1.25 - 1e-9
    assert steady.sum() == 76 and late.sum() == 171 and early.sum() == 151
    for i, row in enumerate(rows):
        assert float(row["theta_min"]) == np.min(theta[i][late])
        assert float(row["theta_max"]) == np.max(theta[i][early])
        assert float(row["u1_noise"]) == pytest.approx(np.std(u1[i][steady]), rel=1e-12)
        assert float(row["u1_noise"]) > 0.0    # the noise of the measurement reaches u1
    # the windows matter: theta still rises towards 0.2 rad after 1.5 s
    assert float(rows[0]["theta_max"]) < np.max(theta[0]) - 0.01


def test_same_table_on_one_and_two_workers(reference: tuple[Path, Any], tmp_path: Path
                                           ) -> None:
    path, expected = reference
    one = run_sweep(path, workers=1, out_dir=tmp_path / "one", batch_size=1)
    two = run_sweep(path, workers=2, out_dir=tmp_path / "two", batch_size=2)
    for result in (one, two):
        assert result.csv.read_bytes() == expected.csv.read_bytes()
        assert result.npz.read_bytes() == expected.npz.read_bytes()
        if expected.parquet is not None:
            assert result.parquet.read_bytes() == expected.parquet.read_bytes()
    assert "local cluster of 2 workers" in two.summary()


def test_python_loop_gives_the_same_table_and_a_missing_compiler_is_said_once(
        reference: tuple[Path, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path, expected = reference
    python = run_sweep(path, workers=0, out_dir=tmp_path / "python", loop="python")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    fallback = run_sweep(path, workers=0, out_dir=tmp_path / "fallback")
    for result in (python, fallback):
        assert result.csv.read_bytes() == expected.csv.read_bytes()
        assert result.npz.read_bytes() == expected.npz.read_bytes()
    assert "step loop" not in expected.summary() and "step loop" not in python.summary()
    assert fallback.summary().count("no C compiler found") == 1, fallback.summary()


def test_failing_run_is_recorded_and_the_sweep_goes_on(fmus: dict[str, Path], tmp_path: Path
                                                       ) -> None:
    """l1 = 0 (in the declared range, but the FMU wants l1 > 0) is rejected by the FMU when
    set; the runs before and after it (on the same,
    reset instances) give the same figures as each other."""
    base_scenario(fmus, tmp_path)
    path = write_sweep(tmp_path, {"grid": {"heli.l1": [0.1995, 0.0, 0.1995]},
                                  "metrics": METRICS[:2], "trajectories": ["heli.theta"]})
    result = run_sweep(path, workers=0, out_dir=tmp_path / "out")
    assert not result.ok and result.n_errors == 1
    rows = table(result.csv)
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert rows[1]["error"].startswith("heli: fmi2SetReal at t = 0.0 returned Error")
    assert "l1" in rows[1]["error"] and rows[1]["theta_rms"] == "nan"
    assert rows[0]["theta_rms"] == rows[2]["theta_rms"] != "nan"
    with np.load(result.npz) as npz:
        assert np.all(np.isnan(npz["heli.theta"][1])) and np.all(np.isfinite(
            npz["heli.theta"][[0, 2]]))
    assert "run 1 failed: heli: fmi2SetReal" in result.summary()
    assert result.png is not None and result.png.is_file()


@pytest.mark.slow
def test_killed_worker_loses_no_run_and_duplicates_none(fmus: dict[str, Path],
                                                        tmp_path: Path) -> None:
    """SIGKILL one of two worker processes while it runs a batch: dask runs that batch
    again elsewhere; the table has every run exactly once and equals the undisturbed one."""
    from distributed import Client, LocalCluster

    base_scenario(fmus, tmp_path, stop=4.0, step=0.001)
    path = write_sweep(tmp_path, {"samples": {"count": 16, "seed": 3, "parameters": {
        "sensor.seed": {"integers": [0, 10**6]}}}, "metrics": METRICS})
    undisturbed = run_sweep(path, workers=0, out_dir=tmp_path / "undisturbed")
    killed: list[int] = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill_one(done: int, total: int) -> None:
            if killed or done >= total:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                killed.append(pids[busy[0]])
                os.kill(pids[busy[0]], signal.SIGKILL)

        result = run_sweep(path, client=client, out_dir=tmp_path / "killed", batch_size=2,
                           on_batch=kill_one)
        assert killed and killed[0] not in client.run(os.getpid).values()

        def rerun(dask_scheduler: Any) -> list[str]:   # batches sent to a worker twice
            starts: dict[str, int] = {}
            for key, _, finish, *_ in dask_scheduler.transition_log:
                if finish == "processing" and str(key).startswith("orchestrate-sweep-"):
                    starts[str(key)] = starts.get(str(key), 0) + 1
            return [k for k, n in starts.items() if n > 1]

        assert client.run_on_scheduler(rerun), "no batch was run again"
    assert result.ok
    assert result.column("run") == list(range(16))
    assert result.csv.read_bytes() == undisturbed.csv.read_bytes()


# ---- command line -----------------------------------------------------------------------------


def test_cli_lists_runs_and_runs_the_sweep(fmus: dict[str, Path], tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    base_scenario(fmus, tmp_path)
    path = write_sweep(tmp_path, {"grid": {"heli.l_w": [0.0705, 0.119]},
                                  "metrics": METRICS[:1],
                                  "output": {"dir": "res", "parquet": False}})
    assert main(["sweep", str(path), "--list"]) == 0
    assert capsys.readouterr().out.splitlines() == ["run,heli.l_w", "0,0.0705", "1,0.119"]
    assert main(["sweep", str(path), "--workers", "0", "--no-progress", "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "sweep: 2 runs on this process: 2 ok, 0 failed" in out and "theta_rms" in out
    assert sorted(p.name for p in (tmp_path / "res").iterdir()) == ["sweep.csv"]
    assert main(["sweep", str(path), "--workers", "-1"]) == 2
    assert "cannot be negative" in capsys.readouterr().err


def test_example_sweep_files_are_valid(fmus: dict[str, Path], tmp_path: Path) -> None:
    """scenarios/sweep_*.yaml load against the freshly built FMUs (their base scenario copied
    next to them with the FMU paths rewired)."""
    for path in sorted((ROOT / "scenarios").glob("sweep_*.yaml")):
        base = yaml.safe_load(path.read_text(encoding="utf-8"))["base"]
        scenario_file(Path(base).stem, fmus, tmp_path)
        copy = tmp_path / path.name
        copy.write_text(path.read_text(encoding="utf-8"), encoding="utf-8")
        sweep = load_sweep(copy)
        assert sweep.runs and sweep.spec.metrics, path
        assert zipfile.is_zipfile(sweep.system.instances["heli"].model.path)
