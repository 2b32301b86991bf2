"""The plan's step loop in C: the emitters of the Python loop (algorithms.py, staging.py,
recorder.py) write it through the C writer (csource.py) in the same order, the system C
compiler builds it into a shared library (ccompile.py, cached by the hash of the source)
and ctypes calls it, one chunk of macro steps per call.

Per macro step the C function makes exactly the Python loop's FMI calls, in the same order,
with the same arguments and the same arithmetic (``t_k = start + k * h`` from the integer
k; a shortened last step of a multiple ``(n_steps - k) * h``), and the recorder's rows are
the same copies of the buses, so the results are bit-identical. Stimuli come pre-sampled per
chunk (``Stimuli.block``). The FMUs' functions are those of the libraries the version
modules loaded (their addresses; their C names and types come from the version module,
orchestrate.fmi.v2); an FMU's log message during a chunk reaches Python through the version
module's logger callback, as from the Python loop (ctypes releases the GIL for the call and
the callback takes it).

The first chunk is short and the next ones are sized to take about CHUNK_SECONDS, so the
progress bar moves and Ctrl-C stops the run soon also when the FMUs are slow (Python sees
the signal when the chunk returns; Interrupted then says how far the loop got).
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from orchestrate.run.algorithms import emit_macro_step
from orchestrate.run.loop.buses import KINDS
from orchestrate.run.loop.ccompile import library
from orchestrate.run.loop.csource import CLoopWriter
from orchestrate.run.loop.loopsource import Recovery, StepFailed, run_chunks
from orchestrate.run.plan import Plan

CHUNK_FIRST, CHUNK_MAX = 100, 1 << 16
CHUNK_SECONDS = 0.05      # later chunks take about this long
CHUNK_GROWTH = 100        # ... and are at most this many times the one before

_FRAME = """\
/* The step loop of orchestrate (orchestrate/run/loop/cloop.py, csource.py): generated, do not edit.
   Macro steps k0 <= k < k1. info[0]: the first macro step not completed; when an FMI call
   returns Discard, Error or Fatal (the function returns 1), info[1] says which call
   (FAIL(n): the n-th call site) and info[2] the status. warn[n]: the Warnings call site n
   returned. */
#include <math.h>
#include <stddef.h>
#include <string.h>

typedef void (*Fn)(void);
{typedefs}

#define FAIL(site) do {{ info[0] = k; info[1] = (site); info[2] = s; return 1; }} while (0)

int orchestrate_steps(long long k0, long long k1, void *const *ptr, const Fn *fn,
                      const double *dp, const long long *ip, double *real, int *ints,
                      long long *wide, const double *stim_real, const int *stim_int,
                      const long long *stim_wide, long long *info, long long *warn);

int orchestrate_steps(long long k0, long long k1, void *const *ptr, const Fn *fn,
                      const double *dp, const long long *ip, double *real, int *ints,
                      long long *wide, const double *stim_real, const int *stim_int,
                      const long long *stim_wide, long long *info, long long *warn)
{{
    const double start = dp[0], h = dp[1];
    const long long n_steps = ip[0];
{declarations}
    long long k;
    int s;
    (void)ptr; (void)fn; (void)real; (void)ints; (void)wide; (void)stim_real; (void)stim_int;
    (void)stim_wide; (void)n_steps;
    for (k = k0; k < k1; k++) {{
        const double t = start + (double)k * h;
        const long long j = k - k0;
        (void)j;
{body}
    }}
    info[0] = k1;
    return 0;
}}
"""


def _array(ctype: type, values: list[float] | list[int]) -> ctypes.Array:  # type: ignore[type-arg]
    return (ctype * max(len(values), 1))(*values)


def generate(plan: Plan) -> tuple[str, CLoopWriter]:
    """The C source of the plan's step loop and the writer that holds its arguments."""
    w = CLoopWriter(plan)
    body = w.part()
    emit_macro_step(body, plan, 2)
    plan.stimuli.emit_staging(w, 2)     # nothing: the C loop copies stimuli one by one
    w.extend(body)
    plan.recorder.emit_writes(w, 2)
    source = _FRAME.format(typedefs="\n".join(w.args.typedefs.values()),
                           declarations="\n".join(w.args.declarations),
                           body="\n".join(w.text()))
    return source, w


class CompiledLoop:
    """The compiled step loop of a plan with every argument of the run prepared:
    ``run(done)`` runs every macro step, as loop.Loop does."""

    kind = "c"

    def __init__(self, plan: Plan):
        self.plan = plan
        self.source, w = generate(plan)
        fn = library(self.source).orchestrate_steps
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_longlong, ctypes.c_longlong, *([ctypes.c_void_p] * 12)]
        self._fn = fn
        a = w.args
        system = plan.system
        self.sites = a.sites
        self.info = (ctypes.c_longlong * 3)()
        self.warn = np.zeros(max(len(a.sites), 1), dtype=np.int64)   # per call site
        self._counters = [plan.instances[index].slave.warnings for index, _ in a.sites]
        self._ptr = _array(ctypes.c_void_p, a.pointers)
        self._fns = _array(ctypes.c_void_p, a.functions)
        self._dp = _array(ctypes.c_double, [system.start, system.step, *a.doubles])
        self._ip = _array(ctypes.c_longlong, [system.n_steps, *a.longs])
        self._keep = a.keep
        whole = plan.recorder.whole
        self._buses = tuple(int(whole[kind].ctypes.data) for kind in KINDS)
        self.chunk = CHUNK_FIRST

    def steps(self, k0: int, k1: int, adapt: bool = False) -> None:
        """Macro steps k0 <= k < k1 in one call (adapt: size the next chunk by this one's
        time). StepFailed when a call fails; the Warnings returned are counted in the
        instances' Counters either way."""
        stimuli = self.plan.stimuli
        blocks: list[NDArray[np.generic] | None] = [
            stimuli.block(kind, k0, k1) if stimuli.by_kind.get(kind) else None
            for kind in KINDS]
        self.info[0] = k0
        wall = time.perf_counter()
        try:
            failed = self._fn(k0, k1, self._ptr, self._fns, self._dp, self._ip, *self._buses,
                              *(None if b is None else int(b.ctypes.data) for b in blocks),
                              self.info, int(self.warn.ctypes.data))
        finally:
            self._count_warnings()
        wall = time.perf_counter() - wall
        n = (int(self.info[0]) if failed else k1) - k0     # the steps completed
        if adapt and n > 0:
            self.chunk = max(1, min(CHUNK_MAX, n * CHUNK_GROWTH,
                                    int(n * CHUNK_SECONDS / max(wall, 1e-9))))
        if failed:
            index, name = self.sites[self.info[1]]
            raise StepFailed(index, name, int(self.info[2]), int(self.info[0]))

    def replay(self, k0: int, k1: int) -> None:
        """Macro steps k0 <= k < k1 again, after a rollback (recovery.py)."""
        self.steps(k0, k1)

    def _count_warnings(self) -> None:
        for site in np.flatnonzero(self.warn):
            self._counters[site][self.sites[site][1]] += int(self.warn[site])
        self.warn[:] = 0

    def run(self, done: Callable[[int], object] = lambda n: None,
            chunk: int | None = None, recovery: Recovery | None = None) -> None:
        """Every macro step of the run; done(n) after each chunk of n steps (chunk: steps
        per call, e.g. 1 for real-time pacing, which waits in done; default: sized as the
        loop goes). Raises StepFailed, or Interrupted on Ctrl-C (between chunks: begun
        False). With a recovery, as loop.Loop.run: each chunk starts at a checkpoint, and
        a step it retries successfully ends the chunk."""
        run_chunks(self, self.plan.system.n_steps,
                   lambda: self.chunk if chunk is None else chunk,
                   lambda k0, k1: self.steps(k0, k1, adapt=chunk is None), done, recovery,
                   lambda k: max(k, int(self.info[0])))
