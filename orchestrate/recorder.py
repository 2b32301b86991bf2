"""Results: a preallocated numpy structured array filled at output points, and the CSV in
the FMI cross-check layout (header ``"time","inst.var",...``; time first; values with full
precision: the shortest repr that reads back to the same double; Booleans as 0/1).

A row at time t_k holds the outputs at t_k (copied from the output bus before the step from
t_k) and the inputs the master set for the step from t_k (copied from the input bus after
it set them): each input value holds over [t_k, t_k+1). The fields of the structured array
are laid out grouped by type and by those two moments, so that a row is written with one
``ndarray.take`` per group straight into the array, without per-value Python objects.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.lib import recfunctions
from numpy.typing import NDArray

REAL, INTEGER, BOOLEAN = "Real", "Integer", "Boolean"
PRE, POST = "pre", "post"
_FORMATS: dict[str, np.dtype[np.generic]] = {
    REAL: np.dtype(np.float64), INTEGER: np.dtype(np.int32), BOOLEAN: np.dtype(np.bool_)}


@dataclass(frozen=True)
class Column:
    name: str            # "time" or "instance.variable"
    type: str            # Real, Integer or Boolean
    phase: str           # PRE: from the output bus before the step; POST: from the input bus
    slot: int            # index in that bus
    unit: str | None = None
    causality: str = "output"


Writer = Callable[[int], None]


class Recorder:
    """Preallocated rows; write_pre(t) then write_post() fill one row."""

    def __init__(self, columns: Sequence[Column], n_rows: int,
                 buses: dict[tuple[str, str], NDArray[np.generic]]):
        """buses: (phase, 'real' | 'int') -> the bus array the columns' slots index."""
        self.columns = list(columns)
        self.capacity = n_rows
        self.rows = 0
        self.pending = False
        groups: list[tuple[str, str, list[Column]]] = []
        for kind in (REAL, INTEGER, BOOLEAN):
            for phase in (PRE, POST):
                members = [c for c in self.columns if c.type == kind and c.phase == phase]
                if members:
                    groups.append((kind, phase, members))
        offsets: dict[str, int] = {}
        position = 0
        for kind, _, members in groups:
            for c in members:
                offsets[c.name] = position
                position += _FORMATS[kind].itemsize
        itemsize = max(8, -(-position // 8) * 8)
        self.dtype = np.dtype({"names": [c.name for c in self.columns],
                               "formats": [_FORMATS[c.type] for c in self.columns],
                               "offsets": [offsets[c.name] for c in self.columns],
                               "itemsize": itemsize})
        self._raw = np.zeros(max(n_rows, 1) * itemsize, dtype=np.uint8)
        self.data = self._raw.view(self.dtype)[:n_rows]
        self._time_bus = buses[(PRE, "real")]
        self._pre: list[Writer] = []
        self._post: list[Writer] = []
        for kind, phase, members in groups:
            fmt = _FORMATS[kind]
            view = np.ndarray((max(n_rows, 1), len(members)), dtype=fmt, buffer=self._raw,
                              offset=offsets[members[0].name], strides=(itemsize, fmt.itemsize))
            bus = buses[(phase, "real" if kind == REAL else "int")]
            slots = np.array([c.slot for c in members], dtype=np.intp)
            writer = _bool_writer(bus, slots, view) if kind == BOOLEAN else _writer(
                bus, slots, view)
            (self._pre if phase == PRE else self._post).append(writer)

    def write_pre(self, t: float) -> None:
        """Start row self.rows at time t: the outputs (slot 0 of the output bus is time)."""
        self._time_bus[0] = t
        row = self.rows
        for write in self._pre:
            write(row)
        self.pending = True

    def write_post(self) -> None:
        """Complete the row with the inputs set for the step."""
        row = self.rows
        for write in self._post:
            write(row)
        self.rows += 1
        self.pending = False

    def result(self) -> NDArray[np.void]:
        """The complete rows as a packed structured array (fields in column order)."""
        return recfunctions.repack_fields(self.data[:self.rows].copy())


def _writer(bus: NDArray[np.generic], slots: NDArray[np.intp], view: NDArray[np.generic]
            ) -> Writer:
    take = bus.take

    def write(row: int) -> None:
        take(slots, None, view[row], "clip")
    return write


def _bool_writer(bus: NDArray[np.generic], slots: NDArray[np.intp],
                 view: NDArray[np.generic]) -> Writer:
    def write(row: int) -> None:
        np.not_equal(bus[slots], 0, out=view[row])
    return write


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
