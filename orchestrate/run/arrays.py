"""FMI 3.0 arrays in a system: a connection of two arrays of one size means one per element;
an array input is set as a whole (every element connected or stimulated, or none). The
elements themselves (a[1], m[1,2]) are variables of the model (orchestrate.fmi.description).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import FmuModel
from orchestrate.run.graph import VarRef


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
