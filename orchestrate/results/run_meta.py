"""What a run's ``<name>.json`` records beyond its columns, so that the result folder alone
gives the report: the system (instances, connections, stimuli), the scenario's text and
stated plots, and the provenance (orchestrate.results.provenance); and the system as the plot layout
sees it."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from orchestrate.paths import display_path
from orchestrate.results.layout import PanelSpec, Wiring, spec_as_dict
from orchestrate.results.provenance import fmu_entry, provenance

if TYPE_CHECKING:
    from orchestrate.run.system import System


def stimulus_label(spec: Any) -> str:
    """A short text for a stimulus: its type and main figures."""
    kind = str(getattr(spec, "type", "stimulus"))
    g = "{:g}".format
    if kind == "constant":
        return f"constant {g(spec.value)}"
    if kind == "step":
        return f"step {g(spec.before)}\u2192{g(spec.after)} at {g(spec.time)} s"
    if kind == "ramp":
        return f"ramp {g(spec.before)}\u2192{g(spec.after)} at {g(spec.time)} s"
    if kind == "square":
        return f"square {g(spec.first)}/{g(spec.second)}, {g(spec.period)} s"
    if kind == "sine":
        return f"sine {g(spec.amplitude)} at {g(spec.frequency)} Hz"
    if kind == "table":
        return f"table {Path(str(spec.file)).name}"
    return kind


def system_meta(system: System) -> dict[str, Any]:
    return {
        "instances": [{"name": name, "model": inst.model.model_name,
                       "outputs": len(inst.model.of_causality("output"))}
                      for name, inst in system.instances.items()],
        "connections": [[str(c.src), str(c.dst)] for c in system.connections],
        "stimuli": {str(s.target): stimulus_label(s.spec) for s in system.stimuli},
    }


def provenance_meta(system: System) -> dict[str, object]:
    fmus = [fmu_entry(name, inst.model.path, inst.model.model_name, inst.model.guid,
                      inst.model.generation_tool)
            for name, inst in system.instances.items()]
    return provenance(fmus, system.scenario.file)


def scenario_meta(system: System) -> dict[str, Any]:
    scenario = system.scenario
    text = ""
    if scenario.file is not None:
        try:
            text = scenario.file.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            text = ""
    return {"scenario_file": display_path(scenario.file) if scenario.file else None,
            "scenario_text": text, "description": scenario.description}


def run_meta(system: System) -> dict[str, Any]:
    """Everything above, as the keys added to the run's JSON."""
    return {**scenario_meta(system), "system": system_meta(system),
            "plots": [spec_as_dict(p) for p in plot_specs(system)],
            "provenance": provenance_meta(system)}


def wiring(system: System) -> Wiring:
    """The connections and stimulated inputs, as the plot layout needs them."""
    return Wiring([(str(c.src), str(c.dst)) for c in system.connections],
                  [str(s.target) for s in system.stimuli])


def plot_specs(system: System) -> list[PanelSpec]:
    """The scenario's stated panels (output.plots), [] for the default layout."""
    return [PanelSpec(p.title, tuple(p.signals), None if p.ylim is None else
                      (p.ylim[0], p.ylim[1]), tuple(p.limits))
            for p in system.scenario.output.plots or []]
