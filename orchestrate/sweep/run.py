"""Running a parameter or Monte-Carlo sweep of a scenario on dask.distributed: a base scenario,
a grid and/or random samples of parameters, metrics per run, one table (CSV, Parquet), the
trajectories asked for and a summary plot. Runs go to an embedded LocalCluster (--workers N,
default: one per core), to an existing cluster (--scheduler ADDRESS) or, with --workers 0,
one after another in this process. The sweep file format is documented in docs/sweeps.md.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from orchestrate.errors import UserError
from orchestrate.fmi.fmu_io import extract, remove_extracted
from orchestrate.paths import display_path
from orchestrate.sweep.checks import Sweep, load_sweep, variable_type
from orchestrate.sweep.execute import (
    RunRecord,
    dask_client,
    make_job,
    n_workers_of,
    run_in_own_processes,
    run_in_process,
    run_on_dask,
)
from orchestrate.sweep.table import (
    Cell,
    have_pyarrow,
    plot_summary,
    table_columns,
    table_rows,
    trajectory_arrays,
    write_csv,
    write_npz,
    write_parquet,
)


@dataclass
class SweepResult:
    """A completed sweep: the table (rows by run index), the records and the files."""

    name: str
    out_dir: Path
    columns: list[str]
    rows: list[list[Cell]]
    records: dict[int, RunRecord]
    workers: str
    wall_time: float = 0.0
    csv: Path | None = None
    parquet: Path | None = None
    npz: Path | None = None
    png: Path | None = None
    metric_names: list[str] = field(default_factory=list)

    @property
    def n_runs(self) -> int:
        return len(self.rows)

    @property
    def n_errors(self) -> int:
        return sum(1 for r in self.records.values() if r.failed)

    @property
    def n_terminated(self) -> int:
        return sum(1 for r in self.records.values() if r.status == "terminated")

    @property
    def ok(self) -> bool:
        return self.n_errors == 0

    def column(self, name: str) -> list[Cell]:
        j = self.columns.index(name)
        return [row[j] for row in self.rows]

    def summary(self) -> str:
        lines = [f"{self.name}: {self.n_runs} runs on {self.workers}: "
                 f"{self.n_runs - self.n_errors - self.n_terminated} ok, "
                 + (f"{self.n_terminated} ended early by an FMU, " if self.n_terminated
                    else "") + f"{self.n_errors} failed",
                 f"  wall time  {self.wall_time:.3f} s "
                 f"({self.wall_time / max(1, self.n_runs):.3g} s per run)"]
        if self.metric_names:
            lines.append(f"  {'metric':<24}{'min':>12}{'median':>12}{'max':>12}")
            for name in self.metric_names:
                values = [float(v) for v in self.column(name)  # type: ignore[arg-type]
                          if isinstance(v, float) and math.isfinite(v)]
                if values:
                    values.sort()
                    mid = values[len(values) // 2] if len(values) % 2 else 0.5 * (
                        values[len(values) // 2 - 1] + values[len(values) // 2])
                    lines.append(f"  {name:<24}{values[0]:>12.4g}{mid:>12.4g}"
                                 f"{values[-1]:>12.4g}")
                else:
                    lines.append(f"  {name:<24}{'(no finite value)':>36}")
        notes = sorted({r.loop_note for r in self.records.values() if r.loop_note})
        lines.extend(f"  step loop  {note}" for note in notes)   # once, not once per run
        failed = [r for r in sorted(self.records.values(), key=lambda r: r.index) if r.failed]
        for rec in failed[:3]:
            lines.append(f"  run {rec.index} failed: {rec.error}")
        if len(failed) > 3:
            lines.append(f"  ... and {len(failed) - 3} more (see the table)")
        files = [p for p in (self.csv, self.parquet, self.npz, self.png) if p is not None]
        if files:
            lines.append(f"  results    {display_path(files[0])}")
            lines.extend(f"             {display_path(p)}" for p in files[1:])
        return "\n".join(lines)


def _check_fmus(sweep: Sweep) -> None:
    """Each FMU's archive and library checked here, once, before any worker gets it
    (fmi/archive.py, fmi/binary.py): a hostile FMU is one message, not a failure per run."""
    models = {inst.model.path: inst.model for inst in sweep.system.instances.values()}
    for model in models.values():
        remove_extracted(extract(model))


def run_sweep(sweep: Sweep | str | Path, *, workers: int | None = None,
              scheduler: str | None = None, client: object | None = None,
              out_dir: str | Path | None = None, plot: bool | None = None,
              progress: bool = False, batch_size: int | None = None,
              on_batch: Callable[[int, int], None] | None = None, loop: str = "c"
              ) -> SweepResult:
    """Run every run of the sweep and write its table, trajectories and plot.

    Where the runs go: ``client`` (a distributed.Client you manage), else ``scheduler`` (the
    address of a running dask scheduler), else an embedded LocalCluster with ``workers``
    processes (default: one per core); ``workers=0`` runs them in this process without
    dask. ``on_batch(done, total)`` is called after every completed batch. ``loop``: the
    runs' step loop, "c" (compiled, on each worker; Python where no C compiler is found) or
    "python"."""
    if not hasattr(sweep, "runs"):
        sweep = load_sweep(sweep)  # type: ignore[arg-type]
    assert not isinstance(sweep, str | Path)
    if workers is not None and workers < 0:
        raise UserError(f"--workers {workers}: the number of workers cannot be negative",
                        None, "give 0 (in this process) or more")
    if batch_size is not None and batch_size < 1:
        raise UserError(f"--batch-size {batch_size} is not positive", None, "give 1 or more")
    out = sweep.out_dir(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot write the results to {out}: {exc.strerror or exc}",
                        sweep.where("output", "dir") if out_dir is None else None,
                        "choose another folder with --out DIR") from None
    _check_fmus(sweep)
    job = make_job(sweep, loop)
    runs = sweep.runs
    bar = _bar(len(runs), sweep.name, progress)

    def done(n: int, total: int) -> None:
        bar.update(n - bar.n)
        if on_batch is not None:
            on_batch(n, total)

    wall = time.perf_counter()
    try:
        if any(inst.model.once_per_process for inst in sweep.system.instances.values()):
            if client is not None or scheduler is not None:
                raise UserError("the system has an FMU that can be instantiated only once "
                                "per process (canBeInstantiatedOnlyOncePerProcess=\"true\"); "
                                "its runs need worker processes of their own", None,
                                "leave out --scheduler: the sweep then starts one local "
                                "process per run")
            n = workers or os.cpu_count() or 1
            where = f"{n} local processes, a new one per run (canBeInstantiatedOnlyOncePerProcess)"
            records = run_in_own_processes(job, runs, n, done)
        elif client is not None or scheduler is not None or workers != 0:
            if client is not None:
                n = n_workers_of(client)
                where = f"{n} dask workers"
                records = run_on_dask(client, job, runs, batch_size, done)
            else:
                with dask_client(workers, scheduler) as own:
                    n = n_workers_of(own)
                    where = (f"{n} dask workers at {scheduler}" if scheduler
                             else f"a local cluster of {n} workers")
                    records = run_on_dask(own, job, runs, batch_size, done)
        else:
            where = "this process"
            records = run_in_process(job, runs, batch_size, done)
    finally:
        bar.close()
    wall = time.perf_counter() - wall
    return _write(sweep, records, out, where, wall, plot)


def _bar(total: int, name: str, enabled: bool):  # type: ignore[no-untyped-def]  # noqa: ANN202
    return tqdm(total=total, unit="run", leave=False, file=sys.stderr, desc=name,
                disable=None if enabled else True, dynamic_ncols=True)


def _write(sweep: Sweep, records: dict[int, RunRecord], out: Path, where: str, wall: float,
           plot: bool | None) -> SweepResult:
    metric_names = [m.name for m in sweep.spec.metrics]
    columns = table_columns(sweep.parameters, metric_names)
    rows = table_rows(sweep.runs, records, sweep.parameters, metric_names)
    result = SweepResult(sweep.name, out, columns, rows, records, where, wall,
                         metric_names=metric_names)
    result.csv = write_csv(out / f"{sweep.name}.csv", columns, rows)
    if sweep.spec.output.parquet and have_pyarrow():
        types = {"run": "Integer", **{p: variable_type(sweep.system, p)
                                      for p in sweep.parameters},
                 **dict.fromkeys(metric_names, "Real")}
        result.parquet = write_parquet(out / f"{sweep.name}.parquet", columns, rows, types)
    signals = list(sweep.spec.trajectories)
    arrays = trajectory_arrays(sweep.runs, records, signals) if signals else {}
    if signals:
        result.npz = write_npz(out / f"{sweep.name}_trajectories.npz", arrays)
    if (sweep.spec.output.plot if plot is None else plot) and (signals or metric_names):
        units = {}
        for name in signals:
            inst, var = name.split(".", 1)
            units[name] = sweep.system.instances[inst].model.variables[var].unit
        ok = [records[r.index].ok for r in sweep.runs]
        values = {m: [float(v) if isinstance(v, float) else math.nan  # type: ignore[arg-type]
                      for v in result.column(m)] for m in metric_names}
        values = {m: [v if good else math.nan for v, good in zip(vs, ok, strict=True)]
                  for m, vs in values.items()}
        result.png = plot_summary(out / f"{sweep.name}.png", sweep.name, arrays, signals,
                                  values, ok, units)
    return result
