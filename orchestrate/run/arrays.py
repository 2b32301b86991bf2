"""FMI 3.0 arrays in a system: a connection of two arrays of one size means one per element;
an array input is set as a whole (every element connected or stimulated, or none); a list
under parameters: or start: sets every element. The
elements themselves (a[1], m[1,2]) are variables of the model (orchestrate.fmi.description).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Protocol

from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import FmuModel, Variable
from orchestrate.run.checks import SetValue
from orchestrate.run.graph import VarRef
from orchestrate.scenario.schema import EntryValue, Scenario

Check = Callable[[Variable, object, VarRef, Location], SetValue]
"""Checks one element's value (type, range) and returns the value to set."""


class HasModel(Protocol):
    model: FmuModel


class HasWhere(Protocol):
    where: Location


def element_pairs(src: FmuModel, b: str, dst: FmuModel, d: str, role: str,
                   where: Location) -> list[tuple[str, str]]:
    """The variable pairs a connection means: itself, or for two arrays of one size their
    elements, one by one."""
    if b not in src.arrays and d not in dst.arrays:
        return [(b, d)]
    if b in src.arrays and d in dst.arrays and len(src.arrays[b]) == len(dst.arrays[d]):
        return list(zip(src.arrays[b], dst.arrays[d], strict=True))
    sizes = " and ".join(f"{n} has {len(m.arrays[n])} elements" for m, n in ((src, b), (dst, d))
                         if n in m.arrays)
    raise UserError(f"{role}: {sizes}; arrays connect element by element when both sides are "
                    "arrays of the same size", where,
                    "connect arrays of one size, or single elements (e.g. a[1] -> b[2])")


def check_whole_arrays(instances: Mapping[str, HasModel],
                       inputs_set: Mapping[VarRef, HasWhere]) -> None:
    """An array input is set as a whole (FMI 3.0 sets all its elements in one call): every
    element connected or stimulated, or none."""
    for name, inst in instances.items():
        for array, elements in inst.model.arrays.items():
            driven = [e for e in elements if VarRef(name, e) in inputs_set]
            if driven and len(driven) < len(elements):
                first = inputs_set[VarRef(name, driven[0])]
                missing = [e for e in elements if VarRef(name, e) not in inputs_set]
                raise UserError(f"{name}.{array} is an array input set as a whole: "
                                f"{name}.{missing[0]} is neither connected nor stimulated "
                                f"while {name}.{driven[0]} is", first.where,
                                "connect or stimulate every element of the array, or none")


def array_values(scenario: Scenario, name: str, model: FmuModel, section: str, array: str,
                 value: EntryValue, check: Check) -> list[tuple[Variable, SetValue]]:
    """The elements of an FMI 3.0 array set from a list of all of them (in row-major
    order), each checked as a value of its own."""
    elements = model.arrays[array]
    ref = VarRef(name, array)
    where = scenario.where("fmus", name, section, array, key=True)
    if not isinstance(value, list):
        raise UserError(f"{ref} is an array of {len(elements)} elements: set it with a list "
                        f"of {len(elements)} values, or its elements one by one "
                        f"({elements[0]}: ..., {elements[-1]}: ...)", where,
                        f"write {array}: [{', '.join('...' for _ in elements)}]")
    if len(value) != len(elements):
        raise UserError(f"{ref} is an array of {len(elements)} elements; the list has "
                        f"{len(value)} values", where,
                        f"give {len(elements)} values ({elements[0]} ... {elements[-1]})")
    first = model.variables[elements[0]]
    if not model.settable(first):
        raise UserError(f"{ref} is {model.not_moved(first)}; it cannot be set either",
                        where, "leave it at the FMU's start value")
    if section == "parameters" and first.causality != "parameter":
        raise UserError(f"{ref} is not a parameter (causality {first.causality})", where,
                        "set it under start:" if first.settable_before_init
                        else "it is calculated by the FMU and cannot be set")
    if section == "start" and not first.settable_before_init:
        raise UserError(f"{ref} has no start value to set (causality {first.causality})",
                        where, "remove it")
    out: list[tuple[Variable, SetValue]] = []
    for pos, (element, item) in enumerate(zip(elements, value, strict=True)):
        var = model.variables[element]
        out.append((var, check(var, item, VarRef(name, element), scenario.where(
            "fmus", name, section, array, pos))))
    return out
