"""An experiment's data file: CSV with a header naming the columns, a ``time`` column that
increases strictly, finite numbers everywhere. Problems are UserErrors at the data file's
line:col (or at the estimation file's place that names a missing column)."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.errors import Location, UserError, close_matches
from orchestrate.results import atomic
from orchestrate.scenario.source import read_input_file

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Table:
    """The columns of a data file by header name."""

    file: Path
    columns: dict[str, FloatArray]

    @property
    def time(self) -> FloatArray:
        return self.columns["time"]

    def column(self, name: str, where: Location) -> FloatArray:
        if name not in self.columns:
            hint = close_matches(name, list(self.columns))
            raise UserError(f"column {name!r} is not in {self.file.name}", where,
                            (hint + " " if hint else "") + "its columns: "
                            + ", ".join(self.columns))
        return self.columns[name]


def _column_start(line: str, index: int) -> int:
    """1-based character position of field `index` of a CSV line (no quoted commas)."""
    col = 1
    for _ in range(index):
        comma = line.find(",", col - 1)
        if comma < 0:
            break
        col = comma + 2
    return col


def read_table(file: Path, where: Location) -> Table:
    """Read a data file; `where` is the estimation file's data: entry (for a missing file)."""
    if not file.is_file():
        raise UserError(f"data file {file} not found", where,
                        "the path is relative to the estimation file")
    text = read_input_file(file, "data")
    lines = text.splitlines()
    rows = list(csv.reader(lines))
    if not rows or not any(h.strip() for h in rows[0]):
        raise UserError("the data file is empty", Location(file, 1, 1),
                        "write a header line: time,<signal>,...")
    header = [h.strip() for h in rows[0]]
    for j, name in enumerate(header):
        if not name or header.index(name) != j:
            what = "empty" if not name else f"a repeated name {name!r}"
            raise UserError(f"column {j + 1} of the header is {what}",
                            Location(file, 1, _column_start(lines[0], j)),
                            "give every column a unique name")
    if "time" not in header:
        raise UserError("the header has no 'time' column", Location(file, 1, 1),
                        "name the column of sample times 'time'")
    values = np.empty((len(rows) - 1, len(header)))
    n = 0
    for i, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise UserError(f"line {i} has {len(row)} fields, the header {len(header)}",
                            Location(file, i, 1), "give every line one value per column")
        for j, cell in enumerate(row):
            try:
                number = float(cell)
            except ValueError:
                number = math.nan
            if not math.isfinite(number):
                raise UserError(f"{header[j]} = {cell.strip()!r} is not a finite number",
                                Location(file, i, _column_start(lines[i - 1], j)),
                                "every value must be a finite number (no NaN, no gaps): remove "
                                "the line or fill the value")
            values[n, j] = number
        if n > 0 and not values[n, header.index("time")] > values[n - 1, header.index("time")]:
            raise UserError(f"time {values[n, header.index('time')]:g} does not increase "
                            f"(the line before has {values[n - 1, header.index('time')]:g})",
                            Location(file, i, _column_start(lines[i - 1],
                                                            header.index("time"))),
                            "sort the lines by time and remove repeated times")
        n += 1
    if n < 2:
        raise UserError("the data file has fewer than two samples", Location(file),
                        "give at least two lines of data")
    return Table(file, {name: values[:n, j].copy() for j, name in enumerate(header)})


def write_table(file: Path, columns: dict[str, FloatArray]) -> None:
    """Write columns (the first should be 'time') as CSV with repr-exact numbers."""
    file.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    data = np.column_stack([columns[n] for n in names])
    lines = [",".join(names), *(",".join(repr(float(v)) for v in row) for row in data)]
    atomic.write_text(file, "\n".join(lines) + "\n")
