"""What a recorded column is, as plots, reports and result files need it: its name
(``instance.variable``), unit, causality and type; and how a scenario's output.plots name
signals (a recorded name, a connection's destination, or 'a - b'), checked when the system
is built."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

_DIFFERENCE = re.compile(r"^\s*(\S+)\s+-\s+(\S+)\s*$")


@dataclass(frozen=True)
class Signal:
    name: str
    unit: str | None = None
    causality: str = "output"
    type: str = "Real"

    @property
    def instance(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def variable(self) -> str:
        return self.name.split(".", 1)[1] if "." in self.name else self.name


class ColumnLike(Protocol):
    @property
    def name(self) -> str: ...
    @property
    def unit(self) -> str | None: ...
    @property
    def causality(self) -> str: ...
    @property
    def type(self) -> str: ...


def signals_from_columns(columns: Iterable[ColumnLike]) -> list[Signal]:
    """Signals from recorder columns, time left out."""
    return [Signal(c.name, c.unit, c.causality, c.type) for c in columns if c.name != "time"]


@dataclass(frozen=True)
class PanelSpec:
    """A panel as a scenario states it (output.plots)."""

    title: str
    signals: tuple[str, ...]
    ylim: tuple[float, float] | None = None
    limits: tuple[float, ...] = ()


@dataclass
class Wiring:
    """What the layout needs of a system: the connections (source, destination) and the
    inputs driven by stimuli."""

    connections: Sequence[tuple[str, str]] = ()
    stimuli: Sequence[str] = ()

    def source_of(self, name: str) -> str | None:
        for src, dst in self.connections:
            if dst == name:
                return src
        return None

    def readers(self, name: str) -> list[str]:
        return [dst for src, dst in self.connections if src == name]


def parse_term(text: str) -> tuple[str, ...]:
    """'a.b' -> ('a.b',); 'a.b - c.d' -> ('a.b', 'c.d')."""
    match = _DIFFERENCE.match(text)
    if match:
        return match.group(1), match.group(2)
    return (text.strip(),)


def resolve_name(name: str, by_name: Mapping[str, Signal], wiring: Wiring) -> str:
    if name in by_name:
        return name
    src = wiring.source_of(name)
    if src is not None and src in by_name:
        return src
    raise KeyError(name)


def check_panels(specs: Sequence[PanelSpec], signals: Sequence[Signal],
                 wiring: Wiring) -> list[tuple[int, int, str]]:
    """(panel index, signal index, unknown name) for every stated name that names no
    recorded signal (nor a connection's destination whose source is recorded)."""
    by_name = {s.name: s for s in signals}
    problems = []
    for i, spec in enumerate(specs):
        for j, text in enumerate(spec.signals):
            for term in parse_term(text):
                try:
                    resolve_name(term, by_name, wiring)
                except KeyError:
                    problems.append((i, j, term))
    return problems
