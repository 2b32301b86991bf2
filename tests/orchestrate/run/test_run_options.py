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


RUN_LOADS_NOT = ("matplotlib", "dask", "distributed", "tqdm", "scipy", "pyarrow",
                 "numpy.ma", "orchestrate.scenario.ssp", "orchestrate.run.error_estimate",
                 "orchestrate.results.report", "orchestrate.results.panel_plot")


def test_run_no_plot_imports_only_what_it_uses(fmus, tmp_path):
    """`run --no-plot` of a short scenario (the progress bar on: it would appear after a
    second) loads no plotting, report, SSP, sweep, error-estimate or progress-bar module;
    `--report` loads plotting."""
    import subprocess
    import sys

    path = scenario_file("closed_loop", fmus, tmp_path, **{"experiment/stop": 1.0})
    code = ("import sys, contextlib, io\n"
            "from orchestrate.cli import main\n"
            "sys.argv = ['orchestrate', *sys.argv[1:]]\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    code = main()\n"
            "print(' '.join(sorted(sys.modules)))\n"
            "sys.exit(code)\n")

    def loaded(*args: str) -> set[str]:
        proc = subprocess.run([sys.executable, "-c", code, "run", str(path), *args],
                              capture_output=True, text=True, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        return set(proc.stdout.split())

    def prefixes(modules: set[str]) -> set[str]:
        return {p for p in RUN_LOADS_NOT for m in modules if m == p or m.startswith(p + ".")}

    plain = loaded("--no-plot", "--out", str(tmp_path / "plain"))
    assert {"numpy", "pydantic", "fmpy", "orchestrate.fmi.v2"} <= plain
    assert prefixes(plain) == set()
    reported = loaded("--report", "--out", str(tmp_path / "reported"))
    assert {"matplotlib", "orchestrate.results.report"} <= prefixes(reported)


def test_the_progress_bar_appears_after_its_delay_with_the_steps_so_far(monkeypatch):
    from types import SimpleNamespace

    from orchestrate.run import runner

    system = SimpleNamespace(n_steps=100, name="s")
    bar = runner._Progress(system)  # type: ignore[arg-type]
    bar.update(3)
    assert bar.bar is None                    # within the delay: no bar, no tqdm
    monkeypatch.setattr(runner, "BAR_DELAY", 0.0)
    bar.update(4)
    assert bar.bar is not None and bar.bar.n == 7 and bar.bar.total == 100
    bar.update(5)
    assert bar.done == 12     # (a bar on no terminal is disabled, as tqdm's disable=None says)
    bar.close()
