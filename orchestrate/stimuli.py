"""Signals for unconnected inputs, evaluated (vectorised) at communication points.

The master samples a stimulus at the start t_k of each communication step and holds the
value over [t_k, t_k+1) (zero-order hold). Switching times are compared with a tolerance
of 1e-9 * max(1, |t_switch|), so a step at 15 s switches at k = 1500 with step 0.01 s even
though 1500 * 0.01 is not exactly 15 in floating point. docs/scenario.md gives the formulas.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.scenario import (
    ConstantStimulus,
    RampStimulus,
    SineStimulus,
    SquareStimulus,
    StepStimulus,
    TableStimulus,
    close_matches,
)

FloatArray = NDArray[np.float64]
StimulusSpec = (ConstantStimulus | StepStimulus | RampStimulus | SquareStimulus | SineStimulus
                | TableStimulus)
REL_TOL = 1e-9


def tolerance(t: float) -> float:
    return REL_TOL * max(1.0, abs(t))


@dataclass(frozen=True)
class Table:
    """A time table: non-decreasing times (equal times make a jump) and values."""

    times: FloatArray
    values: FloatArray


class TableError(Exception):
    def __init__(self, message: str, fix: str | None = None):
        super().__init__(message)
        self.message = message
        self.fix = fix


def _cells(path: Path) -> list[list[str]]:
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = [row for row in csv.reader(handle)
                    if row and not row[0].lstrip().startswith("#")
                    and any(c.strip() for c in row)]
    except FileNotFoundError:
        raise TableError(f"table file {path} not found",
                         "the path is relative to the scenario file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TableError(f"cannot read table file {path}: {exc}") from None
    if len(rows) < 2:
        raise TableError(f"table file {path} needs a header row and at least one data row")
    return [[c.strip().strip('"').strip() for c in row] for row in rows]


def _column(header: list[str], name: str | None, default: int, what: str, path: Path) -> int:
    if name is None:
        return default
    if name in header:
        return header.index(name)
    hint = close_matches(name, header)
    raise TableError(f"table file {path} has no {what} {name!r} (columns: {', '.join(header)})",
                     hint or f"use one of {', '.join(header)}")


def load_table(path: Path, column: str | None, time_column: str | None) -> Table:
    rows = _cells(path)
    header, body = rows[0], rows[1:]
    t_col = _column(header, time_column, 0, "time column", path)
    if column is None:
        others = [i for i in range(len(header)) if i != t_col]
        if len(others) != 1:
            raise TableError(f"table file {path} has {len(others)} value columns; say which one",
                             f"add column: one of {', '.join(header[i] for i in others)}")
        v_col = others[0]
    else:
        v_col = _column(header, column, 0, "column", path)
    times: list[float] = []
    values: list[float] = []
    for line, row in enumerate(body, start=2):
        try:
            t, v = float(row[t_col]), float(row[v_col])
        except (ValueError, IndexError):
            raise TableError(f"table file {path}, data row {line}: expected numbers in "
                             f"{header[t_col]!r} and {header[v_col]!r}") from None
        if not (math.isfinite(t) and math.isfinite(v)):
            raise TableError(f"table file {path}, data row {line}: values must be finite")
        if times and t < times[-1]:
            raise TableError(f"table file {path}, data row {line}: time {t!r} is before the "
                             f"previous row's {times[-1]!r}", "sort the rows by time")
        times.append(t)
        values.append(v)
    return Table(np.asarray(times, dtype=np.float64), np.asarray(values, dtype=np.float64))


def _last_at_or_before(table: Table, t: FloatArray) -> NDArray[np.intp]:
    eps = REL_TOL * np.maximum(1.0, np.abs(t))
    return np.searchsorted(table.times, t + eps, side="right") - 1


def _table(spec: TableStimulus, table: Table, t: FloatArray) -> FloatArray:
    idx = _last_at_or_before(table, t)
    n = len(table.times)
    held = table.values[np.clip(idx, 0, n - 1)]
    if spec.interpolation == "hold" or n == 1:
        return held
    inside = (idx >= 0) & (idx < n - 1)
    lo = np.clip(idx, 0, n - 2)
    t0, t1 = table.times[lo], table.times[lo + 1]
    span = np.where(t1 > t0, t1 - t0, 1.0)
    w = np.clip((t - t0) / span, 0.0, 1.0)
    linear = table.values[lo] + w * (table.values[lo + 1] - table.values[lo])
    return np.where(inside, linear, held)


def evaluate(spec: StimulusSpec, t: FloatArray, table: Table | None = None) -> FloatArray:
    """The stimulus at the times t (a 1-D array)."""
    if isinstance(spec, ConstantStimulus):
        return np.full(t.shape, spec.value)
    if isinstance(spec, StepStimulus):
        return np.where(t >= spec.time - tolerance(spec.time), spec.after, spec.before)
    if isinstance(spec, RampStimulus):
        w = np.clip((t - spec.time) / spec.duration, 0.0, 1.0)
        return spec.before + (spec.after - spec.before) * w
    if isinstance(spec, SquareStimulus):
        x = (t - spec.time) / spec.period
        frac = x - np.floor(x + REL_TOL)
        value = np.where(frac < spec.duty - REL_TOL, spec.first, spec.second)
        return np.where(t < spec.time - tolerance(spec.time), spec.first, value)
    if isinstance(spec, SineStimulus):
        wave = spec.offset + spec.amplitude * np.sin(
            2.0 * math.pi * spec.frequency * (t - spec.time) + spec.phase)
        return np.where(t < spec.time - tolerance(spec.time), spec.offset, wave)
    if table is None:  # pragma: no cover - system.py loads every table
        raise ValueError("a table stimulus needs its table")
    return _table(spec, table, t)
