"""Sweeps with third-party FMU behaviours (tests/fmus/): a status per run when an FMU ends a
run early, FMUs that can be instantiated only once per process (a new worker process per
run), and no semaphore leaked by a worker process that is killed."""

from __future__ import annotations

import csv
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest
import yaml

from orchestrate.errors import UserError
from orchestrate.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[3]


def _write(folder: Path, base: dict[str, Any], sweep: dict[str, Any]) -> Path:
    (folder / "base.yaml").write_text(yaml.safe_dump(base, sort_keys=False))
    path = folder / "sweep.yaml"
    path.write_text(yaml.safe_dump({"base": "base.yaml", **sweep}, sort_keys=False))
    return path


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_status_per_run_when_an_fmu_ends_it(tmp_path: Path,
                                            test_fmus: dict[str, Path]) -> None:
    path = _write(tmp_path, {"fmus": {"term": {"path": str(test_fmus["Terminator"])}},
                             "stimuli": {"term.u": 2.0},
                             "experiment": {"stop": 1.0, "step": 0.01}},
                  {"grid": {"term.t_end": [0.3, 5.0, 0.5]},
                   "metrics": [{"name": "x_end", "kind": "final_value", "signal": "term.x"}]})
    result = run_sweep(path, workers=0, out_dir=tmp_path / "out")
    rows = _rows(result.csv)
    assert [r["status"] for r in rows] == ["terminated", "ok", "terminated"]
    # the metric is of the rows up to the end: x = 2 t_end (the run at 5.0 reaches 1.0)
    assert [float(r["x_end"]) for r in rows] == pytest.approx([0.6, 2.0, 1.0])
    assert "term ended the simulation at t = 0.3" in rows[0]["error"]
    assert result.ok and result.n_errors == 0 and result.n_terminated == 2
    assert "1 ok, 2 ended early by an FMU, 0 failed" in result.summary()


def test_once_per_process_fmu_runs_in_a_new_process_per_run(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    path = _write(tmp_path, {"fmus": {"a": {"path": str(test_fmus["OncePerProcess"])}},
                             "experiment": {"stop": 0.1, "step": 0.01}},
                  {"grid": {"a.u": [0.25, -1.5, 3.0]},
                   "metrics": [{"name": "y_end", "kind": "final_value", "signal": "a.y"}]})
    result = run_sweep(path, workers=2, out_dir=tmp_path / "out")
    assert result.ok, result.summary()
    assert "a new one per run" in result.workers
    assert [float(r["y_end"]) for r in _rows(result.csv)] == [0.25, -1.5, 3.0]
    with pytest.raises(UserError) as info:
        run_sweep(path, scheduler="tcp://127.0.0.1:1", out_dir=tmp_path / "out2")
    assert "canBeInstantiatedOnlyOncePerProcess" in info.value.message


def test_killed_worker_process_leaks_no_semaphore(tmp_path: Path,
                                                  test_fmus: dict[str, Path]) -> None:
    """A worker process that is killed after its runs (as dask's nanny may be) leaves
    nothing for multiprocessing's resource tracker to warn about at exit."""
    scenario = _write(tmp_path, {"fmus": {"w": {"path": str(test_fmus["Warner"])}},
                                 "experiment": {"stop": 0.1, "step": 0.01}}, {})
    script = textwrap.dedent(f"""
        import multiprocessing, os, signal

        def worker():
            from orchestrate import load_scenario, build_system, Instances, simulate
            system = build_system(load_scenario({str(scenario.parent / 'base.yaml')!r}))
            with Instances(system) as live:
                assert simulate(system, live).ok
            os.kill(os.getpid(), signal.SIGKILL)

        if __name__ == "__main__":
            p = multiprocessing.get_context("spawn").Process(target=worker)
            p.start(); p.join()
            print("exit code", p.exitcode)
    """)
    (tmp_path / "kill_worker.py").write_text(script)
    proc = subprocess.run([sys.executable, str(tmp_path / "kill_worker.py")],
                          capture_output=True, text=True,
                          timeout=120, cwd=ROOT, env={"PYTHONPATH": str(ROOT),
                                                      "PATH": "/usr/bin:/bin"})
    assert "exit code -9" in proc.stdout, proc.stderr
    assert "leaked semaphore" not in proc.stderr
