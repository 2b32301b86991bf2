"""A sweep's results: the run table (CSV, and Parquet when pyarrow is installed), the
trajectories (.npz) and the summary plot (trajectory envelopes, metric distributions).

Everything is ordered by run index and written without timestamps, so the same sweep gives
the same bytes whichever workers ran it, in whatever order.
"""

from __future__ import annotations

import csv
import io
import math
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.results import atomic
from orchestrate.scenario.schema import ScalarValue
from orchestrate.sweep.execute import RunRecord
from orchestrate.sweep.spec import Run

Cell = ScalarValue | float | None


def table_columns(parameters: Sequence[str], metric_names: Sequence[str]) -> list[str]:
    return ["run", *parameters, *metric_names, "status", "error"]


def table_rows(runs: Sequence[Run], records: Mapping[int, RunRecord],
               parameters: Sequence[str], metric_names: Sequence[str]) -> list[list[Cell]]:
    """One row per run, by run index: parameters, metrics, status, error."""
    rows: list[list[Cell]] = []
    for run in runs:
        rec = records[run.index]
        rows.append([run.index, *(run.values[p] for p in parameters),
                     *(rec.metrics.get(m, math.nan) for m in metric_names),
                     rec.status, rec.error])
    return rows


def _text(value: Cell) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return "" if value is None else str(value)


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[Sequence[Cell]]) -> Path:
    """Header, then one line per run; floats as the shortest repr that reads back to the
    same double (nan, inf as such), Booleans true/false."""
    def write(tmp: Path) -> None:
        with tmp.open("w", encoding="utf-8", newline="") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows([_text(v) for v in row] for row in rows)

    return atomic.write_with(path, write)


def have_pyarrow() -> bool:
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def write_parquet(path: Path, columns: Sequence[str], rows: Sequence[Sequence[Cell]],
                  types: Mapping[str, str]) -> Path:
    """The same table as Parquet; types: column -> Real, Integer, Boolean or String (or a
    swept FMI 3.0 UInt32, Int64, UInt64 parameter's type)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = {"Real": pa.float64(), "Integer": pa.int64(), "Boolean": pa.bool_(),
             "String": pa.string(), "UInt32": pa.uint32(), "Int64": pa.int64(),
             "UInt64": pa.uint64()}
    arrays = []
    for j, name in enumerate(columns):
        values = [row[j] for row in rows]
        arrays.append(pa.array(values, type=arrow[types.get(name, "String")]))
    table = pa.Table.from_arrays(arrays, names=list(columns))
    return atomic.write_with(path, lambda tmp: pq.write_table(table, tmp))


# ---- trajectories ------------------------------------------------------------------------------


def trajectory_arrays(runs: Sequence[Run], records: Mapping[int, RunRecord],
                      signals: Sequence[str]) -> dict[str, NDArray[np.generic]]:
    """run (indices), time (of a complete run) and per signal a (runs x times) array; rows
    of failed runs are NaN after their last recorded point."""
    complete = [traj for r in runs if records[r.index].ok
                and (traj := records[r.index].trajectories) is not None]
    empty: dict[str, NDArray[np.generic]] = {"time": np.zeros(0)}
    longest = max((records[r.index].trajectories or empty)["time"].size
                  for r in runs) if runs else 0
    if complete:
        time = np.asarray(complete[0]["time"], dtype=np.float64)
    else:
        time = np.full(longest, math.nan)
        for r in runs:
            traj = records[r.index].trajectories
            if traj is not None and traj["time"].size == longest:
                time = np.asarray(traj["time"], dtype=np.float64)
                break
    out: dict[str, NDArray[np.generic]] = {
        "run": np.array([r.index for r in runs], dtype=np.int64), "time": time}
    for name in signals:
        block = np.full((len(runs), time.size), math.nan)
        for i, r in enumerate(runs):
            traj = records[r.index].trajectories
            if traj is not None:
                values = np.asarray(traj[name], dtype=np.float64)[:time.size]
                block[i, :values.size] = values
        out[name] = block
    return out


def write_npz(path: Path, arrays: Mapping[str, NDArray[np.generic]]) -> Path:
    """np.load-able .npz with fixed member timestamps (np.savez stamps the current time)."""
    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name, array in arrays.items():
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.asanyarray(array), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, buffer.getvalue())

    return atomic.write_with(path, write)


# ---- the summary plot ------------------------------------------------------------------------


def plot_summary(path: Path, title: str, trajectories: Mapping[str, NDArray[np.generic]],
                 signals: Sequence[str], metric_values: Mapping[str, Sequence[float]],
                 ok: Sequence[bool], units: Mapping[str, str | None]) -> Path:
    """Per trajectory signal the envelope over the runs that completed (min-max, 5-95 %
    band, median); per metric a histogram of its finite values."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n_traj = len(signals)
    metric_names = list(metric_values)
    n_cols = 3
    n_metric_rows = math.ceil(len(metric_names) / n_cols)
    height = 0.9 + 2.4 * n_traj + 2.3 * n_metric_rows
    fig = Figure(figsize=(11.0, max(height, 2.5)), dpi=100)
    FigureCanvasAgg(fig)
    rows = n_traj + n_metric_rows
    grid = fig.add_gridspec(max(rows, 1), n_cols, left=0.08, right=0.97,
                            bottom=0.55 / height, top=1 - 0.8 / height, hspace=0.55,
                            wspace=0.3)
    mask = np.asarray(ok, dtype=bool)
    t = np.asarray(trajectories.get("time", np.zeros(0)), dtype=np.float64)
    for i, name in enumerate(signals):
        ax = fig.add_subplot(grid[i, :])
        block = np.asarray(trajectories[name], dtype=np.float64)[mask]
        if block.size and t.size:
            lo, hi = np.nanmin(block, axis=0), np.nanmax(block, axis=0)
            p5, p50, p95 = np.nanpercentile(block, [5.0, 50.0, 95.0], axis=0)
            ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.18, linewidth=0,
                            label="min-max")
            ax.fill_between(t, p5, p95, color="tab:blue", alpha=0.35, linewidth=0,
                            label="5-95 %")
            ax.plot(t, p50, color="tab:blue", linewidth=1.0, label="median")
            ax.legend(loc="best", fontsize="small", frameon=False, ncol=3)
        ax.set_ylabel(f"{name}" + (f" [{units[name]}]" if units.get(name) else ""))
        ax.set_xlabel("time [s]")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.set_title(f"{name}: {int(mask.sum())} runs", fontsize="medium")
    for j, name in enumerate(metric_names):
        ax = fig.add_subplot(grid[n_traj + j // n_cols, j % n_cols])
        values = np.asarray(metric_values[name], dtype=np.float64)
        finite = values[np.isfinite(values)]
        if finite.size:
            ax.hist(finite, bins=min(30, max(5, int(math.sqrt(finite.size)))),
                    color="tab:orange", alpha=0.8)
        ax.set_title(f"{name} ({finite.size} finite)", fontsize="medium")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.tick_params(labelsize="small")
    if title:
        fig.suptitle(title)
    return atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png",
                                                           metadata={"Software": None}))
