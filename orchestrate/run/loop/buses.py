"""The value buses' kinds: which bus a value of each type travels on, the numpy type of
each bus, and how a wide integer sits on its bus.

* 'real' (float64): Real (Float64) and FMI 3.0 Float32;
* 'int' (int32): Integer (Int32), the narrower FMI 3.0 integers, Enumeration and Boolean;
* 'wide' (int64): the FMI 3.0 UInt32, Int64 and UInt64. A UInt64 is kept as its 64 bits
  (values from 2^63 up read as negative int64), as the FMU's get writes it and its set
  reads it; a connection moves the bits unchanged, and only connections whose target type
  holds every value of the source type are allowed (orchestrate.fmi.description.holds), so
  every value arrives as it left. The recorder reads a UInt64 column as uint64.
"""

from __future__ import annotations

import numpy as np

from orchestrate.fmi.names import REAL, WIDE

KINDS = ("real", "int", "wide")
BUS_DTYPES: dict[str, np.dtype[np.generic]] = {
    "real": np.dtype(np.float64), "int": np.dtype(np.int32), "wide": np.dtype(np.int64)}
_BIT64 = 1 << 64


def bus_kind(type_name: str) -> str:
    """The bus a value of this type or call group (Variable.fmi_type or type) travels on."""
    if type_name in (REAL, "Float32"):
        return "real"
    return "wide" if type_name in WIDE else "int"


def wide_bits(value: int) -> int:
    """An integer of a wide type as the wide bus holds it: a UInt64 of 2^63 or more as the
    int64 of the same bits; every other value as it is."""
    return value - _BIT64 if value >= 1 << 63 else value
