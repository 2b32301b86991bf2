"""The master algorithms: fixed-step Gauss-Seidel and Jacobi, with step multiples.

Communication points are t_k = start + k * step, computed from the integer k. Per macro
step from t_k:

* Gauss-Seidel: the instances step one after another in the system's order; just before its
  fmi2DoStep each instance gets its inputs from the latest outputs (instances stepped earlier
  in this macro step already show their values at t_k+1), and right after it its outputs are
  read.
* Jacobi (libcosim's fixed-step algorithm): every instance gets its inputs from the outputs
  all instances had at t_k; then all step t_k -> t_k+1; then all outputs are read.
  Direct-feedthrough outputs are not re-evaluated within the step.

An instance with step multiple n steps from t_k with n * step at every k divisible by n (the
last one shortened to end at the stop time); its inputs are set only then and its outputs
hold in between. Stimuli are sampled at t_k (zero-order hold) in both algorithms.

The loops below run one chunk of macro steps with everything prepared (see plan.py): per
instance and step one fmi2Set and one fmi2Get per type with prepared ctypes arrays, copies
between FMUs with one ``ndarray.take``, rows copied into the preallocated recorder only at
output points.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable

from orchestrate.fmu_io import C_TRUE
from orchestrate.plan import HotInstance, Plan, StimulusRows

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"


class StepFailed(Exception):
    """Raised inside a loop; plan.failure_of turns it into an FmuFailure."""

    def __init__(self, index: int, function: str, status: int, time: float):
        super().__init__(function)
        self.index = index
        self.function = function
        self.status = status
        self.time = time


Chunk = Callable[[Plan, tuple[HotInstance, ...], int, int, StimulusRows, int], int]


def gauss_seidel_chunk(plan: Plan, hot: tuple[HotInstance, ...], k0: int, k1: int,
                       stim: StimulusRows, next_rec: int) -> int:
    """Macro steps k0 <= k < k1; returns the next macro index at which to record."""
    system = plan.system
    start, h, n_steps, every = system.start, system.step, system.n_steps, system.record_every
    t_c = plan.t
    rec = plan.recorder
    set_stimuli = plan.set_stimuli if stim else None
    true = C_TRUE
    for k in range(k0, k1):
        t = start + k * h
        t_c.value = t
        if set_stimuli is not None:
            set_stimuli(stim, k - k0)
        recording = k == next_rec
        if recording:
            rec.write_pre(t)
        for index, multiple, sets, do_step, comp, h_c, gets, k_last_full in hot:
            if multiple != 1:
                if k % multiple:
                    continue
                if k > k_last_full:
                    h_c = ctypes.c_double((n_steps - k) * h)
            for take, src, dst, fn, vrs, n, ptr, name in sets:
                take(src, None, dst, "clip")
                status = fn(comp, vrs, n, ptr)
                if status > 1:
                    raise StepFailed(index, name, status, t)
            status = do_step(comp, t_c, h_c, true)
            if status > 1:
                raise StepFailed(index, "fmi2DoStep", status, t)
            for fn, vrs, n, ptr, name in gets:
                status = fn(comp, vrs, n, ptr)
                if status > 1:
                    raise StepFailed(index, name, status, t)
        if recording:
            rec.write_post()
            next_rec += every
    return next_rec


def jacobi_chunk(plan: Plan, hot: tuple[HotInstance, ...], k0: int, k1: int,
                 stim: StimulusRows, next_rec: int) -> int:
    """Macro steps k0 <= k < k1; returns the next macro index at which to record."""
    system = plan.system
    start, h, n_steps, every = system.start, system.step, system.n_steps, system.record_every
    t_c = plan.t
    rec = plan.recorder
    set_stimuli = plan.set_stimuli if stim else None
    true = C_TRUE
    for k in range(k0, k1):
        t = start + k * h
        t_c.value = t
        if set_stimuli is not None:
            set_stimuli(stim, k - k0)
        recording = k == next_rec
        if recording:
            rec.write_pre(t)
        for index, multiple, sets, _, comp, _, _, _ in hot:
            if multiple != 1 and k % multiple:
                continue
            for take, src, dst, fn, vrs, n, ptr, name in sets:
                take(src, None, dst, "clip")
                status = fn(comp, vrs, n, ptr)
                if status > 1:
                    raise StepFailed(index, name, status, t)
        for index, multiple, _, do_step, comp, h_c, _, k_last_full in hot:
            if multiple != 1:
                if k % multiple:
                    continue
                if k > k_last_full:
                    h_c = ctypes.c_double((n_steps - k) * h)
            status = do_step(comp, t_c, h_c, true)
            if status > 1:
                raise StepFailed(index, "fmi2DoStep", status, t)
        for index, multiple, _, _, comp, _, gets, _ in hot:
            if multiple != 1 and k % multiple:
                continue
            for fn, vrs, n, ptr, name in gets:
                status = fn(comp, vrs, n, ptr)
                if status > 1:
                    raise StepFailed(index, name, status, t)
        if recording:
            rec.write_post()
            next_rec += every
    return next_rec


CHUNKS: dict[str, Chunk] = {GAUSS_SEIDEL: gauss_seidel_chunk, JACOBI: jacobi_chunk}


def chunk_function(algorithm: str) -> Chunk:
    return CHUNKS[algorithm]


def hot_order(plan: Plan) -> tuple[HotInstance, ...]:
    """Gauss-Seidel steps in the system's order; Jacobi's order does not change results,
    it uses the same one."""
    return tuple(inst.hot() for inst in plan.order)
