"""Checks made before anything is instantiated, from the model descriptions and the scenario:
the values a scenario sets (declared ranges, finiteness, Enumeration items, String rules), the
capability flags against what the run will ask of each FMU, and the size of the result.

Every finding is a :class:`UserError` (exit status 2): one message naming the place, the
allowed values and the fix. The rules (docs/scenario.md, "Checks before the run"):

* Real values must be finite; a value outside a declared ``min``/``max`` (of the variable or
  of its declared type) is refused. Integer and Enumeration values likewise; an Enumeration
  value is an item's name (text) or its integer value, and is set and recorded as the
  integer. String values are text; String variables are never connected or recorded.
* ``needsExecutionTool="true"``: refused (the master starts no tool).
* ``canHandleVariableCommunicationStepSize="false"``: refused when the run would vary that
  instance's step (the last step of a step multiple shortened to end at the stop time). A
  discarded step is retried in halves only when every instance can vary its step (checked
  when it happens: whether a step is discarded is not known before).
* ``canBeInstantiatedOnlyOncePerProcess="true"``: refused when two instances use the FMU.
  Sweeps run such systems in worker processes of their own.
* FMI 3.0 clocks: an instance with clocks has no step multiple. A system whose clocks tick
  between communication points, are tunable, or clock inputs that are set runs in the clock
  loop (``clock_loop_reason``): refused there are step multiples of any instance and, when
  steps may be split, instances that cannot vary their step; an input clocked by an output
  clock or by several clocks is refused (``check_clocked_inputs``).
* The result must fit in memory: refused otherwise, with the size and the fix.
* A stimulus of an FMI 3.0 UInt32, Int64 or UInt64 input gives exact integers: a constant,
  step, square or held table whose every value is an integer in the declared range
  (``check_exact_stimulus``); ramps, sines and linear tables give values between them.
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple, Protocol

from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import WIDE_RANGES, Declared, FmuModel, Variable
from orchestrate.run.graph import VarRef
from orchestrate.scenario.schema import HexValue
from orchestrate.scenario.stimuli import StimulusSpec, Table, TableStimulus, written

Value = bool | int | float | str
SetValue = Value | bytes          # a Binary value: its bytes

REAL, INTEGER, BOOLEAN, STRING, ENUMERATION, BINARY = (
    "Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def declared_variables(model: FmuModel) -> dict[str, Declared]:
    """Name -> declared type, range and Enumeration items of every variable of the model."""
    return model.declared


def _range_text(d: Declared) -> str:
    lo = "-inf" if d.min is None else repr(d.min if d.type == REAL else int(d.min))
    hi = "+inf" if d.max is None else repr(d.max if d.type == REAL else int(d.max))
    return f"[{lo}, {hi}]"


_PY_TYPES = {REAL: "a number", INTEGER: "an integer", BOOLEAN: "true or false",
             STRING: "text"}


def _type_ok(kind: str, d: Declared, value: Value) -> bool:
    if kind == REAL:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind in WIDE_RANGES:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == INTEGER:   # Enumeration too: its value, or an item's name
        return (isinstance(value, int) and not isinstance(value, bool)) or (
            d.type == ENUMERATION and isinstance(value, str))
    if kind == BOOLEAN:
        return isinstance(value, bool)
    return isinstance(value, str)


def settable_value(kind: str, d: Declared, value: Value, ref: str,
                   where: Location | None) -> Value:
    """The value the master sets for ref, a variable of type kind (Real, Integer, Boolean,
    String; Enumeration variables are Integer): the type, then check_value."""
    if not _type_ok(kind, d, value):
        article = "an" if kind[0] in "AEIOU" else "a"
        wanted = _PY_TYPES.get(kind, "an integer")
        raise UserError(f"{ref} is {article} {kind} variable; {value!r} is not {wanted}",
                        where, f"write {wanted}")
    return check_value(d, value, ref, where)


def binary_value(var: Variable, value: object, ref: str, where: Location | None) -> bytes:
    """The bytes of an FMI 3.0 Binary value: {hex: "00ff"} (two hex digits per byte) or
    text (its UTF-8 bytes); UserError for anything else, and for {hex: ...} given to a
    variable of another type."""
    if var.type != BINARY:
        raise UserError(f"{ref} is a {var.type} variable; {{hex: ...}} sets Binary variables",
                        where, "write a value of the variable's type")
    if isinstance(value, HexValue):
        try:
            return bytes.fromhex(value.hex)
        except ValueError:
            raise UserError(f"{ref} = {{hex: {value.hex!r}}} is not hex digits, two per byte",
                            where, "write e.g. {hex: \"00ff\"}") from None
    if isinstance(value, str):
        return value.encode("utf-8")
    raise UserError(f"{ref} is a Binary variable; {value!r} is neither {{hex: ...}} nor text",
                    where, "write {hex: \"00ff\"} or text")


def check_value(d: Declared, value: Value, ref: str, where: Location | None) -> Value:
    """The value the master sets for ref (an Enumeration item name becomes its integer);
    UserError when it is not finite, outside the declared range or no Enumeration item.
    The value's type was checked before (a number for Real, an integer for Integer...)."""
    if d.type == ENUMERATION:
        names = {name: v for name, v in d.items}
        listing = ", ".join(f"{name} = {v}" for name, v in d.items) or "none declared"
        if isinstance(value, str):
            if value not in names:
                close = difflib.get_close_matches(value, list(names), n=1)
                hint = f"did you mean {close[0]!r}?" if close else ""
                raise UserError(f"{ref} = {value!r} is no item of the enumeration "
                                f"{d.type_name} ({listing})", where,
                                (hint + " " if hint else "") + "write one of the item names "
                                                               "or its integer value")
            return names[value]
        if d.items and isinstance(value, int) and value not in names.values():
            raise UserError(f"{ref} = {value!r} is no value of the enumeration {d.type_name} "
                            f"({listing})", where, "write one of the item names or values")
    if d.type == REAL and isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"{ref} = {value!r} is not a finite number", where,
                        "write a finite number"
                        + (f" in {_range_text(d)}" if d.min is not None or d.max is not None
                           else ""))
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if number and ((d.min is not None and value < d.min)
                   or (d.max is not None and value > d.max)):
        raise UserError(f"{ref} = {value!r} is outside the range the FMU declares, "
                        f"{_range_text(d)}", where, f"choose a value in {_range_text(d)}")
    return value


def check_exact_stimulus(var: Variable, d: Declared, spec: StimulusSpec, table: Table | None,
                         ref: str, role: str, where: Callable[[str], Location | None]) -> None:
    """UserError unless the stimulus (role) of the wide integer input ref (var) gives exact
    integers in its declared range. where(field): the place of a field of the stimulus (a
    table's data rows are named in the message, at its file: field)."""
    values = written(spec, table)
    fix = ("use a constant, step or square stimulus, or a table with interpolation: hold, "
           "with integer values")
    if values is None:
        how = ("a table interpolated linearly" if isinstance(spec, TableStimulus)
               else f"a {spec.type} stimulus")
        raise UserError(f"{role}: {ref} is a {var.type} input, which takes exact integers; "
                        f"{how} gives values between the written ones", where("type"), fix)
    in_table = isinstance(spec, TableStimulus)
    for place, value in values:
        at = where("file" if in_table else place)
        text = (f"{role} ({place})" if not in_table
                else f"{role}: table file {getattr(spec, 'file', '')}, {place}")
        if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
            raise UserError(f"{text}: {value!r} is no integer; {ref} is a {var.type} input",
                            at, fix)
        check_value(d, int(value), f"{text}: {ref}", at)


# ---- capabilities -----------------------------------------------------------------------------


class HasWhere(Protocol):
    @property
    def where(self) -> Location: ...


class Use(NamedTuple):
    """One instance of a system, as the capability checks see it."""

    name: str
    model: FmuModel
    step_multiple: int
    where: Location | None          # the instance's entry in the scenario


def check_capabilities(uses: Sequence[Use], n_steps: int, step: float) -> None:
    """UserError for a flag the run would violate (see the module docstring)."""
    by_file: dict[object, list[Use]] = {}
    for use in uses:
        cs = use.model.co_simulation
        fmu = use.model.path.name
        if cs is None:   # pragma: no cover - read_model refuses Model Exchange-only FMUs
            continue
        if cs.needs_execution_tool:
            raise UserError(f"instance {use.name!r}: {fmu} declares needsExecutionTool=\"true\" "
                            f"(it runs only inside the tool it was exported from); orchestrate "
                            f"does not start that tool", use.where,
                            "export the FMU as a standalone co-simulation FMU (its own solver, "
                            "no tool at run time)")
        n = use.step_multiple
        if not cs.can_handle_variable_step and n > 1 and n_steps % n:
            last = (n_steps % n) * step
            raise UserError(f"instance {use.name!r}: {fmu} cannot vary its communication step "
                            f"(canHandleVariableCommunicationStepSize=\"false\"), but with "
                            f"step_multiple {n} its last step would be shortened to {last!r} s "
                            f"to end at the stop time ({n_steps} steps are not a multiple "
                            f"of {n})", use.where,
                            f"choose experiment.stop so that the number of steps is a multiple "
                            f"of {n}, or a step_multiple that divides {n_steps}")
        check_clocks(use, step)
        if use.model.once_per_process:
            by_file.setdefault(use.model.path, []).append(use)
    for same in by_file.values():
        if len(same) > 1:
            names = ", ".join(repr(u.name) for u in same)
            raise UserError(f"instances {names} use {same[0].model.path.name}, which can be "
                            f"instantiated only once per process "
                            f"(canBeInstantiatedOnlyOncePerProcess=\"true\")", same[1].where,
                            "use one instance of this FMU per scenario (a sweep runs each such "
                            "run in a worker process of its own)")


CLOCK_TOL = 1e-9   # relative: an interval or shift this close to whole steps lies on them


def _whole_steps(seconds: float, step: float) -> int | None:
    n = round(seconds / step)
    return n if abs(n * step - seconds) <= CLOCK_TOL * max(seconds, step) else None


def check_clocks(use: Use, step: float) -> None:
    """An instance with clocks steps every communication step (step_multiple 1)."""
    fmu = use.model.path.name
    for clock in use.model.clocks:
        if use.step_multiple != 1:
            raise UserError(f"instance {use.name!r}: {fmu} has the clock {clock.name}; an "
                            f"instance with clocks steps every communication step, not with "
                            f"step_multiple {use.step_multiple}", use.where,
                            "remove step_multiple from this instance")


def ticks_on_grid(interval: float, shift: float, step: float) -> bool:
    """Do all ticks shift + n * interval lie on communication points of `step`?"""
    return bool(_whole_steps(interval, step)) and _whole_steps(shift, step) is not None


def clock_loop_reason(uses: Sequence[Use], step: float,
                      clocked_inputs: Sequence[str]) -> str | None:
    """Why the system needs the clock loop (orchestrate.run.loop.clockloop: steps split at
    clock ticks between communication points, tunable intervals followed, clocked inputs
    set at their ticks); None when the generated step loops serve it. UserError for what the
    clock loop cannot do: an instance with a step multiple in such a system, or one that
    cannot vary its step when steps may be split (docs/scenario.md, "FMI 3.0")."""
    reasons: list[str] = []
    splits = False
    for use in uses:
        for clock in use.model.clocks:
            if clock.triggered:   # read in every Event Mode: no schedule
                continue
            if clock.interval_variability == "tunable":
                reasons.append(f"the clock {clock.name} of {use.name!r} is tunable")
                splits = True
            elif not ticks_on_grid(clock.interval, clock.shift, step):
                reasons.append(f"the clock {clock.name} of {use.name!r} ticks between "
                               f"communication points")
                splits = True
    if clocked_inputs:
        several = len(clocked_inputs) > 1
        reasons.append(f"the clocked input{'s' if several else ''} {', '.join(clocked_inputs)} "
                       f"{'are' if several else 'is'} set at {'their' if several else 'its'} "
                       f"clock's ticks")
    if not reasons:
        return None
    why = "; ".join(reasons)
    for use in uses:
        fmu = use.model.path.name
        if use.step_multiple != 1:
            raise UserError(f"instance {use.name!r} has step_multiple {use.step_multiple}, but "
                            f"{why}: such a system steps every instance every communication "
                            f"step (and to every clock tick between them)", use.where,
                            "remove step_multiple from this instance")
        cs = use.model.co_simulation
        if splits and cs is not None and not cs.can_handle_variable_step:
            raise UserError(f"instance {use.name!r}: {fmu} cannot vary its communication step "
                            f"(canHandleVariableCommunicationStepSize=\"false\"), but {why}: "
                            f"every instance steps to the clock ticks between communication "
                            f"points", use.where,
                            "choose an experiment.step that divides the clocks' intervals and "
                            "shifts (fixed or constant clocks), or an FMU that can vary its "
                            "step")
    return why


def check_clocked_inputs(models: Mapping[str, FmuModel],
                         inputs_set: Mapping[VarRef, HasWhere]) -> list[str]:
    """The clocked inputs (FMI 3.0: with a clocks attribute) the master sets: each is set
    only at its clock's ticks, in Event Mode after fmi3SetClock (clockloop.py). UserError for
    one clocked by an output clock or by more than one clock (the master activates input
    clocks only, and sets a clocked input at the ticks of one)."""
    out: list[str] = []
    for ref, source in inputs_set.items():
        model = models[ref.instance]
        var = model.variables.get(ref.variable)
        if var is None or not var.clocks:
            continue
        inputs = {c.name for c in model.clocks if c.causality == "input"}
        if len(var.clocks) > 1 or var.clocks[0] not in inputs:
            raise UserError(f"{ref} is an input clocked by {', '.join(var.clocks)}: orchestrate "
                            f"sets a clocked input at the ticks of the one input clock that "
                            f"clocks it (an input clock the master activates)", source.where,
                            f"leave {ref} unconnected and unstimulated")
        out.append(str(ref))
    return sorted(out)


# ---- result size ------------------------------------------------------------------------------

# Bytes a recorded value costs at the peak of a run: the copy of the value buses per row
# (recorder.py), the result array and the text of the CSV while it is written.
BYTES_PER_VALUE = 96


def available_memory() -> int:
    """Bytes of memory available to this process (Linux: MemAvailable; else physical)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - no sysconf
        return 1 << 34


def size_text(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def _round_up(interval: float, step: float) -> float:
    """The smallest of 1, 2, 5 x 10^n at or above interval that is a multiple of step
    (else interval itself)."""
    exponent = math.floor(math.log10(interval))
    for e in (exponent, exponent + 1):
        for m in (1, 2, 5):
            nice = m * 10.0 ** e
            if nice >= interval * (1 - 1e-12) and abs(nice / step - round(nice / step)) < 1e-9:
                return nice
    return interval


def check_result_size(rows: int, columns: int, step: float, record_every: int,
                      where: Location | None, budget: int | None = None,
                      runs: int = 1) -> None:
    """UserError when rows x columns recorded values (for `runs` runs held at once) would
    not fit into the memory budget (default: half the available memory)."""
    need = rows * columns * BYTES_PER_VALUE * runs
    limit = available_memory() // 2 if budget is None else budget
    if need <= limit:
        return
    fit = limit // (columns * BYTES_PER_VALUE * runs)     # rows that would fit
    factor = math.ceil((rows - 1) / max(fit - 1, 1))
    interval = _round_up(step * record_every * factor, step)
    raise UserError(f"the result would hold {rows} rows x {columns} columns, about "
                    f"{size_text(need)} in memory; {size_text(limit)} are available for it",
                    where, f"record fewer rows or signals: output.interval: {interval:.6g} "
                           f"(or larger), a shorter experiment, or fewer signals in "
                           f"output.record")
