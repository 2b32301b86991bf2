"""The project's benchmarks, measured in one run and printed as one table of ratios:

    python -m benchmarks.run            # the sizes of docs/performance.md (a few minutes)
    python -m benchmarks.run --short    # tiny sizes (under a minute; CI runs this)

(a) the closed loop of three FMUs (1 ms step, 60 s), every value recorded at every step:
    orchestrate against the compiled floor (benchmarks/c_floor.c: a C program that dlopens
    the same binaries and makes exactly the master's FMI calls, recording nothing); their
    trajectories must be identical; also each FMU alone (its set, step and get per step);
(b) the same, recording every 10th step, against the same floor;
(c) the same as (a): the compiled step loop against orchestrate's step loop in Python (and
    benchmarks/floor.py, a hand-written Python loop of the same calls);
(d) the same system exported to SSP (orchestrate.results.ssp_export.export_ssp) and run in libcosim;
(e) the helicopter alone against fmpy.simulate_fmu at the same step, instances kept alive;
(f) right-hand-side evaluations of Helicopter.fmu per simulated second against scipy's
    DOP853 on helirig/reference/model.rhs at the tolerance that gives the same maximum error
    against a tight reference;
(g) a 200-run sweep (scenarios/sweep_montecarlo.yaml) on one and on two dask workers;
(h) the same sweep's runs per second per worker, compiled loop against the Python loop;
(i) a parameter estimation by finite differences of whole simulations against the same fit
    with forward sensitivities (benchmarks/estimation.py);
(j) the estimation of the issue's size (5 parameters, 3 x 20 s of 10 ms data) against 15 s.

Nothing is asserted about the times: the table reports them (docs/performance.md).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks.common import ROOT, Row, best_of, closed_loop_data, find_fmus, seconds
from benchmarks.estimation import bench_estimation

# ---- (a) (b) (c): the closed loop against the compiled floor --------------------------------


def _us(seconds_: float, steps: int) -> str:
    return f"{seconds_ / steps * 1e6:.2f}"


def _closed_loop(fmus: dict[str, Path], stop: float, repeat: int, tmp: Path) -> list[Row]:
    """(a) every value every step and (b) every 10th step, both against the C floor (one
    floor run serves both); (c) the compiled loop against orchestrate's loop in Python.
    The ratios compare step loops: the floor times its loop, orchestrate's runs report
    theirs (RunData.loop_seconds); the whole simulate() call is in the notes."""
    from benchmarks.c_floor import N_OUT, CFloor, NoCompiler, output_columns
    from benchmarks.floor import run_floor
    from orchestrate import Instances, build_system, scenario_from_dict, simulate

    label_a = (f"(a) closed loop, 3 FMUs, 1 ms x {stop:g} s, every value every step: "
               f"orchestrate (compiled loop) / C floor")
    label_b = "(b) the same, recording every 10th step: orchestrate (compiled loop) / C floor"
    label_c = ("(c) the same as (a): orchestrate's compiled loop / orchestrate's loop in "
               "Python (--loop python)")
    data = closed_loop_data(fmus, 0.001, stop)
    every = closed_loop_data(fmus, 0.001, stop, interval=0.01)
    system = build_system(scenario_from_dict(data, name="closed_loop_1ms"))
    system10 = build_system(scenario_from_dict(every, name="closed_loop_1ms_10"))
    try:
        floor = CFloor(fmus, data, tmp / "c_floor")
    except NoCompiler as exc:
        return [Row(label_a, skipped=str(exc)), Row(label_b, skipped=str(exc)),
                Row(label_c, skipped=str(exc))]
    trace = floor.trace()
    n = len(trace) - 1
    cols = output_columns()
    rounds = max(7, repeat)   # cheap runs on a shared machine: best of at least seven
    best = {k: math.inf for k in ("floor", "every", "every_run", "tenth", "tenth_run",
                                  "python", "python_run", "py_floor")}
    same = {"every": True, "tenth": True, "last": True, "python": True, "py_floor": True}
    loops = set()
    with Instances(system) as live, Instances(system10) as live10:
        for r in range(rounds):   # interleaved, so that all see the same machine state
            wall, last = floor.time()
            best["floor"] = min(best["floor"], wall)
            run = simulate(system, live)
            assert run.ok, run.failure
            loops.add(run.loop)
            best["every"] = min(best["every"], run.loop_seconds)
            best["every_run"] = min(best["every_run"], run.wall_time)
            ours = np.column_stack([run.data[c] for c in cols])
            same["every"] &= bool(np.array_equal(ours, trace[:, :N_OUT]))
            same["last"] &= bool(np.array_equal(ours[-1], last))
            run10 = simulate(system10, live10)
            assert run10.ok, run10.failure
            best["tenth"] = min(best["tenth"], run10.loop_seconds)
            best["tenth_run"] = min(best["tenth_run"], run10.wall_time)
            ours10 = np.column_stack([run10.data[c] for c in cols])
            same["tenth"] &= bool(np.array_equal(ours10, trace[::10, :N_OUT]))
            if r >= repeat:       # the Python loops: best of `repeat`
                continue
            py = simulate(system, live, loop="python")
            assert py.ok, py.failure
            best["python"] = min(best["python"], py.loop_seconds)
            best["python_run"] = min(best["python_run"], py.wall_time)
            same["python"] &= py.data.tobytes() == run.data.tobytes()
            py_wall, theta = run_floor(fmus, data)
            best["py_floor"] = min(best["py_floor"], py_wall)
            same["py_floor"] &= bool(np.array_equal(theta, run.data["heli.theta"]))
    alone = floor.alone(rounds)
    fmus_us = ", ".join(f"{name} {_us(s, n)}" for name, (s, _) in alone.items())
    fmus_sum = sum(s for s, _ in alone.values())
    fmus_same = all(ok for _, ok in alone.values())
    identical = same["every"] and same["last"] and fmus_same
    compiled = "" if loops == {"c"} else " (NOT COMPILED: no C compiler?)"
    row_a = Row(label_a, seconds(best["every"]), seconds(best["floor"]),
                f"{best['every'] / best['floor']:.2f}x", "<= 1.3x",
                f"step loops: {_us(best['every'], n)} vs {_us(best['floor'], n)} us per step"
                f"{compiled}, {len(run.columns)} columns every step (whole simulate() "
                f"{seconds(best['every_run'])}); the FMUs alone (set, step, get): {fmus_us} us "
                f"per step (sum {_us(fmus_sum, n)}); trajectories "
                f"{'identical' if identical else 'DIFFER'}",
                value=best["every"] / best["floor"])
    row_b = Row(label_b, seconds(best["tenth"]), seconds(best["floor"]),
                f"{best['tenth'] / best['floor']:.2f}x", "<= 1.3x",
                f"step loops: {_us(best['tenth'], n)} vs {_us(best['floor'], n)} us per step "
                f"(whole simulate() {seconds(best['tenth_run'])}); rows "
                f"{'identical' if same['tenth'] else 'DIFFER'} to every 10th of the floor's",
                value=best["tenth"] / best["floor"])
    row_c = Row(label_c, seconds(best["every"]), seconds(best["python"]),
                f"{best['every'] / best['python']:.2f}x", "(information)",
                f"step loops: {_us(best['every'], n)} vs {_us(best['python'], n)} us per step "
                f"(whole simulate() {seconds(best['every_run'])} vs "
                f"{seconds(best['python_run'])}), results "
                f"{'identical' if same['python'] else 'DIFFER'}; benchmarks/floor.py, a "
                f"hand-written Python loop of the same calls: {_us(best['py_floor'], n)} us "
                f"per step, trajectories {'identical' if same['py_floor'] else 'DIFFER'}",
                value=best["every"] / best["python"])
    return [row_a, row_b, row_c]


# ---- (d) ----------------------------------------------------------------------------------------


def bench_libcosim(fmus: dict[str, Path], stop: float, repeat: int, tmp: Path) -> Row:
    label = f"(d) the same system as SSP in libcosim, 1 ms x {stop:g} s: orchestrate / libcosim"
    try:
        from orchestrate.results.ssp_export import export_ssp
    except ImportError:
        return Row(label, skipped="orchestrate.ssp not available")
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        return Row(label, skipped="libcosimpy not installed")
    from orchestrate import Instances, build_system, scenario_from_dict, simulate

    data = closed_loop_data(fmus, 0.001, stop)
    # libcosim passes no tolerance to fmi2SetupExperiment: both use the FMUs' defaults
    data["experiment"].pop("tolerance", None)
    scenario = scenario_from_dict(data, base_dir=tmp, name="closed_loop_ssp")
    package = export_ssp(scenario, tmp / "closed_loop.ssp")
    log_output_level(CosimLogLevel.ERROR)
    lc_best = math.inf
    for _ in range(repeat):
        execution = CosimExecution.from_ssp_file(str(package), step_size=1_000_000)
        t0 = time.perf_counter()
        ok = execution.simulate_until(round(stop * 1e9))
        lc_best = min(lc_best, time.perf_counter() - t0)
        if not ok or execution.status().current_time != round(stop * 1e9):
            return Row(label, skipped="libcosim did not reach the stop time")
        del execution
    system = build_system(scenario)
    with Instances(system) as live:
        timing, _ = best_of(repeat, lambda: simulate(system, live))
    return Row(label, seconds(timing.best), seconds(lc_best), f"{timing.best / lc_best:.2f}x",
               "< 1 (faster)", "libcosim: its fixed-step (Jacobi) algorithm, no observer; "
               "orchestrate: Gauss-Seidel recording every value at every step; the FMUs' "
               "default tolerance in both", value=timing.best / lc_best)


# ---- (e) ----------------------------------------------------------------------------------------


def bench_fmpy(fmus: dict[str, Path], stop: float, repeat: int) -> Row:
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from orchestrate import Instances, build_system, scenario_from_dict, simulate

    step = 0.001
    start = {"phi": 0.0, "dphi": 0.0, "theta": -2.2293, "dtheta": 0.0, "omega1": 200.0,
             "omega2": -205.3}
    t_switch = stop / 2
    outputs = ["phi", "dphi", "theta", "dtheta", "omega1", "omega2", "F1", "F2", "tau_phi",
               "tau_theta", "E_kin", "E_pot", "E", "p_phi"]
    data = {"fmus": {"heli": {"path": str(fmus["Helicopter"]), "start": start}},
            "stimuli": {"heli.u1": 2.0, "heli.u2": {"type": "step", "time": t_switch,
                                                    "before": -2.854, "after": -3.2}},
            "experiment": {"stop": stop, "step": step},
            "output": {"record": [f"heli.{o}" for o in outputs], "plot": False}}
    system = build_system(scenario_from_dict(data, name="heli_alone"))
    with Instances(system) as live:
        ours, run = best_of(repeat, lambda: simulate(system, live))
    # fmpy: the same instance reused (model_description and fmu_instance given), an input
    # table with the step as a repeated time, the same outputs at every step
    md = fmpy.read_model_description(str(fmus["Helicopter"]))
    folder = fmpy.extract(str(fmus["Helicopter"]))
    signals = np.array([(0.0, 2.0, -2.854), (t_switch, 2.0, -2.854), (t_switch, 2.0, -3.2),
                        (stop, 2.0, -3.2)],
                       dtype=[("time", np.float64), ("u1", np.float64), ("u2", np.float64)])
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="heli")
    slave.instantiate()
    runs = {"n": 0}

    def fmpy_run() -> Any:
        if runs["n"]:
            slave.reset()
        runs["n"] += 1
        return fmpy.simulate_fmu(folder, model_description=md, fmu_instance=slave,
                                 start_time=0.0, stop_time=stop, output_interval=step,
                                 start_values=start, input=signals, output=outputs)

    try:
        theirs, result = best_of(repeat, fmpy_run)
    finally:
        slave.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)
    diff = float(np.max(np.abs(result["theta"] - run.data["heli.theta"])))  # type: ignore[index]
    return Row(f"(e) helicopter alone, 1 ms x {stop:g} s: orchestrate / fmpy.simulate_fmu",
               seconds(ours.best), seconds(theirs.best), f"{ours.best / theirs.best:.2f}x",
               "< 1 (faster)", f"14 outputs every step, instances kept alive in both; theta "
               f"agrees to {diff:.1e} rad", value=ours.best / theirs.best)


# ---- (f) ----------------------------------------------------------------------------------------

CASE_STEPS = ((0.0, 1.5, -2.0), (3.0, 2.5, -3.0), (6.0, 1.0, -1.5))   # voltage steps case


def _scaled_error(x: np.ndarray, ref: np.ndarray) -> float:
    """max over the six states of max |x - ref| / max(1, max |ref|)."""
    scale = np.maximum(1.0, np.max(np.abs(ref), axis=0))
    return float(np.max(np.max(np.abs(x - ref), axis=0) / scale))


def _dop853(t_out: np.ndarray, x0: np.ndarray, tol: float) -> tuple[np.ndarray, int]:
    """The case with DOP853 (rtol = atol = tol), restarted at every input step, sampled
    from its dense output; (states at t_out, right-hand-side evaluations)."""
    from scipy.integrate import solve_ivp

    from helirig.reference.model import Params, rhs

    p = Params()
    edges = [*(s[0] for s in CASE_STEPS), float(t_out[-1])]
    out = np.empty((t_out.size, 6))
    out[0] = x0
    x, nfev = x0, 0
    for (a, u1, u2), b in zip(CASE_STEPS, edges[1:], strict=True):
        if a >= t_out[-1]:
            break
        b = min(b, float(t_out[-1]))
        sol = solve_ivp(lambda t, y, u1=u1, u2=u2: rhs(t, y, u1, u2, p), (a, b), x,
                        method="DOP853", rtol=tol, atol=tol, dense_output=True)
        nfev += sol.nfev
        mask = (t_out > a) & (t_out <= b)
        out[mask] = sol.sol(t_out[mask]).T
        out[t_out == b] = sol.y[:, -1]
        x = sol.y[:, -1]
    return out, nfev


def bench_rhs(fmus: dict[str, Path], stop: float, tmp: Path) -> Row:
    from orchestrate import Instances, build_system, scenario_from_dict, simulate

    step = 0.01
    theta0 = -2.2293
    table = tmp / "voltage_steps.csv"
    table.write_text("time,u1,u2\n" + "".join(f"{t!r},{u1!r},{u2!r}\n"
                                              for t, u1, u2 in CASE_STEPS), encoding="utf-8")
    states = ["phi", "dphi", "theta", "dtheta", "omega1", "omega2"]
    data = {"fmus": {"heli": {"path": str(fmus["Helicopter"]), "start": {"theta": theta0}}},
            "stimuli": {f"heli.{u}": {"type": "table", "file": str(table), "column": u,
                                      "interpolation": "hold"} for u in ("u1", "u2")},
            "experiment": {"stop": stop, "step": step},   # no tolerance: the FMU's default
            "output": {"record": [*(f"heli.{s}" for s in states), "heli.rhs_evaluations"],
                       "plot": False}}
    system = build_system(scenario_from_dict(data, name="voltage_steps"))
    with Instances(system) as live:
        run = simulate(system, live)
    assert run.ok, run.failure
    t_out = run.data["time"]
    fmu_x = np.column_stack([run.data[f"heli.{s}"] for s in states])
    fmu_rate = float(run.data["heli.rhs_evaluations"][-1]) / stop
    x0 = np.array([0.0, 0.0, theta0, 0.0, 0.0, 0.0])
    ref, _ = _dop853(t_out, x0, 1e-13)
    fmu_err = _scaled_error(fmu_x, ref)
    # the loosest DOP853 tolerance (10^(-k/4)) whose error is no larger than the FMU's
    chosen: tuple[float, float, int] | None = None
    for k in range(16, 53):
        tol = 10.0 ** (-k / 4)
        x, nfev = _dop853(t_out, x0, tol)
        err = _scaled_error(x, ref)
        if err <= fmu_err:
            chosen = (tol, err, nfev)
            break
    if chosen is None:
        return Row(f"(f) helicopter RHS evaluations per simulated second, {stop:g} s",
                   skipped="no DOP853 tolerance reached the FMU's error")
    tol, err, nfev = chosen
    scipy_rate = nfev / stop
    return Row("(f) Helicopter.fmu RHS evaluations per simulated second / DOP853, same "
               "max error", f"{fmu_rate:.0f} /s", f"{scipy_rate:.0f} /s",
               f"{fmu_rate / scipy_rate:.2f}x", "(information)",
               f"FMU at its default tolerance, 10 ms steps: max error {fmu_err:.1e}; DOP853 "
               f"rtol=atol={tol:.1e}: {err:.1e} (errors scaled by max(1, |signal|), vs DOP853 "
               f"at 1e-13)", value=fmu_rate / scipy_rate)


# ---- (g) ----------------------------------------------------------------------------------------


def _sweep_files(fmus: dict[str, Path], tmp: Path, count: int, stop: float) -> Path:
    base = yaml.safe_load((ROOT / "scenarios" / "closed_loop.yaml").read_text())
    for entry in base["fmus"].values():
        entry["path"] = str(fmus[Path(entry["path"]).stem])
    (tmp / "closed_loop.yaml").write_text(yaml.safe_dump(base, sort_keys=False))
    sweep = yaml.safe_load((ROOT / "scenarios" / "sweep_montecarlo.yaml").read_text())
    sweep = copy.deepcopy(sweep)
    sweep["samples"]["count"] = count
    sweep["stop"] = stop
    for metric in sweep["metrics"]:   # windows inside the shorter run
        for key in ("start", "end", "time"):
            if key in metric and metric[key] >= stop:
                metric[key] = stop * metric[key] / 20.0
    sweep.pop("output", None)
    path = tmp / "sweep_montecarlo.yaml"
    path.write_text(yaml.safe_dump(sweep, sort_keys=False))
    return path


def bench_sweep(fmus: dict[str, Path], count: int, stop: float, tmp: Path) -> list[Row]:
    """(g) the sweep on one and on two workers (compiled loop); (h) runs per second per
    worker, compiled loop against the Python loop, on one worker."""
    from distributed import Client

    from orchestrate import Instances, simulate
    from orchestrate.sweep import load_sweep, run_sweep
    from orchestrate.sweep.execute import local_cluster

    sweep = load_sweep(_sweep_files(fmus, tmp, count, stop))
    # the compiled loop's library into the cache (as after any earlier run on this machine)
    warm = time.perf_counter()
    with Instances(sweep.system) as live:
        first = simulate(sweep.system, live)
    warm = time.perf_counter() - warm
    walls: dict[tuple[int, str], float] = {}
    tables: dict[tuple[int, str], bytes] = {}
    for n, loop in ((1, "c"), (2, "c"), (1, "python")):
        with local_cluster(n) as cluster, Client(cluster) as client:
            client.run(lambda: None)
            result = run_sweep(sweep, client=client, out_dir=tmp / f"sweep{n}{loop}",
                               plot=False, loop=loop)
            assert result.ok, result.summary()
            walls[(n, loop)] = result.wall_time
            assert result.csv is not None
            tables[(n, loop)] = result.csv.read_bytes()
    same = len(set(tables.values())) == 1

    def per_worker(key: tuple[int, str]) -> float:
        return count / walls[key] / key[0]

    scaling = walls[(1, "c")] / walls[(2, "c")]
    speedup = per_worker((1, "c")) / per_worker((1, "python"))
    return [
        Row(f"(g) {count}-run sweep ({stop:g} s closed loop each, compiled loop): 1 worker / "
            f"2 workers", seconds(walls[(1, "c")]), seconds(walls[(2, "c")]),
            f"{scaling:.2f}x", ">= 1.8x",
            f"{walls[(1, 'c')] / count * 1e3:.1f} ms per run on one worker; clusters started "
            f"and the loop's library built (first run {seconds(warm)}, {first.loop} loop) "
            f"before timing; tables {'identical' if same else 'DIFFER'} (1 and 2 workers, "
            f"compiled and Python loop)", value=scaling),
        Row("(h) the same sweep, runs per second per worker: compiled loop / Python loop "
            "(1 worker)", f"{per_worker((1, 'c')):.1f} /s", f"{per_worker((1, 'python')):.1f} /s",
            f"{speedup:.2f}x", "(information)",
            f"2 workers, compiled loop: {per_worker((2, 'c')):.1f} runs/s per worker",
            value=speedup)]


# ---- the table ----------------------------------------------------------------------------------


def machine() -> str:
    import fmpy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"CPython {platform.python_version()}, fmpy {fmpy.__version__}, numpy "
            f"{np.__version__}")


def table(rows: list[Row]) -> str:
    lines = []
    for row in rows:
        if row.skipped is not None:
            lines.append(f"{row.label}\n    skipped: {row.skipped}")
            continue
        lines.append(f"{row.label}\n    {row.ratio:>8}   ({row.ours} against {row.theirs}; "
                     f"target {row.target})\n    {row.note}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--short", action="store_true",
                        help="tiny sizes: checks that every benchmark runs (CI)")
    parser.add_argument("--fmus", type=Path, metavar="DIR",
                        help="folder with Helicopter.fmu, SensorNoise.fmu, Controller.fmu "
                             "(default: build/, built when missing)")
    parser.add_argument("--repeat", type=int, help="best of N (default 3, short 1)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the rows")
    args = parser.parse_args(argv)
    fmus = find_fmus(args.fmus)
    repeat = args.repeat or (1 if args.short else 3)
    short = args.short
    print(f"python -m benchmarks.run{' --short' if short else ''}: {machine()}", flush=True)
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="benchmarks-") as name:
        tmp = Path(name)
        long, mid = (2.0, 3.0) if short else (60.0, 10.0)
        cases: list[tuple[str, Callable[[], list[Row]]]] = [
            ("(a) (b) (c)", lambda: _closed_loop(fmus, long, repeat, tmp)),
            ("(d)", lambda: [bench_libcosim(fmus, long, repeat, tmp)]),
            ("(e)", lambda: [bench_fmpy(fmus, long, repeat)]),
            ("(f)", lambda: [bench_rhs(fmus, mid, tmp)]),
            ("(g) (h)", lambda: bench_sweep(fmus, 16 if short else 200,
                                            2.0 if short else 20.0, tmp)),
            ("(i) (j)", lambda: bench_estimation(fmus, short)),
        ]
        for tag, case in cases:
            try:
                done = case()
            except Exception as exc:   # a broken benchmark is reported, the others still run
                traceback.print_exc()
                done = [Row(f"{tag} failed", skipped=f"{type(exc).__name__}: {exc}")]
            rows.extend(done)
            print(table(done), flush=True)
    if args.json is not None:
        args.json.write_text(json.dumps([vars(r) for r in rows], indent=2) + "\n")
    return 1 if any(r.label.endswith("failed") for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
