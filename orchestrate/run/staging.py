"""Stimuli on the value buses: each stimulated input has a slot in the output bus (after
the instances' regions), from which the master sets it like a connected input.

Per chunk of macro steps the stimuli are evaluated at the communication points t_k (zero-
order hold over each step) and handed to the step loop as one Python list per stimulus
(``columns``), typed as its bus holds it. In the loop a set of few values copies a
stimulus straight from its list into the input bus (``source``); a set that gathers its
values from the output bus in one call needs the stimulus in its slot first: such slots are
staged at the top of every macro step (``emit_staging``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from orchestrate.run.loop.buses import wide_bits
from orchestrate.run.loop.loopsource import LoopWriter
from orchestrate.run.system import StimulusDef
from orchestrate.scenario.stimuli import evaluate, exact
from orchestrate.scenario.values import as_type

Samples = list[float] | list[int]   # one stimulus over a chunk, typed as its bus holds it


@dataclass
class Stimuli:
    """The stimuli of a run, per bus kind ('real', 'int', 'wide') in slot order."""

    by_kind: dict[str, list[StimulusDef]]
    slots: dict[str, list[int]]               # kind -> output-bus slot of each stimulus
    views: dict[str, NDArray[np.generic]]     # kind -> the output-bus slots, as one view
    start: float
    step: float
    staged: set[tuple[str, int]] = field(default_factory=set)   # filled as the loop is emitted

    def __post_init__(self) -> None:
        self._column: dict[tuple[str, int], int] = {}
        for kind, slots in self.slots.items():
            for slot in slots:
                self._column[(kind, slot)] = len(self._column)

    @property
    def count(self) -> int:
        return len(self._column)

    def _typed(self, kind: str, times: NDArray[np.float64]) -> list[NDArray[np.generic]]:
        dtype = self.views[kind].dtype
        if kind == "wide":   # exact integers as written (checks.check_exact_stimulus)
            return [np.array([wide_bits(int(v)) for v in exact(s.spec, times, s.table)],
                             dtype=dtype) for s in self.by_kind[kind]]
        return [as_type(evaluate(s.spec, times, s.table), s.variable.type).astype(dtype)
                for s in self.by_kind[kind]]

    def columns(self, k0: int, k1: int) -> list[Samples]:
        """Per stimulus (in column order) its values at t_k0 .. t_k1-1 as a list."""
        times = self.start + np.arange(k0, k1, dtype=np.float64) * self.step
        return [values.tolist() for kind in self.by_kind if kind in self.views
                for values in self._typed(kind, times)]

    def block(self, kind: str, k0: int, k1: int) -> NDArray[np.generic]:
        """The stimuli of a bus kind at t_k0 .. t_k1-1: one row per macro step, one column
        per stimulus in slot order, typed as the bus holds them (the compiled loop's)."""
        times = self.start + np.arange(k0, k1, dtype=np.float64) * self.step
        block = np.empty((k1 - k0, len(self.by_kind[kind])), dtype=self.views[kind].dtype)
        for n, values in enumerate(self._typed(kind, times)):
            block[:, n] = values
        return block

    def set_at(self, t: float) -> None:
        """Write every stimulus's value at time t into its output-bus slot."""
        for kind, view in self.views.items():
            for pos, values in enumerate(self._typed(kind, np.array([t]))):
                view[pos] = values[0]

    # ---- the step loop's part -----------------------------------------------------------

    def source(self, w: LoopWriter, kind: str, slot: int) -> str | None:
        """The loop's expression for the value at output-bus slot `slot` when a stimulus
        fills it (None otherwise)."""
        column = self._column.get((kind, slot))
        return None if column is None else w.stimulus(column)

    def stage(self, kind: str, slots: Sequence[int]) -> None:
        """The loop reads these output-bus slots in one gather: stage the stimuli among
        them."""
        self.staged.update((kind, s) for s in slots if (kind, s) in self._column)

    def emit_staging(self, w: LoopWriter, indent: int) -> None:
        for kind, slot in sorted(self.staged):
            w.copy(indent, w.output(kind, slot), w.stimulus(self._column[(kind, slot)]))
