"""Results: rows recorded as copies of the value buses, turned into a numpy structured array
at the end, and the CSV in the FMI cross-check layout (header ``"time","inst.var",...``; time
first; values with full precision: the shortest repr that reads back to the same double;
integers in decimal digits, exactly (the 64-bit ones too); Booleans as 0/1).

A row at time t_k holds the outputs at t_k (the output bus before the step from t_k) and the
inputs the master set for the step from t_k (the input bus after it set them): each input
value holds over [t_k, t_k+1). The recorder keeps, per bus kind (Real; Integer and Boolean;
the wide integers UInt32, Int64 and UInt64, only when one of them is recorded),
one 2-D array ``snapshots`` whose row r holds the output bus of row r followed by the input
bus of row r - 1. When the output bus and the input bus are the two halves of one array
(plan.py allocates them so) and every communication point is recorded, the state at the end
of macro step k is both: one copy of the whole bus per step records everything (the step
loop does that itself). The columns are picked out of the snapshots once, after the run.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.fmi.names import BOOLEAN, INTEGER, REAL
from orchestrate.run.loop.buses import KINDS, bus_kind
from orchestrate.run.loop.loopsource import LoopWriter

PRE, POST = "pre", "post"
DTYPES: dict[str, np.dtype[np.generic]] = {    # a result column's numpy type, per FMI type
    REAL: np.dtype(np.float64), INTEGER: np.dtype(np.int32), BOOLEAN: np.dtype(np.bool_),
    "UInt32": np.dtype(np.uint32), "Int64": np.dtype(np.int64), "UInt64": np.dtype(np.uint64)}


@dataclass(frozen=True)
class Column:
    name: str            # "time" or "instance.variable"
    type: str            # Real, Integer, Boolean; UInt32, Int64, UInt64 (FMI 3.0)
    phase: str           # PRE: from the output bus before the step; POST: from the input bus
    slot: int            # index in that bus
    unit: str | None = None
    causality: str = "output"


class Recorder:
    """Preallocated rows; write_pre(t) then write_post() fill one row.

    In a run (``times``, ``every`` and ``whole`` given) the recorder writes row 0's outputs
    (``start``), emits its writes into the step loop (``emit_writes``: rows go through the
    arrays ``pre[kind]`` and ``post[kind]``, row r a copy of the output bus / input bus of
    kind 'real', 'int' or 'wide', or one whole snapshot row at a time through
    ``snapshots[kind]``), and completes the rows after the loop (``complete``) or after a
    stop part-way (``stopped``)."""

    def __init__(self, columns: Sequence[Column], n_rows: int,
                 buses: dict[tuple[str, str], NDArray[np.generic]], *,
                 times: NDArray[np.float64] | None = None, every: int = 1,
                 whole: dict[str, NDArray[np.generic]] | None = None):
        """buses: (phase, 'real' | 'int' | 'wide') -> the bus array the columns' slots index.
        times: the time of each row of a complete run; every: rows are every every-th
        communication point (and the stop); whole: per kind the one array whose halves are
        the output bus and the input bus."""
        self.columns = list(columns)
        self.row_times = times
        self.every = every
        self.whole = whole or {}
        self.started = False
        self.completed = False
        self.capacity = n_rows
        self.rows = 0
        self.pending = False
        self.dtype = np.dtype([(c.name, DTYPES[c.type]) for c in self.columns])
        self.times = np.zeros(max(n_rows, 1))
        self.buses = buses
        kinds = {bus_kind(c.type) for c in self.columns}
        self.kinds = ["real"] + [k for k in KINDS[1:] if k in kinds]
        self.snapshots: dict[str, NDArray[np.generic]] = {}
        self.pre: dict[str, NDArray[np.generic]] = {}
        self.post: dict[str, NDArray[np.generic]] = {}
        for kind in self.kinds:
            n_pre, n_post = buses[(PRE, kind)].size, buses[(POST, kind)].size
            snap = np.zeros((max(n_rows, 1) + 1, n_pre + n_post), dtype=buses[(PRE, kind)].dtype)
            self.snapshots[kind] = snap
            self.pre[kind] = snap[:, :n_pre]
            self.post[kind] = snap[1:, n_pre:]

    def write_pre(self, t: float) -> None:
        """Start row self.rows at time t: the outputs."""
        row = self.rows
        self.times[row] = t
        for kind in self.kinds:
            self.pre[kind][row] = self.buses[(PRE, kind)]
        self.pending = True

    def write_post(self) -> None:
        """Complete the row with the inputs set for the step."""
        row = self.rows
        for kind in self.kinds:
            self.post[kind][row] = self.buses[(POST, kind)]
        self.rows += 1
        self.pending = False

    def finish(self, rows: int, times: NDArray[np.float64]) -> None:
        """The step loop completed rows 0 .. rows-1 (their times given)."""
        self.rows = rows
        self.times[:rows] = times[:rows]
        self.pending = False

    # ---- a run --------------------------------------------------------------------------

    def start(self, t0: float) -> None:
        """After initialisation: row 0's outputs (the loop records the rest)."""
        self.write_pre(t0)
        self.started = True

    def emit_writes(self, w: LoopWriter, indent: int) -> None:
        """The loop's part at the end of macro step k: the state then is row k's inputs
        and row k+1's outputs."""
        every = self.every
        if every == 1:   # one copy of the whole bus records both
            for kind in self.kinds:
                w.copy_row(indent, w.bind(f"SNAP_{kind}", self.snapshots[kind]), "k + 1",
                           w.bind(f"WHOLE_{kind}", self.whole[kind]))
            return
        inner = w.when(indent, f"k % {every} == 0")
        for kind in self.kinds:
            w.copy_row(inner, w.bind(f"POSTROWS_{kind}", self.post[kind]),
                       w.quotient("k", every),
                       w.bind(f"POSTBUS_{kind}", self.buses[(POST, kind)]))
        inner = w.when(indent, f"k % {every} == {every - 1}")
        for kind in self.kinds:
            w.copy_row(inner, w.bind(f"PREROWS_{kind}", self.pre[kind]),
                       w.quotient("k + 1", every),
                       w.bind(f"PREBUS_{kind}", self.buses[(PRE, kind)]))

    def record_step(self, k: int, inputs: dict[str, NDArray[np.generic]] | None = None) -> None:
        """What the loop's writes do at the end of macro step k, for a step the master made
        outside the loop (a retried one); inputs: per kind the input bus as set for the step
        from t_k (default: the input bus as it is)."""
        every = self.every
        for kind in self.kinds:
            if k % every == 0:
                self.post[kind][k // every] = (self.buses[(POST, kind)] if inputs is None
                                               else inputs[kind])
            if k % every == every - 1:
                self.pre[kind][(k + 1) // every] = self.buses[(PRE, kind)]

    def complete(self) -> None:
        """Every macro step done and the input bus holding the last row's inputs: the
        loop's rows and the last row (outputs and inputs at the stop time)."""
        assert self.row_times is not None
        self.finish(self.capacity - 1, self.row_times)
        self.write_pre(float(self.row_times[-1]))
        self.write_post()
        self.completed = True

    def stopped(self, k: int, begun: bool) -> None:
        """The run stopped in macro step k (begun: inside it, by a failed call or Ctrl-C;
        otherwise before it). Rows before step k are complete; a row at k itself gets the
        inputs set so far."""
        if self.completed or not self.started:
            return
        assert self.row_times is not None
        every = self.every
        rows = k // every + 1 if begun else -(-k // every)
        self.finish(rows, self.row_times)
        if begun and k % every == 0:
            self.rows = rows - 1
            self.write_post()

    def append(self, t: float) -> None:
        """After a stop: one more row at time t, the output bus and the input bus as they
        are (the row at the last successful time of an FMU that ended the simulation)."""
        if self.rows < self.capacity:
            self.write_pre(t)
            self.write_post()

    def result(self) -> NDArray[np.void]:
        """The complete rows as a packed structured array (fields in column order)."""
        n = self.rows
        out = np.zeros(n, dtype=self.dtype)
        for i, c in enumerate(self.columns):
            if i == 0 and c.name == "time":
                out[c.name] = self.times[:n]
                continue
            source = (self.pre if c.phase == PRE else self.post)[bus_kind(c.type)][:n, c.slot]
            if c.type == "UInt64":   # its 64 bits on the int64 bus
                source = source.view(np.uint64)
            out[c.name] = source != 0 if c.type == BOOLEAN else source
        # numpy.lib.recfunctions.repack_fields without importing it (and numpy.ma with it)
        packed = np.dtype([(name, out.dtype.fields[name][0]) for name in out.dtype.names])
        return out.astype(packed, copy=False)


# ---- CSV -----------------------------------------------------------------------------------------


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _strings(column: NDArray[np.generic]) -> list[str]:
    if column.dtype == np.bool_:
        return ["1" if x else "0" for x in column.tolist()]
    if np.issubdtype(column.dtype, np.integer):
        return [str(x) for x in column.tolist()]
    return [repr(x) for x in column.astype(np.float64).tolist()]


def write_csv(path: Path, data: NDArray[np.void]) -> None:
    """Write a structured array in the FMI cross-check CSV layout."""
    names = data.dtype.names or ()
    columns = [_strings(data[name]) for name in names]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8", newline="\n") as handle:
        handle.write(",".join(_quote(n) for n in names) + "\n")
        handle.writelines(",".join(row) + "\n" for row in zip(*columns, strict=True))


class CsvError(Exception):
    pass


def read_csv(path: Path) -> NDArray[np.void]:
    """Read a cross-check CSV into a structured array of float64 columns."""
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = [r for r in csv.reader(handle) if r]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CsvError(f"cannot read {path}: {exc}") from None
    if not rows:
        raise CsvError(f"{path} is empty")
    names = [n.strip() for n in rows[0]]
    if not names or names[0] != "time":
        raise CsvError(f"{path} is not a result file: its first column is not \"time\"")
    dtype = np.dtype([(n, np.float64) for n in names])
    out = np.zeros(len(rows) - 1, dtype=dtype)
    for i, row in enumerate(rows[1:]):
        if len(row) != len(names):
            raise CsvError(f"{path}, line {i + 2}: {len(row)} values for {len(names)} columns")
        try:
            out[i] = tuple(float(x) for x in row)
        except ValueError:
            raise CsvError(f"{path}, line {i + 2}: a value is not a number") from None
    return out
