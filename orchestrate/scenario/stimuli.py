"""Signals for unconnected inputs: each stimulus type's schema (the scenario's ``stimuli:``
entries) next to its evaluation (vectorised, at communication points), and table files.

The master samples a stimulus at the start t_k of each communication step and holds the
value over [t_k, t_k+1) (zero-order hold). Switching times are compared with a tolerance
of 1e-9 * max(1, |t_switch|), so a step at 15 s switches at k = 1500 with step 0.01 s even
though 1500 * 0.01 is not exactly 15 in floating point. docs/scenario.md gives the formulas.

An integer written in a stimulus stays an integer (``Number``): the stimuli whose values are
the written ones (constant, step, square, a table held) also give them exactly (``exact``),
as the FMI 3.0 UInt32, Int64 and UInt64 inputs take them; ``evaluate`` gives floats.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, get_args

import numpy as np
from numpy.typing import NDArray
from pydantic import BeforeValidator, Field

from orchestrate.errors import close_matches
from orchestrate.scenario.schema_errors import Strict

FloatArray = NDArray[np.float64]
REL_TOL = 1e-9
Number = float | int      # an integer as written, exactly (a float is a float)
Written = list[tuple[str, Number]]   # each value with where it is written


def tolerance(t: float) -> float:
    return REL_TOL * max(1.0, abs(t))


@dataclass(frozen=True)
class Table:
    """A time table: non-decreasing times (equal times make a jump) and values."""

    times: FloatArray
    values: FloatArray
    integers: tuple[int | None, ...] = ()   # each value exactly when it is an integer


def _integer(text: str) -> int | None:
    """A table cell as an exact integer: written as one (digits), or a float that is one."""
    try:
        return int(text)
    except ValueError:
        number = float(text)
        return int(number) if number.is_integer() else None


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
    integers: list[int | None] = []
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
        integers.append(_integer(row[v_col]))
    return Table(np.asarray(times, dtype=np.float64), np.asarray(values, dtype=np.float64),
                 tuple(integers))


def _last_at_or_before(table: Table, t: FloatArray) -> NDArray[np.intp]:
    eps = REL_TOL * np.maximum(1.0, np.abs(t))
    return np.searchsorted(table.times, t + eps, side="right") - 1


def _held(table: Table, t: FloatArray) -> NDArray[np.intp]:
    """The row whose value holds at each t (the first before the first row's time)."""
    return np.clip(_last_at_or_before(table, t), 0, len(table.times) - 1)


def _pick(mask: NDArray[np.bool_], yes: Number, no: Number) -> list[Number]:
    """yes where mask, else no: the written values themselves (exact integers stay so)."""
    return [yes if m else no for m in mask.tolist()]


def _table(interpolation: str, table: Table, t: FloatArray) -> FloatArray:
    idx = _last_at_or_before(table, t)
    n = len(table.times)
    held = table.values[_held(table, t)]
    if interpolation == "hold" or n == 1:
        return held
    inside = (idx >= 0) & (idx < n - 1)
    lo = np.clip(idx, 0, n - 2)
    t0, t1 = table.times[lo], table.times[lo + 1]
    span = np.where(t1 > t0, t1 - t0, 1.0)
    w = np.clip((t - t0) / span, 0.0, 1.0)
    linear = table.values[lo] + w * (table.values[lo + 1] - table.values[lo])
    return np.where(inside, linear, held)


# ---- the stimulus types: schema and evaluation ------------------------------------------------


class ConstantStimulus(Strict):
    type: Literal["constant"]
    value: Number = Field(description="the value (a number)")

    def evaluate(self, t: FloatArray, table: Table | None = None) -> FloatArray:
        return np.full(t.shape, float(self.value))

    def written(self, table: Table | None = None) -> Written | None:
        return [("value", self.value)]

    def exact(self, t: FloatArray, table: Table | None = None) -> list[Number]:
        return [self.value] * len(t)


class StepStimulus(Strict):
    type: Literal["step"]
    time: float = Field(description="switching time in seconds")
    before: Number = Field(0.0, description="value before the switching time")
    after: Number = Field(description="value from the switching time on")

    def _switched(self, t: FloatArray) -> NDArray[np.bool_]:
        return t >= self.time - tolerance(self.time)

    def evaluate(self, t: FloatArray, table: Table | None = None) -> FloatArray:
        return np.where(self._switched(t), float(self.after), float(self.before))

    def written(self, table: Table | None = None) -> Written | None:
        return [("before", self.before), ("after", self.after)]

    def exact(self, t: FloatArray, table: Table | None = None) -> list[Number]:
        return _pick(self._switched(t), self.after, self.before)


class RampStimulus(Strict):
    type: Literal["ramp"]
    time: float = Field(description="time the ramp starts, in seconds")
    duration: float = Field(gt=0, description="duration of the ramp in seconds (> 0)")
    before: float = Field(0.0, description="value up to the start of the ramp")
    after: float = Field(description="value from the end of the ramp on")

    def evaluate(self, t: FloatArray, table: Table | None = None) -> FloatArray:
        w = np.clip((t - self.time) / self.duration, 0.0, 1.0)
        return self.before + (self.after - self.before) * w


class SquareStimulus(Strict):
    type: Literal["square"]
    period: float = Field(gt=0, description="period in seconds (> 0)")
    first: Number = Field(description="value in the first part of each period")
    second: Number = Field(description="value in the second part of each period")
    duty: float = Field(0.5, gt=0, lt=1, description="fraction of the period spent at "
                                                     "`first` (in (0, 1))")
    time: float = Field(0.0, description="time the first period starts; `first` before it")

    def _in_first(self, t: FloatArray) -> NDArray[np.bool_]:
        x = (t - self.time) / self.period
        frac = x - np.floor(x + REL_TOL)
        return np.where(t < self.time - tolerance(self.time), True, frac < self.duty - REL_TOL)

    def evaluate(self, t: FloatArray, table: Table | None = None) -> FloatArray:
        return np.where(self._in_first(t), float(self.first), float(self.second))

    def written(self, table: Table | None = None) -> Written | None:
        return [("first", self.first), ("second", self.second)]

    def exact(self, t: FloatArray, table: Table | None = None) -> list[Number]:
        return _pick(self._in_first(t), self.first, self.second)


class SineStimulus(Strict):
    type: Literal["sine"]
    amplitude: float = Field(description="amplitude")
    frequency: float = Field(gt=0, description="frequency in Hz (> 0)")
    phase: float = Field(0.0, description="phase in rad at `time`")
    offset: float = Field(0.0, description="offset added to the sine")
    time: float = Field(0.0, description="start time; the value is `offset` before it")

    def evaluate(self, t: FloatArray, table: Table | None = None) -> FloatArray:
        wave = self.offset + self.amplitude * np.sin(
            2.0 * math.pi * self.frequency * (t - self.time) + self.phase)
        return np.where(t < self.time - tolerance(self.time), self.offset, wave)


class TableStimulus(Strict):
    type: Literal["table"]
    file: str = Field(description="CSV file (header row, then numbers), relative to the "
                                  "scenario file")
    column: str | None = Field(None, description="name of the value column (default: the "
                                                 "only column besides time)")
    time_column: str | None = Field(None, description="name of the time column (default: "
                                                      "the first column)")
    interpolation: Literal["hold", "linear"] = Field(
        "linear", description="'hold' (value of the last row at or before t) or 'linear'")

    def evaluate(self, t: FloatArray, table: Table | None = None) -> FloatArray:
        if table is None:  # pragma: no cover - system.py loads every table
            raise ValueError("a table stimulus needs its table")
        return _table(self.interpolation, table, t)

    def written(self, table: Table | None = None) -> Written | None:
        if self.interpolation != "hold" or table is None:
            return None
        return [(f"data row {i + 2}", float(table.values[i]) if v is None else v)
                for i, v in enumerate(table.integers)]

    def exact(self, t: FloatArray, table: Table | None = None) -> list[Number]:
        assert table is not None
        return [table.integers[i] or 0 for i in _held(table, t).tolist()]


# ---- the types, listed once ---------------------------------------------------------------------

StimulusSpec = (ConstantStimulus | StepStimulus | RampStimulus | SquareStimulus | SineStimulus
                | TableStimulus)
STIMULUS_TYPES: tuple[str, ...] = tuple(
    get_args(member.model_fields["type"].annotation)[0] for member in get_args(StimulusSpec))


def _short_stimulus(value: object) -> object:
    """A bare number is a constant stimulus."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"type": "constant", "value": value}
    return value


# a scenario's stimulus entry: a mapping with a type, or a plain number
Stimulus = Annotated[StimulusSpec, Field(discriminator="type"), BeforeValidator(_short_stimulus)]


def evaluate(spec: StimulusSpec, t: FloatArray, table: Table | None = None) -> FloatArray:
    """The stimulus at the times t (a 1-D array)."""
    return spec.evaluate(t, table)


def written(spec: StimulusSpec, table: Table | None = None) -> Written | None:
    """The values a stimulus takes, each with where it is written (a field, a table's data
    row), when it takes no others; None for one whose values lie between them (ramp, sine,
    a table interpolated linearly)."""
    method = getattr(spec, "written", None)
    return None if method is None else method(table)


def exact(spec: StimulusSpec, t: FloatArray, table: Table | None = None) -> list[Number]:
    """The stimulus at the times t as written (integers exactly); for the stimuli that
    ``written`` lists."""
    return spec.exact(t, table)  # type: ignore[union-attr]
