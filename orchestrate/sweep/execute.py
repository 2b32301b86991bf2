"""Running a sweep's runs: in batches on dask.distributed workers, or in this process.

What a worker gets is a :class:`Job`, scattered once to every worker: the validated system
(pickled; its FMU paths are the client's) and the bytes of each FMU file, keyed by their
SHA-256. A worker process writes each FMU once into its own temporary folder, builds the
system on those copies and keeps the instances alive across runs and batches (reset
between runs); a new job (another sweep) replaces them. So nothing depends on a path that
exists only on the client's machine.

A task is a batch of runs; each returns its records keyed by run index, so a batch that
dask runs again (its worker died) gives the same records, and the client keeps one record
per run index. Every run is deterministic (fixed seeds, resets), so which worker runs it
and in which order does not change its result.

dask is imported inside the functions that need it: ``--workers 0`` runs without it.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import importlib.util
import logging
import math
import os
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.errors import UserError
from orchestrate.fmi.names import FmuFailure
from orchestrate.results import metrics as figures
from orchestrate.run.runner import RunData, simulate
from orchestrate.run.system import Instances, System
from orchestrate.sweep.checks import Sweep
from orchestrate.sweep.spec import (
    ExtremeMetric,
    FinalValueMetric,
    Metric,
    PeakAbsMetric,
    PeakDeviationMetric,
    RmsErrorMetric,
    Run,
    SaturationMetric,
    StdMetric,
    StepMetric,
)
from orchestrate.sweep.start import StartFrom, start_overrides

LOG = logging.getLogger("orchestrate.sweep")


@dataclass(frozen=True)
class RunRecord:
    """What one run gives the table: status ok, terminated (an FMU ended the run early;
    the metrics are of the rows up to then) or error, the error or termination text, the
    metrics (NaN when the run failed) and, when asked for, the recorded trajectories (time
    first)."""

    index: int
    status: str
    error: str
    metrics: dict[str, float]
    trajectories: dict[str, NDArray[np.generic]] | None = None
    loop_note: str | None = None     # why the run's step loop ran in Python (no C compiler)

    @property
    def ok(self) -> bool:
        """The run completed."""
        return self.status == "ok"

    @property
    def failed(self) -> bool:
        return self.status == "error"


@dataclass(frozen=True)
class Job:
    """Everything a worker needs for the runs of one sweep."""

    key: str                                  # content hash: FMUs, system, metrics
    system: System
    fmus: dict[str, bytes]                    # sha256 -> file contents
    files: dict[str, tuple[str, str]]         # FMU path on the client -> (sha256, file name)
    metrics: tuple[Metric, ...]
    trajectories: tuple[str, ...]
    loop: str = "c"                           # the runs' step loop: "c" or "python"
    start: StartFrom | None = None            # where every run starts (start_from)


def make_job(sweep: Sweep, loop: str = "c") -> Job:
    fmus: dict[str, bytes] = {}
    files: dict[str, tuple[str, str]] = {}
    for inst in sweep.system.instances.values():
        path = inst.model.path
        if str(path) in files:
            continue
        data = path.read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        fmus[digest] = data
        files[str(path)] = (digest, path.name)
    hasher = hashlib.sha256()
    for digest in sorted(fmus):
        hasher.update(digest.encode())
    hasher.update(sweep.scenario.model_dump_json().encode())
    hasher.update(repr(sweep.record).encode())
    for metric in sweep.spec.metrics:
        hasher.update(metric.model_dump_json().encode())
    hasher.update(repr(sweep.spec.trajectories).encode())
    hasher.update(loop.encode())
    if sweep.start is not None:
        hasher.update(sweep.start.key().encode())
    return Job(hasher.hexdigest(), sweep.system, fmus, files, tuple(sweep.spec.metrics),
               tuple(sweep.spec.trajectories), loop, sweep.start)


# ---- metrics ---------------------------------------------------------------------------------


def evaluate(metric: Metric, data: NDArray[np.void], system: System) -> float:
    """The value of one metric on a complete run."""
    t = np.asarray(data["time"], dtype=np.float64)
    y = np.asarray(data[metric.signal], dtype=np.float64)
    if isinstance(metric, RmsErrorMetric | PeakAbsMetric | PeakDeviationMetric
                  | ExtremeMetric | StdMetric):
        start = system.start if metric.start is None else metric.start
        end = system.stop if metric.end is None else metric.end
        if isinstance(metric, ExtremeMetric):
            extreme = figures.minimum if metric.kind == "min" else figures.maximum
            return extreme(t, y, start, end)
        if isinstance(metric, StdMetric):
            return figures.std_deviation(t, y, start, end)
        if isinstance(metric, RmsErrorMetric):
            ref = metric.reference
            reference = (np.asarray(data[ref], dtype=np.float64) if isinstance(ref, str)
                         else np.full_like(t, ref))
            return figures.rms_error(t, y, reference, start, end)
        around = metric.around if isinstance(metric, PeakDeviationMetric) else 0.0
        return figures.peak_deviation(t, y, start, end, around)
    if isinstance(metric, StepMetric):
        step = figures.step_response(t, y, metric.time, metric.before, metric.after,
                                     end=metric.end, band=metric.band)
        return float(step.as_dict()[metric.kind])
    if isinstance(metric, SaturationMetric):
        return figures.saturation_time(t, y, metric.low, metric.high)
    if isinstance(metric, FinalValueMetric):
        return float(y[-1])
    raise TypeError(type(metric).__name__)  # pragma: no cover - the schema admits no other


def _record(job: Job, system: System, run: Run, data: RunData) -> RunRecord:
    trajectories = None
    if job.trajectories:
        trajectories = {"time": np.array(data.data["time"])}
        trajectories.update({name: np.array(data.data[name]) for name in job.trajectories})
    nan = {m.name: math.nan for m in job.metrics}
    note = data.loop_note
    if not data.ok:
        text = str(data.failure) if data.failure is not None else "interrupted"
        return RunRecord(run.index, "error", text, nan, trajectories, note)
    values: dict[str, float] = {}
    for metric in job.metrics:
        try:
            values[metric.name] = evaluate(metric, data.data, system)
        except (ValueError, IndexError, FloatingPointError) as exc:
            return RunRecord(run.index, "error", f"metric {metric.name}: {exc}", nan,
                             trajectories, note)
    if data.termination is not None:
        return RunRecord(run.index, "terminated", str(data.termination), values,
                         trajectories, note)
    return RunRecord(run.index, "ok", "", values, trajectories, note)


# ---- the worker side -----------------------------------------------------------------------


_FOLDER: list[Path] = []


def _fmu_folder() -> Path:
    """This process's folder for FMU copies: in a dask worker its local directory (which
    dask removes with the worker, also after a crash), else a temporary folder removed at
    exit."""
    if not _FOLDER:
        try:
            if "distributed" not in sys.modules:   # a dask worker has it loaded already
                raise ImportError("not in a dask worker")
            from distributed import get_worker

            folder = Path(get_worker().local_directory) / "orchestrate-fmus"
            folder.mkdir(parents=True, exist_ok=True)
        except (ImportError, ValueError):   # not inside a dask worker
            folder = Path(tempfile.mkdtemp(prefix=f"orchestrate-sweep-{os.getpid()}-"))
            atexit.register(shutil.rmtree, folder, True)
        _FOLDER.append(folder)
    return _FOLDER[0]


def local_system(job: Job) -> System:
    """job.system on this process's copies of the FMU files (written once per file)."""
    folder = _fmu_folder()
    local: dict[str, Path] = {}
    for client_path, (digest, name) in job.files.items():
        target = folder / digest / name
        if not target.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_suffix(".part")
            partial.write_bytes(job.fmus[digest])
            partial.replace(target)
        local[client_path] = target
    system = job.system
    instances = {name: replace(inst, model=replace(inst.model, path=local[str(inst.model.path)]))
                 for name, inst in system.instances.items()}
    return replace(system, instances=instances)


class _Worker:
    """The live instances of one job in this process."""

    def __init__(self, job: Job):
        self.key = job.key
        self.system = local_system(job)
        self.live: Instances | None = None

    def instances(self) -> Instances:
        if self.live is None:
            self.live = Instances(self.system)
        return self.live

    def close(self) -> None:
        if self.live is not None:
            self.live.close()
            self.live = None

    def run(self, job: Job, run: Run) -> RunRecord:
        if job.start is not None and job.start.kind == "trim":
            # the trim's FMU instance replaces the logger of fmpy's native log proxy (one per
            # process) and takes it with it when freed: the live instances come after it
            self.close()
        try:
            overrides = start_overrides(job.start, self.system, run.values)
        except UserError as exc:
            return RunRecord(run.index, "error", exc.message,
                             {m.name: math.nan for m in job.metrics})
        for attempt in (1, 2):
            try:
                live = self.instances()
            except FmuFailure as exc:   # instantiation failed
                return RunRecord(run.index, "error", str(exc),
                                 {m.name: math.nan for m in job.metrics})
            try:
                data = simulate(self.system, live, overrides=overrides, loop=job.loop)
            except FmuFailure as exc:
                # the reset failed (e.g. after Fatal): new instances, then the run once more
                self.close()
                if attempt == 2:
                    return RunRecord(run.index, "error", str(exc),
                                     {m.name: math.nan for m in job.metrics})
                continue
            except UserError as exc:
                return RunRecord(run.index, "error", exc.message,
                                 {m.name: math.nan for m in job.metrics})
            return _record(job, self.system, run, data)
        raise AssertionError("unreachable")  # pragma: no cover


_WORKER: list[_Worker] = []


def _worker_for(job: Job) -> _Worker:
    if _WORKER and _WORKER[0].key == job.key:
        return _WORKER[0]
    while _WORKER:
        _WORKER.pop().close()
    worker = _Worker(job)
    _WORKER.append(worker)
    return worker


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """FMU log messages of failing runs end up in the table; keep them off the console."""
    log = logging.getLogger("orchestrate")
    saved = log.level
    if log.level < logging.CRITICAL and not log.handlers:
        log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(saved)


def run_batch(job: Job, runs: Sequence[Run]) -> list[RunRecord]:
    """A dask task: the runs of one batch on this process's live instances."""
    worker = _worker_for(job)
    with _quiet():
        return [worker.run(job, run) for run in runs]


def release() -> None:
    """Free this process's live instances (the in-process mode calls it at the end)."""
    while _WORKER:
        _WORKER.pop().close()


def run_alone(job: Job, run: Run) -> list[RunRecord]:
    """One run in a worker process of its own (FMUs that can be instantiated only once per
    process): the process ends after it (run_in_own_processes)."""
    try:
        return run_batch(job, [run])
    finally:
        release()


def _has_orchestrate() -> bool:
    return importlib.util.find_spec("orchestrate.sweep.execute") is not None


# ---- the client side ---------------------------------------------------------------------------

Progress = Callable[[int, int], None]   # (runs done, runs in all)


def batches_of(runs: Sequence[Run], size: int) -> list[list[Run]]:
    return [list(runs[i:i + size]) for i in range(0, len(runs), size)]


def guided_batches(runs: Sequence[Run], n_workers: int) -> list[list[Run]]:
    """Batches that shrink towards the end (each a quarter of what is left per worker):
    few tasks, and the workers finish together."""
    out: list[list[Run]] = []
    i = 0
    while i < len(runs):
        size = max(1, math.ceil((len(runs) - i) / (4 * max(1, n_workers))))
        out.append(list(runs[i:i + size]))
        i += size
    return out


def _failed(batch: Sequence[Run], job: Job, text: str) -> list[RunRecord]:
    return [RunRecord(run.index, "error", text, {m.name: math.nan for m in job.metrics})
            for run in batch]


def run_in_process(job: Job, runs: Sequence[Run], batch_size: int | None = None,
                   on_batch: Progress | None = None) -> dict[int, RunRecord]:
    """The batches one after another in this process (--workers 0)."""
    records: dict[int, RunRecord] = {}
    batches = batches_of(runs, batch_size) if batch_size else guided_batches(runs, 1)
    try:
        for batch in batches:
            for rec in run_batch(job, batch):
                records.setdefault(rec.index, rec)
            if on_batch is not None:
                on_batch(len(records), len(runs))
    finally:
        release()
    return records


def run_in_own_processes(job: Job, runs: Sequence[Run], workers: int,
                         on_batch: Progress | None = None) -> dict[int, RunRecord]:
    """Every run in a new worker process (at most `workers` at a time; spawned, one task
    per process), for systems with an FMU that can be instantiated only once per process:
    no process instantiates such an FMU twice."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    records: dict[int, RunRecord] = {}
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=context,
                             max_tasks_per_child=1) as pool:
        futures = {pool.submit(run_alone, job, run): run for run in runs}
        for future in as_completed(futures):
            try:
                got = future.result()
            except Exception as exc:  # the worker process died
                got = _failed([futures[future]], job,
                              f"the run's worker process failed: {type(exc).__name__}: {exc}")
            for rec in got:
                records.setdefault(rec.index, rec)
            if on_batch is not None:
                on_batch(len(records), len(runs))
    return records


def _ensure_code(client: Any) -> None:
    """Workers that cannot import orchestrate get the package as a zip (upload_file)."""
    have = client.run(_has_orchestrate)
    if all(have.values()):
        return
    package = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        archive = Path(tmp) / "orchestrate_code.zip"
        with zipfile.ZipFile(archive, "w") as zf:
            for file in sorted(package.rglob("*.py")):
                zf.write(file, f"orchestrate/{file.relative_to(package).as_posix()}")
        client.upload_file(str(archive))


def n_workers_of(client: Any) -> int:
    return max(1, sum(client.nthreads().values()))


def run_on_dask(client: Any, job: Job, runs: Sequence[Run], batch_size: int | None = None,
                on_batch: Progress | None = None) -> dict[int, RunRecord]:
    """Submit the batches (of batch_size runs; default: guided_batches) to the cluster
    behind client; collect one record per run."""
    from distributed import as_completed

    _ensure_code(client)
    [job_future] = client.scatter([job], broadcast=True, hash=False)
    batches = (batches_of(runs, batch_size) if batch_size
               else guided_batches(runs, n_workers_of(client)))
    keys = [f"orchestrate-sweep-{job.key[:16]}-{i:06d}" for i in range(len(batches))]
    by_key = dict(zip(keys, batches, strict=True))
    futures = [client.submit(run_batch, job_future, batch, key=key, retries=2, pure=True)
               for key, batch in by_key.items()]
    records: dict[int, RunRecord] = {}
    try:
        for future, got in as_completed(futures, with_results=True, raise_errors=False):
            batch = by_key[future.key]
            if future.status != "finished" or isinstance(got, BaseException):
                text = f"{type(got).__name__}: {got}"
                got = _failed(batch, job, f"the batch failed on the cluster: {text}")
            for rec in got:
                records.setdefault(rec.index, rec)   # one record per run index
            future.release()
            if on_batch is not None:
                on_batch(len(records), len(runs))
    finally:
        for future in futures:
            future.cancel()
        job_future.release()
    return records


def local_cluster(n_workers: int) -> Any:
    """An embedded cluster of single-threaded worker processes that import this module when
    they start (in parallel, before the first task instead of during it)."""
    from distributed import LocalCluster

    return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.ERROR,
                        preload=[__name__])


@contextlib.contextmanager
def dask_client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    """A client of an existing scheduler (address), or of an embedded LocalCluster with
    `workers` single-threaded worker processes."""
    from distributed import Client

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise UserError(f"cannot reach the dask scheduler at {scheduler}: {exc}", None,
                            "start one (dask scheduler) or leave out --scheduler to use "
                            "a local cluster") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = local_cluster(n)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()
