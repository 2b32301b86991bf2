"""The compiled forward-sensitivity integrator (kernel.c): Dormand–Prince 5(4) with error
control on the states and their sensitivities together, calling the FMU instances' C
functions directly (no Python per right-hand-side evaluation)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrate.run.loop.ccompile import library

FloatArray = NDArray[np.float64]
FUNCTIONS = ("set_time", "set_real", "set_states", "get_derivatives",
             "get_directional_derivative", "get_real")
FAILURES = {1: "an FMU call returned Discard or Error",
            2: "the solution is not finite (the integration diverged)",
            3: "the step size underflowed or the step budget ran out",
            4: "the problem is too large for the kernel"}


class IntegrationFailed(Exception):
    """The integration could not reach the end of the data (the trial point is rejected)."""


@dataclass(frozen=True)
class Native:
    """One initialised Model Exchange instance as C sees it."""

    handle: int
    functions: dict[str, int]


@dataclass(frozen=True)
class Trajectory:
    """Outputs y (nt x ny), their sensitivities dy (nt x ny x ns), the augmented state at the
    samples z (nt x nx(1 + ns)) and the integrator's counts."""

    y: FloatArray
    dy: FloatArray
    z: FloatArray
    rhs_evaluations: int
    steps: int
    rejected: int


@cache
def _function() -> ctypes._CFuncPtr:
    source = (Path(__file__).with_name("kernel.c")).read_text(encoding="utf-8")
    fn = library(source, "sensitivities").sens_integrate
    fn.restype = ctypes.c_int
    return fn


def _uints(values: list[int]) -> ctypes.Array[ctypes.c_uint]:
    return (ctypes.c_uint * max(1, len(values)))(*values)


def _doubles(values: FloatArray) -> ctypes.Array[ctypes.c_double]:
    flat = np.ascontiguousarray(values, dtype=np.float64).ravel()
    return (ctypes.c_double * max(1, flat.size)).from_buffer_copy(
        flat.tobytes() if flat.size else b"\0" * 8)


def integrate(instances: list[Native], vrs: dict[str, list[int]], n_parameters: int,
              n_columns: int, dp: FloatArray, times: FloatArray, inputs: FloatArray,
              z0: FloatArray, rtol: float, atol: float, max_steps: int = 2_000_000
              ) -> Trajectory:
    """Integrate from z0 = (x0, S0 column by column) over the sample times with the inputs
    (nt x nu) held between samples. instances: the base one, then for each parameter k the
    instances at +h_k and -h_k; dp[k] their parameter difference in the caller's units.
    vrs: "dx", "x", "u", "y" value references. IntegrationFailed when it cannot finish."""
    nx, nu, ny = len(vrs["x"]), len(vrs["u"]), len(vrs["y"])
    nt = len(times)
    n = nx * (1 + n_columns)
    handles = (ctypes.c_void_p * len(instances))(*[i.handle for i in instances])
    functions = (ctypes.c_void_p * (6 * len(instances)))(
        *[i.functions[name] for i in instances for name in FUNCTIONS])
    y = np.zeros((nt, max(ny, 1)))
    dy = np.zeros((nt, max(ny, 1), max(n_columns, 1)))
    z = np.zeros((nt, n))
    stats = (ctypes.c_long * 4)()
    pointer = ctypes.POINTER(ctypes.c_double)
    steps = np.diff(times)
    h_init = float(min(steps.min() if steps.size else 1.0, 1e-3))
    code = _function()(
        handles, functions, ctypes.c_int(len(instances)), ctypes.c_int(nx), ctypes.c_int(nu),
        ctypes.c_int(ny), ctypes.c_int(n_parameters), ctypes.c_int(n_columns),
        _uints(vrs["dx"]), _uints(vrs["x"]), _uints(vrs["u"]), _uints(vrs["y"]),
        _doubles(dp), ctypes.c_int(nt), _doubles(times), _doubles(inputs), _doubles(z0),
        ctypes.c_double(rtol), ctypes.c_double(atol), ctypes.c_double(h_init),
        ctypes.c_long(max_steps), y.ctypes.data_as(pointer), dy.ctypes.data_as(pointer),
        z.ctypes.data_as(pointer), stats)
    if code != 0:
        at = stats[3]
        when = f" at t = {times[at]:g} s" if 0 <= at < nt else ""
        raise IntegrationFailed(FAILURES.get(code, f"code {code}") + when)
    return Trajectory(y=y[:, :ny], dy=dy[:, :ny, :n_columns], z=z,
                      rhs_evaluations=int(stats[0]), steps=int(stats[1]),
                      rejected=int(stats[2]))
