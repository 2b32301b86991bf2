"""A complete run: instantiate, run once (:func:`orchestrate.run.runner.simulate`), keep its
files (result files of output.format, <name>.json, run.log, the plot, report.html) and a
summary (``run_system``, ``run_scenario``). Plotting and the report are imported only when
they are asked for."""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrate.errors import OutputError, UserError
from orchestrate.fmi.names import FmuFailure
from orchestrate.paths import display_path
from orchestrate.results import atomic
from orchestrate.results.formats import (
    SUFFIX,
    MissingPyarrow,
    ResultError,
    require_formats,
    write_result,
)
from orchestrate.results.provenance import COMMAND, command_line
from orchestrate.results.run_meta import plot_specs, run_meta, wiring
from orchestrate.run.checks import ENUMERATION, declared_variables
from orchestrate.run.pacing import Pacer
from orchestrate.run.plan import result_columns
from orchestrate.run.recorder import Column
from orchestrate.run.runner import LOG, RunData, empty_data, simulate
from orchestrate.run.signals import signals_from_columns
from orchestrate.run.system import Instances, System, build_system
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.schema import Scenario

if TYPE_CHECKING:
    from orchestrate.run.error_estimate import ErrorEstimate

# ---- complete runs ----------------------------------------------------------------------------


@dataclass
class RunResult(RunData):
    """A run with its files. Paths are None for files that were not written."""

    name: str = ""
    out_dir: Path = field(default_factory=Path)
    png: Path | None = None
    meta: Path | None = None
    log: Path | None = None
    results: list[Path] = field(default_factory=list)    # the result files, CSV first
    report: Path | None = None
    algorithm: str = ""
    order: list[str] = field(default_factory=list)
    n_steps: int = 0
    step: float = 0.0
    error_estimate: ErrorEstimate | None = None   # --error-estimate
    estimate_note: str | None = None              # why there is none, when asked for

    @property
    def csv(self) -> Path | None:
        """The CSV among the result files (None when the output format has no csv)."""
        return next((p for p in self.results if p.suffix == ".csv"), None)

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time (> 1: faster than real time)."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.inf

    def summary(self) -> str:
        if self.ok and self.termination is not None:
            head = (f"{self.name}: terminated by instance {self.termination.instance!r} at "
                    f"t = {self.termination.time!r} after {self.steps} of {self.n_steps} "
                    f"steps of {self.step!r} s ({self.algorithm}: {', '.join(self.order)})\n"
                    f"  {self.termination}")
        elif self.ok:
            head = (f"{self.name}: completed {self.steps} steps of {self.step!r} s "
                    f"({self.algorithm}: {', '.join(self.order)})")
        elif self.interrupted:
            head = f"{self.name}: interrupted after {self.steps} of {self.n_steps} steps"
        else:
            head = (f"{self.name}: FAILED after {self.steps} of {self.n_steps} steps\n"
                    f"  {self.failure or self.overrun}")
        files = [*self.results, *(p for p in (self.png, self.meta, self.log, self.report)
                             if p is not None)]
        lines = [head,
                 f"  simulated time  {self.simulated_time:.6g} s",
                 f"  wall time       {self.wall_time:.3f} s (real-time factor "
                 f"{self.real_time_factor:.3g})"]
        if self.loop_note:
            lines.append(f"  step loop       {self.loop_note}")
        if self.pacing is not None:
            lines.append(f"  {self.pacing.summary()}")
        if self.retries:
            lines.append(f"  retried steps   {self.retries} discarded macro steps, rolled back "
                         f"and retried in halves")
        if self.warnings:
            counts = "; ".join(f"{inst}: " + ", ".join(f"{fn} {n}" for fn, n in calls.items())
                               for inst, calls in self.warnings.items())
            total = sum(sum(c.values()) for c in self.warnings.values())
            lines.append(f"  warnings        {total} calls returned Warning ({counts}; "
                         f"messages in run.log)")
        if self.error_estimate is not None:
            lines.extend(self.error_estimate.summary_lines())
        elif self.estimate_note:
            lines.append(f"  error estimate  none: {self.estimate_note}")
        if files:
            lines.append(f"  results         {display_path(files[0])} ({len(self.data)} rows x "
                         f"{len(self.columns)} columns)")
            lines.extend(f"                  {display_path(p)}" for p in files[1:])
        return "\n".join(lines)




def out_dir_for(scenario: Scenario, out_dir: str | Path | None) -> Path:
    """--out (relative to the current directory) > output.dir (relative to the scenario file)
    > results/<scenario name>/ in the current directory."""
    if out_dir is not None:
        return Path(out_dir).resolve()
    if scenario.output.dir is not None:
        return (scenario.base_dir / scenario.output.dir).resolve()
    return (Path.cwd() / "results" / scenario.name).resolve()


def _column_meta(system: System, column: Column) -> dict[str, object]:
    """A column in the JSON: name, type, unit, causality; an Enumeration's item names."""
    out: dict[str, object] = {"name": column.name, "type": column.type, "unit": column.unit,
                              "causality": column.causality}
    inst, _, var = column.name.partition(".")
    if inst in system.instances:
        declared = declared_variables(system.instances[inst].model).get(var)
        if declared is not None and declared.type == ENUMERATION:
            out["enumeration"] = {"type": declared.type_name,
                                  "items": {name: value for name, value in declared.items}}
    return out


def _meta(system: System, run: RunData, files: list[Path]) -> dict[str, object]:
    failure = run.failure or run.overrun
    ended = run.termination
    meta: dict[str, object] = {
        "scenario": system.scenario.file.name if system.scenario.file else system.name,
        "status": run.status,
        "failure": None if failure is None else str(failure),
        "terminated_by": None if ended is None else {
            "instance": ended.instance, "time": ended.time,
            "last_successful_time": ended.last_successful_time},
        "retried_steps": run.retries,
        "warnings": run.warnings,
        "algorithm": system.algorithm,
        "order": system.order,
        "start": system.start, "stop": system.stop, "step": system.step,
        "output_interval": system.step * system.record_every,
        "columns": [_column_meta(system, c) for c in run.columns],
        "steps": run.steps, "n_steps": system.n_steps,
        "files": {path.suffix[1:]: path.name for path in files},
    }
    if run.pacing is not None:        # wall-clock figures: only when asked for
        meta["realtime"] = run.pacing.as_dict()
    meta.update(run_meta(system))
    meta["timing"] = run.timing   # seconds: the only entry that changes from run to run
    return meta


class _LogFile(logging.FileHandler):
    """run.log: kept as far as the disk lets it be written (no traceback when it is full)."""

    def handleError(self, record: logging.LogRecord) -> None:
        pass


class _RunLog:
    """Everything the orchestrator and the FMUs log goes to <out>/run.log during a run."""

    def __init__(self, path: Path):
        self.handler = _LogFile(path, mode="w", encoding="utf-8")
        self.handler.setFormatter(logging.Formatter("%(levelname)-8s %(name)s: %(message)s"))
        self.handler.setLevel(logging.DEBUG)
        self.previous = LOG.level

    def __enter__(self) -> _RunLog:
        LOG.addHandler(self.handler)
        LOG.setLevel(logging.DEBUG)
        return self

    def __exit__(self, kind: object, exc: BaseException | None, tb: object) -> None:
        if isinstance(exc, OutputError):   # the command line says it too (exit status 1)
            self.handler.handle(LOG.makeRecord(LOG.name, logging.ERROR, __file__, 0, "%s",
                                               (exc,), None))
        LOG.removeHandler(self.handler)
        LOG.setLevel(self.previous)
        self.handler.close()


def _estimate(system: System, live: Instances, run: RunData, progress: bool,
              loop: str = "c") -> tuple[ErrorEstimate | None, str | None]:
    """The second run at step/2 on the same instances and the estimate (or why not)."""
    if not run.ok:
        return None, "the run at the chosen step did not complete"
    from orchestrate.run.error_estimate import estimate, half_step

    LOG.info("error estimate: the same system at step %r", system.step / 2)
    fine = simulate(half_step(system), live, progress=progress, loop=loop)
    if not fine.ok:
        return None, f"the run at step/2 did not complete: {fine.failure or 'interrupted'}"
    units = {c.name: c.unit for c in run.columns}
    return estimate(run.data, fine.data, units, system.step), None


def run_system(system: System, out_dir: str | Path | None = None, *,
               plot: bool | None = None, progress: bool = False, report: bool = False,
               pacer: Pacer | None = None, error_estimate: bool = False, loop: str = "c"
               ) -> RunResult:
    """Instantiate, run once, write the result file(s) of output.format (<name>.csv by
    default), <name>.png, <name>.json, run.log and with report=True report.html; with
    error_estimate, run again at step/2 (not paced) and estimate the coupling error
    (estimate.py)."""
    out = out_dir_for(system.scenario, out_dir)
    formats = system.scenario.output.formats
    try:
        require_formats(formats)
    except MissingPyarrow as exc:
        raise UserError(str(exc), system.scenario.where("output", "format"),
                        "pip install pyarrow, or choose csv or mat") from None
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "run.log").touch()
    except OSError as exc:
        where = system.scenario.where("output", "dir") if out_dir is None else None
        raise UserError(f"cannot write the results to {out}: {exc.strerror or exc}", where,
                        "choose another folder with --out DIR") from None
    log_path = out / "run.log"
    with _RunLog(log_path):
        LOG.info("%s%s", COMMAND, command_line())
        LOG.info("scenario %s: %d instances, %s, order %s, %d steps of %r s", system.name,
                 len(system.instances), system.algorithm, " -> ".join(system.order),
                 system.n_steps, system.step)
        wall = time.perf_counter()
        found: tuple[ErrorEstimate | None, str | None] = (None, None)
        try:
            with Instances(system) as live:
                run = simulate(system, live, progress=progress, pacer=pacer, loop=loop)
                run.wall_time = time.perf_counter() - wall
                if error_estimate:
                    found = _estimate(system, live, run, progress, loop)
        except FmuFailure as failure:   # instantiation failed
            columns = result_columns(system)
            run = RunData(data=empty_data(columns), columns=columns, failure=failure,
                          loop=loop)
            run.wall_time = time.perf_counter() - wall
        result = RunResult(**vars(run), name=system.name, out_dir=out, log=log_path,
                           algorithm=system.algorithm, order=list(system.order),
                           n_steps=system.n_steps, step=system.step,
                           error_estimate=found[0], estimate_note=found[1])
        signals = signals_from_columns(run.columns)
        for fmt in formats:
            path = out / f"{system.name}{SUFFIX[fmt]}"
            try:
                write_result(path, run.data, signals)
            except ResultError as exc:
                raise UserError(str(exc), system.scenario.where("output", "format"),
                                "rename the instance, or choose csv or parquet") from None
            result.results.append(path)
        result.meta = out / f"{system.name}.json"
        meta = _meta(system, run, result.results)
        if error_estimate:
            meta["error_estimate"] = (found[0].as_dict() if found[0] is not None
                                      else {"none": found[1]})
        atomic.write_text(result.meta, json.dumps(meta, indent=2) + "\n")
        if (system.scenario.output.plot if plot is None else plot) and len(run.data) > 1:
            from orchestrate.results.panel_plot import plot_by_meaning  # matplotlib

            result.png = out / f"{system.name}.png"
            plot_by_meaning(run.data, signals, wiring(system), plot_specs(system), result.png,
                            title=system.name)
        if run.failure is not None or run.overrun is not None:
            LOG.error("%s", run.failure or run.overrun)
        if report:
            from orchestrate.results.report.html import REPORT

            result.report = out / REPORT
        LOG.info("%s", result.summary())
    if report:       # after run.log is closed: the report shows its last lines
        from orchestrate.results.report.folder import write_dir_report  # matplotlib

        write_dir_report(out)
    return result


def run_scenario(scenario: Scenario | str | Path, out_dir: str | Path | None = None, *,
                 plot: bool | None = None, progress: bool = False, report: bool = False,
                 pacer: Pacer | None = None, error_estimate: bool = False, loop: str = "c"
                 ) -> RunResult:
    """Load (if given a path), validate against the FMUs, run, write the result files.
    UserError for mistakes in the scenario; an FMU failure is reported in the result."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return run_system(build_system(scenario), out_dir, plot=plot, progress=progress,
                      report=report, pacer=pacer, error_estimate=error_estimate, loop=loop)
