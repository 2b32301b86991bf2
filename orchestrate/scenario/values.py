"""One rule for giving a numeric value (a stimulus sample, a start value bound in an SSP)
the type of the variable it goes to: Integer rounds to the nearest integer (halves to
even, numpy's rint), Boolean is "not zero", Real is unchanged."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrate.fmi.names import BOOLEAN, INTEGER


def as_type(values: ArrayLike, type_name: str) -> NDArray[np.float64] | NDArray[np.bool_]:
    """values (any shape) as the variable type type_name ('Real', 'Integer', 'Boolean')
    holds them, still as a numpy array: rounded for Integer, `!= 0` for Boolean."""
    array = np.asarray(values, dtype=np.float64)
    if type_name == INTEGER:
        return np.rint(array)
    if type_name == BOOLEAN:
        return array != 0
    return array


def scalar_as_type(value: float, type_name: str) -> float | int | bool:
    """One value as a Python float, int or bool, by the same rule as as_type."""
    typed = as_type(value, type_name).item()
    return int(typed) if type_name == INTEGER else typed
