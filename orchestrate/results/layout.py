"""Plots by meaning: which recorded signals share a panel, and where a step response is marked.

The default layout follows the system rather than the units:

- a connected pair is one signal, drawn once from its source (``ctrl.u1 -> heli.u1`` is the
  trace ``ctrl.u1``, labelled with its readers);
- a panel holds an instance's output with the connections and stimuli that feed or read it:
  signals of one instance with the same *family* (the variable name up to its first ``_``,
  trailing digits dropped: ``theta``, ``theta_meas`` and ``theta_ref`` are ``theta``;
  ``u1`` and ``u2`` are ``u``) and unit are joined, and a connection joins its two ends, so the
  chain ``heli.theta -> sensor.theta``, ``sensor.theta_meas -> ctrl.theta_meas`` with the
  stimulus on ``ctrl.theta_ref`` is one panel;
- what is left alone in its panel joins the other lone signals of its instance and unit.

A scenario may state its panels instead (``output.plots``); a stated signal is
``instance.variable`` or the difference ``a - b`` of two (a tracking error). Pure functions:
no files, no matplotlib (orchestrate.results.panel_plot draws the panels).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.results.metrics import StepResponse, step_response
from orchestrate.run.signals import PanelSpec, Signal, Wiring, parse_term, resolve_name

MAX_STEPS = 12          # a stimulus that changes more often than this is not a step signal


@dataclass(frozen=True)
class Trace:
    """One curve: a signal (terms = (name,)) or a difference (terms = (a, b): a - b)."""

    label: str
    terms: tuple[str, ...]
    held: bool = False              # drawn as steps (inputs held by the master, non-Reals)


@dataclass(frozen=True)
class Panel:
    title: str
    traces: tuple[Trace, ...]
    unit: str | None = None
    ylim: tuple[float, float] | None = None
    limits: tuple[float, ...] = ()  # horizontal reference lines (e.g. actuator limits)


@dataclass(frozen=True)
class StepMark:
    """A step of a stimulus and the response it caused, for annotating panel `panel`."""

    panel: int
    stimulus: str
    response: str
    end: float                      # the response is evaluated up to here
    result: StepResponse


def family(variable: str) -> str:
    """The variable name up to its first '_', trailing digits dropped (u1 -> u,
    theta_meas -> theta, omega2 -> omega, E_kin -> E); the name itself if nothing is left."""
    head = variable.split("_", 1)[0]
    stem = head.rstrip("0123456789")
    return stem or head or variable


class _Union:
    def __init__(self, names: Iterable[str]):
        self.parent = {n: n for n in names}

    def find(self, n: str) -> str:
        while self.parent[n] != n:
            self.parent[n] = self.parent[self.parent[n]]
            n = self.parent[n]
        return n

    def join(self, a: str, b: str) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


def _title(members: list[Signal]) -> str:
    families = list(dict.fromkeys(family(s.variable) for s in members))
    instances = list(dict.fromkeys(s.instance for s in members))
    head = ", ".join(families) if len(families) <= 3 else f"{instances[0]} signals"
    if len(instances) == 1 and len(families) > 1:
        head = f"{instances[0]}: {head}"
    return head


def _held(signal: Signal) -> bool:
    return signal.causality == "input" or signal.type != "Real"


def _label(name: str, wiring: Wiring) -> str:
    readers = wiring.readers(name)
    if not readers:
        return name
    return f"{name} \u2192 {', '.join(readers)}"


def drawn_signals(signals: Sequence[Signal], wiring: Wiring) -> list[Signal]:
    """The recorded signals without the destinations of connections whose source is
    recorded too (a connected pair is drawn once, from the source)."""
    names = {s.name for s in signals}
    return [s for s in signals if s.name != "time"
            and (wiring.source_of(s.name) is None or wiring.source_of(s.name) not in names)]


def default_panels(signals: Sequence[Signal], wiring: Wiring) -> list[Panel]:
    """Panels by meaning (see the module's documentation), in the order of the columns."""
    by_name = {s.name: s for s in signals if s.name != "time"}
    drawn = drawn_signals(signals, wiring)
    drawn_names = {s.name for s in drawn}

    def shown(name: str) -> str:
        src = wiring.source_of(name)
        return src if src is not None and src in drawn_names and name not in drawn_names \
            else name

    union = _Union(drawn_names)
    # within an instance: one family and unit (the ends of connections take part through the
    # signal drawn for them, so a chain through several instances becomes one group)
    keyed: dict[tuple[str, str, str | None], str] = {}
    for s in by_name.values():
        key = (s.instance, family(s.variable), s.unit)
        name = shown(s.name)
        if name not in drawn_names:
            continue
        if key in keyed:
            union.join(keyed[key], name)
        else:
            keyed[key] = name
    groups: dict[str, list[Signal]] = {}
    for s in drawn:
        groups.setdefault(union.find(s.name), []).append(s)
    # lone signals: one panel per instance and unit
    merged: list[list[Signal]] = []
    lone: dict[tuple[str, str | None], list[Signal]] = {}
    for members in groups.values():
        if len(members) == 1:
            s = members[0]
            key = (s.instance, s.unit)
            if key not in lone:
                lone[key] = []
                merged.append(lone[key])
            lone[key].append(s)
        else:
            merged.append(members)
    order = {s.name: i for i, s in enumerate(drawn)}
    merged.sort(key=lambda members: min(order[s.name] for s in members))
    panels = []
    for members in merged:
        members.sort(key=lambda s: order[s.name])
        units = {s.unit for s in members}
        unit = members[0].unit if len(units) == 1 else None
        traces = tuple(Trace(_label(s.name, wiring), (s.name,), _held(s))
                       for s in members)
        panels.append(Panel(_title(members), traces, unit))
    return panels


def stated_panels(specs: Sequence[PanelSpec], signals: Sequence[Signal],
                  wiring: Wiring) -> list[Panel]:
    """The scenario's own panels; a destination of a connection stands for its source when
    only the source is recorded. Unknown names raise KeyError (check_panels says which)."""
    by_name = {s.name: s for s in signals}
    panels = []
    for spec in specs:
        traces = []
        units = set()
        for text in spec.signals:
            terms = tuple(resolve_name(t, by_name, wiring) for t in parse_term(text))
            units.update(by_name[t].unit for t in terms)
            if len(terms) == 1:
                traces.append(Trace(_label(terms[0], wiring), terms,
                                    _held(by_name[terms[0]])))
            else:
                traces.append(Trace(f"{terms[0]} \u2212 {terms[1]}", terms))
        unit = units.pop() if len(units) == 1 else None
        panels.append(Panel(spec.title, tuple(traces), unit, spec.ylim, spec.limits))
    return panels


# ---- step responses ----------------------------------------------------------------------------


def steps_of(t: NDArray[np.float64], y: NDArray[np.float64]) -> list[tuple[float, float, float]]:
    """(time, before, after) of every change of a piecewise constant signal; [] when it
    changes more than MAX_STEPS times (a sine, noise: not a step signal)."""
    if len(y) < 2:
        return []
    changes = np.nonzero(np.diff(y) != 0.0)[0] + 1
    if len(changes) == 0 or len(changes) > MAX_STEPS:
        return []
    # a change in the last rows leaves no response to measure
    return [(float(t[i]), float(y[i - 1]), float(y[i])) for i in changes if i + 2 < len(y)]


def _response_of(panel: Panel, stimulus: str, by_name: Mapping[str, Signal],
                 wiring: Wiring) -> str | None:
    """The panel's output that responds to the stimulus: an output of another instance than
    the stimulus drives, preferring one whose instance is not fed by another signal of the
    panel (the true angle rather than its measurement)."""
    target = by_name[stimulus].instance if stimulus in by_name else stimulus.split(".")[0]
    members = {t.terms[0] for t in panel.traces if len(t.terms) == 1}
    candidates = [name for name in members if name in by_name
                  and by_name[name].causality == "output" and by_name[name].instance != target]
    order = [t.terms[0] for t in panel.traces if len(t.terms) == 1]
    candidates.sort(key=order.index)

    def fed(name: str) -> bool:
        instance = by_name[name].instance
        return any(src in members and dst.split(".", 1)[0] == instance
                   for src, dst in wiring.connections)

    roots = [c for c in candidates if not fed(c)]
    return (roots or candidates or [None])[0]


def step_marks(panels: Sequence[Panel], signals: Sequence[Signal], wiring: Wiring,
               data: NDArray[np.void]) -> list[StepMark]:
    """For every stimulus that steps and is drawn in a panel: each step and the response of
    the panel's output to it (orchestrate.results.metrics.step_response up to the next step or the
    end of the record)."""
    by_name = {s.name: s for s in signals}
    names = set(data.dtype.names or ())
    if "time" not in names or len(data) < 2:
        return []
    t = np.asarray(data["time"], dtype=np.float64)
    marks = []
    for stimulus in wiring.stimuli:
        if stimulus not in names:
            continue
        steps = steps_of(t, np.asarray(data[stimulus], dtype=np.float64))
        for index, panel in enumerate(panels):
            if not any(stimulus in trace.terms for trace in panel.traces):
                continue
            response = _response_of(panel, stimulus, by_name, wiring)
            if response is None:
                continue
            y = np.asarray(data[response], dtype=np.float64)
            for n, (time, before, after) in enumerate(steps):
                end = steps[n + 1][0] if n + 1 < len(steps) else float(t[-1])
                result = step_response(t, y, time, before, after, end=end)
                marks.append(StepMark(index, stimulus, response, end, result))
    return marks


def panels_for(signals: Sequence[Signal], wiring: Wiring,
               specs: Sequence[PanelSpec] = ()) -> list[Panel]:
    """The scenario's stated panels when it states any, else the default layout."""
    return stated_panels(specs, signals, wiring) if specs else default_panels(signals, wiring)


def spec_from_dict(entry: Mapping[str, Any]) -> PanelSpec:
    """A PanelSpec from its JSON/YAML form {title, signals, ylim, limits}."""
    ylim = entry.get("ylim")
    return PanelSpec(str(entry.get("title", "")),
                     tuple(str(s) for s in entry.get("signals") or ()),
                     None if ylim is None else (float(ylim[0]), float(ylim[1])),
                     tuple(float(x) for x in entry.get("limits") or ()))


def spec_as_dict(spec: PanelSpec) -> dict[str, Any]:
    return {"title": spec.title, "signals": list(spec.signals),
            "ylim": None if spec.ylim is None else list(spec.ylim),
            "limits": list(spec.limits)}
