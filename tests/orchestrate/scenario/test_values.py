"""The FMI names (orchestrate/fmi/names.py) against the standard's header as fmpy ships it, and the
one rule that gives stimulus and start values the type of their variable
(orchestrate/scenario/values.py)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import fmpy
import numpy as np

from orchestrate.fmi.names import SlaveState, Status, as_status, failed, status_name
from orchestrate.scenario.values import as_type, scalar_as_type


def _fmi2_status_enum() -> list[str]:
    header = (Path(fmpy.__file__).parent / "c-code" / "fmi2FunctionTypes.h").read_text()
    body = re.search(r"typedef enum\s*\{([^}]*)\}\s*fmi2Status;", header)
    assert body is not None
    return [name.strip() for name in body.group(1).split(",") if name.strip()]


def test_status_mirrors_fmi2status_of_the_header() -> None:
    names = _fmi2_status_enum()
    assert names == [f"fmi2{s.label}" for s in Status]           # same names, same order
    assert [int(s) for s in Status] == list(range(len(names)))   # C enum values 0, 1, ...
    # Pending too: the master never asks for an asynchronous fmi2DoStep, so it is no answer
    assert [s.label for s in Status if failed(s)] == ["Discard", "Error", "Fatal", "Pending"]
    assert status_name(2) == "Discard" and status_name(9) == "status 9"
    assert as_status(3) is Status.ERROR and as_status(-1) == -1


def test_failed_call_sets_the_state_the_standard_allows_next() -> None:
    # FMI 2.0, 4.2.4: after Discard fmi2Terminate is allowed; after Error only reset/free;
    # after Fatal nothing but unloading
    assert SlaveState.after(Status.DISCARD) is SlaveState.DISCARDED
    assert SlaveState.after(Status.ERROR) is SlaveState.ERROR
    assert SlaveState.after(Status.FATAL) is SlaveState.FATAL
    assert SlaveState.after(Status.OK) is None and SlaveState.after(Status.WARNING) is None


def test_integer_rounds_half_to_even_and_boolean_is_not_zero() -> None:
    x = np.array([-2.5, -1.5, -0.5, 0.5, 1.5, 2.4, 2.6, 1e9 + 0.5])
    assert as_type(x, "Integer").tolist() == [-2, -2, 0, 0, 2, 2, 3, 1e9]
    assert as_type(np.array([0.0, -0.0, 1e-300, -3.0, math.nan]), "Boolean").tolist() == [
        False, False, True, True, True]
    real = np.array([0.1, -1e300])
    assert as_type(real, "Real").tolist() == [0.1, -1e300]


def test_scalar_values_are_python_numbers_of_the_variable_type() -> None:
    assert scalar_as_type(2.5, "Integer") == 2 and type(scalar_as_type(2.5, "Integer")) is int
    assert scalar_as_type(3.5, "Integer") == 4
    assert scalar_as_type(-0.25, "Boolean") is True and scalar_as_type(0.0, "Boolean") is False
    assert type(scalar_as_type(1.0, "Real")) is float
