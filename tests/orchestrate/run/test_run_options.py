"""The run's options of issue 14 as a user types them: output.format (csv | parquet | mat)
read back by 'orchestrate plot', output.plots and its mistakes, --realtime with its figures
and over-run policy, and a sweep file given to 'orchestrate run'."""

from __future__ import annotations

import json

import numpy as np
import pytest

from orchestrate.cli.run import POLICIES as CLI_POLICIES
from orchestrate.results.formats import read_result
from orchestrate.run.pacing import POLICIES
from orchestrate.run.recorder import read_csv
from tests.data.orchestrate import helpers
from tests.support import ROOT, scenario_file


def _open_loop(fmus, tmp, name="open_loop", **changes):
    path = scenario_file("open_loop", fmus, tmp, **changes)
    return path.rename(tmp / f"{name}.yaml")


def test_every_format_holds_the_csv_columns_and_the_csv_is_unchanged(fmus, tmp_path):
    plain = _open_loop(fmus, tmp_path, "plain", **{"experiment/stop": 2.0})
    three = _open_loop(fmus, tmp_path, "three", **{"experiment/stop": 2.0,
                                                   "output/format": ["csv", "parquet", "mat"]})
    for path in (plain, three):
        proc = helpers.cli("run", str(path), "--out", path.stem, "--no-progress", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    out = tmp_path / "three"
    assert (out / "three.csv").read_bytes() == (tmp_path / "plain" / "plain.csv").read_bytes()
    reference = read_csv(out / "three.csv")
    meta = json.loads((out / "three.json").read_text(encoding="utf-8"))
    units = {c["name"]: c["unit"] for c in meta["columns"]}
    assert meta["files"] == {"csv": "three.csv", "parquet": "three.parquet", "mat": "three.mat"}
    for suffix in (".parquet", ".mat"):
        data, signals = read_result(out / f"three{suffix}")
        assert data.dtype.names == reference.dtype.names
        assert {s.name: s.unit for s in signals} == units
        for name in reference.dtype.names:
            np.testing.assert_array_equal(data[name].astype(float), reference[name])
        png = tmp_path / f"from{suffix}.png"
        proc = helpers.cli("plot", str(out / f"three{suffix}"), "--out", str(png), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert png.read_bytes().startswith(b"\x89PNG")


def test_an_unknown_format_or_plot_signal_is_a_user_error(fmus, tmp_path):
    bad_format = _open_loop(fmus, tmp_path, "bad_format", **{"output/format": "xlsx"})
    proc = helpers.cli("run", str(bad_format), cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "output.format" in proc.stderr and "'csv'" in proc.stderr
    plots = [{"title": "angles", "signals": ["heli.theta", "heli.thetta"]}]
    bad_plot = _open_loop(fmus, tmp_path, "bad_plot", **{"output/plots": plots})
    proc = helpers.cli("run", str(bad_plot), cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "output.plots[0] names 'heli.thetta', which is not recorded" in proc.stderr
    assert "did you mean 'heli.theta'" in proc.stderr
    line = next(i for i, text in enumerate(bad_plot.read_text().splitlines(), 1)
                if "heli.thetta" in text)
    assert f"bad_plot.yaml:{line}:" in proc.stderr


def test_realtime_paces_the_run_and_reports_its_figures(fmus, tmp_path):
    path = _open_loop(fmus, tmp_path, "paced", **{"experiment/stop": 0.6})
    proc = helpers.cli("run", str(path), "--out", "out", "--no-progress", "--realtime", "2",
                       cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "real time x2 (catch-up): achieved x" in proc.stdout
    paced = json.loads((tmp_path / "out" / "paced.json").read_text())["realtime"]
    assert paced["factor"] == 2.0 and paced["points"] == 60
    assert paced["achieved_factor"] == pytest.approx(2.0, rel=0.25)   # 0.6 s in about 0.3 s
    assert 0.0 <= paced["jitter_mean"] <= paced["jitter_p99"] <= paced["jitter_max"]
    # without --realtime the JSON has no pacing figures (only its "timing" has seconds)
    helpers.cli("run", str(path), "--out", "fast", "--no-progress", cwd=tmp_path)
    assert "realtime" not in json.loads((tmp_path / "fast" / "paced.json").read_text())


def test_the_fail_policy_stops_a_run_that_cannot_keep_up(fmus, tmp_path):
    path = _open_loop(fmus, tmp_path, "late", **{"experiment/stop": 5.0})
    proc = helpers.cli("run", str(path), "--out", "out", "--no-progress", "--realtime", "1e6",
                       "--overrun", "fail", cwd=tmp_path)
    assert proc.returncode == 1
    assert "real-time over-run at t = " in proc.stdout
    meta = json.loads((tmp_path / "out" / "late.json").read_text())
    assert meta["status"] == "failed" and "over-run" in meta["failure"]
    assert meta["steps"] < 500


def test_the_command_line_offers_the_pacers_policies():
    assert CLI_POLICIES == POLICIES


def test_run_on_a_sweep_file_names_orchestrate_sweep(tmp_path):
    proc = helpers.cli("run", str(ROOT / "scenarios" / "sweep_lw.yaml"), cwd=ROOT)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "sweep_lw.yaml is a sweep file" in proc.stderr
    assert "orchestrate sweep scenarios/sweep_lw.yaml" in proc.stderr
    assert "scenarios/sweep_lw.yaml:" in proc.stderr
