"""Result files in three formats with the same column names and units, and one reader for
all three (``orchestrate plot`` reads any of them).

- ``csv``: the FMI cross-check layout (orchestrate.run.recorder.write_csv); the units are in the
  ``<name>.json`` written next to it.
- ``parquet`` (pyarrow): one column per signal with its numpy type (float64, int32, bool;
  the FMI 3.0 UInt32, Int64, UInt64 as uint32, int64, uint64, exactly); each field's
  metadata holds ``unit``, ``causality`` and ``type``.
- ``mat`` (scipy.io.savemat, MATLAB 5 format): ``time`` and one struct per instance, so MATLAB
  reads ``r = load('closed_loop.mat'); plot(r.time, r.heli.theta)``; the struct
  ``orchestrate`` holds ``names`` (the column names), ``fields`` (``heli.theta``: the struct
  field a column is stored in, which differs from the variable name only where that is not a
  MATLAB identifier), ``units``, ``causalities`` and ``types``. Integer columns keep their
  numpy type (int32; uint32, int64, uint64: MATLAB's integer classes, exactly), Booleans are
  uint8.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.results import atomic
from orchestrate.run.recorder import DTYPES, CsvError, read_csv, write_csv
from orchestrate.run.signals import Signal

FORMATS = ("csv", "parquet", "mat")
SUFFIX = {"csv": ".csv", "parquet": ".parquet", "mat": ".mat"}
MAT_META = "orchestrate"


class ResultError(Exception):
    """A file that is not a result this module can read; the message says why."""


class MissingPyarrow(ResultError):
    pass


def _pyarrow():  # noqa: ANN202 - the module, imported when a Parquet file is asked for
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise MissingPyarrow("Parquet needs pyarrow, which is not installed "
                             "(pip install pyarrow)") from None
    return pyarrow


def require_formats(formats: Sequence[str]) -> None:
    """MissingPyarrow before a run whose Parquet file could not be written."""
    if "parquet" in formats:
        _pyarrow()


def _time_signal() -> Signal:
    return Signal("time", "s", "independent", "Real")


def _described(data: NDArray[np.void], signals: Sequence[Signal]) -> list[Signal]:
    by_name = {s.name: s for s in signals}
    return [by_name.get(n, _time_signal() if n == "time" else Signal(n))
            for n in data.dtype.names or ()]


# ---- writing -----------------------------------------------------------------------------------


def write_parquet(path: Path, data: NDArray[np.void], signals: Sequence[Signal]) -> Path:
    pa = _pyarrow()
    fields, arrays = [], []
    for s in _described(data, signals):
        column = data[s.name]
        meta = {"unit": s.unit or "", "causality": s.causality, "type": s.type}
        fields.append(pa.field(s.name, pa.from_numpy_dtype(column.dtype),
                               nullable=False, metadata=meta))
        arrays.append(pa.array(np.ascontiguousarray(column)))
    schema = pa.schema(fields, metadata={"writer": "orchestrate"})
    path.parent.mkdir(parents=True, exist_ok=True)
    pa.parquet.write_table(pa.Table.from_arrays(arrays, schema=schema), path)
    return path


def matlab_field(name: str) -> str:
    """A MATLAB identifier for a variable name: other characters become '_', a leading
    non-letter gets an 'x' in front, at most 63 characters."""
    text = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not text or not text[0].isalpha():
        text = "x" + text
    return text[:63]


def write_mat(path: Path, data: NDArray[np.void], signals: Sequence[Signal]) -> Path:
    from scipy.io import savemat

    described = _described(data, signals)
    structs: dict[str, dict[str, NDArray[np.generic]]] = {}
    fields: list[str] = []
    for s in described:
        if s.name == "time":
            fields.append("time")
            continue
        if s.instance in ("time", MAT_META):
            raise ResultError(f"an instance named {s.instance!r} cannot be stored in a .mat "
                              "file (the name is taken by the file's own variables)")
        struct = structs.setdefault(matlab_field(s.instance), {})
        key = matlab_field(s.variable)
        while key in struct:          # two names that map to one identifier
            key = (key + "_")[:63]
        column = data[s.name]
        struct[key] = column.astype(np.uint8) if column.dtype == np.bool_ else column
        fields.append(f"{matlab_field(s.instance)}.{key}")

    def cells(values: list[str]) -> NDArray[np.object_]:
        array = np.empty((1, len(values)), dtype=object)
        array[0, :] = values
        return array

    content: dict[str, object] = {
        "time": np.asarray(data["time"], dtype=np.float64) if "time" in fields
        else np.zeros(0),
        **structs,
        MAT_META: {"names": cells([s.name for s in described]), "fields": cells(fields),
                   "units": cells([s.unit or "" for s in described]),
                   "causalities": cells([s.causality for s in described]),
                   "types": cells([s.type for s in described])},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    savemat(path, content, oned_as="column", long_field_names=True, do_compression=True)
    return path


def write_result(path: Path, data: NDArray[np.void], signals: Sequence[Signal]) -> Path:
    """Write data in the format its suffix names (.csv, .parquet, .mat), whole or not at all
    (orchestrate.results.atomic: OutputError when the file cannot be kept)."""
    writers: dict[str, Callable[[Path], object]] = {
        ".csv": lambda tmp: write_csv(tmp, data),
        ".parquet": lambda tmp: write_parquet(tmp, data, signals),
        ".mat": lambda tmp: write_mat(tmp, data, signals)}
    if path.suffix in writers:
        return atomic.write_with(path, writers[path.suffix])
    raise ResultError(f"{path.name}: no result format for {path.suffix!r} "
                      f"(one of {', '.join(SUFFIX.values())})")


# ---- reading -----------------------------------------------------------------------------------


def _signals_from_json(csv_path: Path) -> list[Signal] | None:
    try:
        entries = json.loads(csv_path.with_suffix(".json").read_text(encoding="utf-8"))
        return [Signal(e["name"], e.get("unit"), e.get("causality", "output"),
                       e.get("type", "Real")) for e in entries["columns"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_parquet(path: Path) -> tuple[NDArray[np.void], list[Signal]]:
    pa = _pyarrow()
    try:
        table = pa.parquet.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise ResultError(f"cannot read {path}: {exc}") from None
    signals = []
    for f in table.schema:
        meta = {k.decode(): v.decode() for k, v in (f.metadata or {}).items()}
        signals.append(Signal(f.name, meta.get("unit") or None,
                              meta.get("causality", "output"), meta.get("type", "Real")))
    columns = [table.column(i).to_numpy() for i in range(table.num_columns)]
    out = np.zeros(table.num_rows, dtype=[(s.name, c.dtype) for s, c in
                                           zip(signals, columns, strict=True)])
    for s, c in zip(signals, columns, strict=True):
        out[s.name] = c
    return out, signals


def _texts(cells: Any) -> list[str]:
    """A cell array of strings as loadmat gives it (an empty string comes back as an empty
    array, a single cell as the string itself)."""
    if isinstance(cells, str):
        return [cells]
    return [x if isinstance(x, str) else "" for x in cells]


def read_mat(path: Path) -> tuple[NDArray[np.void], list[Signal]]:
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    try:
        content = loadmat(path, simplify_cells=True)
        meta = content[MAT_META]
        names, fields = _texts(meta["names"]), _texts(meta["fields"])
        units, causalities = _texts(meta["units"]), _texts(meta["causalities"])
        types = _texts(meta["types"])
    except (OSError, ValueError, KeyError, TypeError, NotImplementedError,
            MatReadError) as exc:
        raise ResultError(f"cannot read {path} as a result .mat file "
                          f"({type(exc).__name__}: {exc})") from None
    signals = [Signal(n, u or None, c, ty) for n, u, c, ty in
               zip(names, units, causalities, types, strict=True)]
    columns = []
    for s, where in zip(signals, fields, strict=True):
        if where == "time":
            value = content["time"]
        else:
            struct, key = where.split(".", 1)
            value = content[struct][key]
        columns.append(np.atleast_1d(np.asarray(value)).astype(DTYPES.get(s.type, np.float64)))
    out = np.zeros(len(columns[0]) if columns else 0,
                   dtype=[(s.name, c.dtype) for s, c in zip(signals, columns, strict=True)])
    for s, c in zip(signals, columns, strict=True):
        out[s.name] = c
    return out, signals


def read_result(path: Path) -> tuple[NDArray[np.void], list[Signal]]:
    """A result file (.csv with its .json, .parquet or .mat) as a structured array and its
    signals (time included). ResultError when it is not one."""
    if path.suffix == ".parquet":
        return read_parquet(path)
    if path.suffix == ".mat":
        return read_mat(path)
    try:
        data = read_csv(path)
    except CsvError as exc:
        raise ResultError(str(exc)) from None
    signals = _signals_from_json(path)
    if signals is None:
        signals = [_time_signal() if n == "time" else Signal(n) for n in data.dtype.names or ()]
    return data, signals
