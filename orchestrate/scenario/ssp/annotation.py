"""orchestrate's own annotation of an SSP package (type org.helicopter-fmu.orchestrate,
one <orc:Scenario> under the SSD's Annotations): what SSP 1.0 cannot state (step, tolerance,
algorithm, order, step multiples, stimuli, output, the start values a stimulus binding
replaced). Writing and reading side by side, so that one reads back what the other wrote."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from lxml import etree

from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import FmuModel
from orchestrate.fmi.names import BOOLEAN, INTEGER, REAL
from orchestrate.scenario.ssp.format import (
    ORC,
    ORC_TYPE,
    ORC_VERSION,
    SSC,
    SSD,
    etree_localname,
    fmt_double,
    parse_double,
    q,
    value_text,
)
from orchestrate.scenario.stimuli import TableStimulus

if TYPE_CHECKING:  # the writer's argument (results.ssp_export builds it); type only
    from orchestrate.run.system import System


class Reader(Protocol):
    """What reading the annotation needs of the SSD reader (orchestrate.scenario.ssp.reader)."""

    models: dict[str, FmuModel]

    def at(self, el: etree._Element | None) -> Location: ...
    def mark(self, path: tuple[str | int, ...], el: etree._Element) -> None: ...
    def fail(self, message: str, el: etree._Element | None, fix: str | None = None
             ) -> UserError: ...
    def double(self, el: etree._Element, attr: str, default: float | None = None
               ) -> float | None: ...
    def file_in_package(self, el: etree._Element, uri: str, what: str) -> Path: ...


# ---- writing ----------------------------------------------------------------------------------


def write_annotation(root: etree._Element, system: System, table_sources: Mapping[str, str],
                     shadowed: Iterable[tuple[str, str, object]]) -> None:
    """<orc:Scenario> under root's Annotations: the scenario beyond SSP 1.0 (table files
    by their names in the package; shadowed: start values a stimulus binding replaced)."""
    scenario = system.scenario
    annotations = etree.SubElement(root, q(SSD, "Annotations"))
    ann = etree.SubElement(annotations, q(SSC, "Annotation"), type=ORC_TYPE)
    orc = etree.SubElement(ann, q(ORC, "Scenario"), version=ORC_VERSION,
                           algorithm=scenario.algorithm, step=fmt_double(scenario.experiment.step))
    if scenario.experiment.tolerance is not None:
        orc.set("tolerance", fmt_double(scenario.experiment.tolerance))
    if scenario.order is not None:
        order = etree.SubElement(orc, q(ORC, "Order"))
        for name in scenario.order:
            etree.SubElement(order, q(ORC, "Instance"), name=name)
    for name, entry in scenario.fmus.items():
        if entry.step_multiple != 1:
            etree.SubElement(orc, q(ORC, "StepMultiple"), instance=name,
                             value=str(entry.step_multiple))
    if scenario.stimuli:
        stimuli = etree.SubElement(orc, q(ORC, "Stimuli"))
        for target, spec in scenario.stimuli.items():
            el = etree.SubElement(stimuli, q(ORC, "Stimulus"), variable=target)
            for key, value in spec.model_dump().items():
                if value is None:
                    continue
                if isinstance(spec, TableStimulus) and key == "file":
                    value = table_sources[target]
                el.set(key, fmt_double(value) if isinstance(value, float) else str(value))
    for iname, vname, value in shadowed:
        var = system.instances[iname].model.variables[vname]
        etree.SubElement(orc, q(ORC, "Start"), instance=iname, variable=vname,
                         value=value_text(var, value))
    out = scenario.output
    out_el = etree.SubElement(orc, q(ORC, "Output"), plot="true" if out.plot else "false")
    if out.interval is not None:
        out_el.set("interval", fmt_double(out.interval))
    if out.dir is not None:
        out_el.set("dir", out.dir)
    if out.format != "csv":
        out_el.set("format", " ".join(out.formats))
    if out.record is not None:
        record = etree.SubElement(out_el, q(ORC, "Record"))
        for pattern in out.record:
            etree.SubElement(record, q(ORC, "Variable"), name=pattern)
    for plot in out.plots or []:
        plot_el = etree.SubElement(out_el, q(ORC, "Plot"), title=plot.title)
        if plot.ylim is not None:
            plot_el.set("ylim", " ".join(fmt_double(x) for x in plot.ylim))
        if plot.limits:
            plot_el.set("limits", " ".join(fmt_double(x) for x in plot.limits))
        for signal in plot.signals:
            etree.SubElement(plot_el, q(ORC, "Signal"), name=signal)


# ---- reading ----------------------------------------------------------------------------------

# the annotation: allowed attributes per element, and how its values read
_ORC_ATTRS: dict[str, set[str] | None] = {
    "Scenario": {"version", "algorithm", "step", "tolerance"},
    "Order": set(), "Instance": {"name"},
    "StepMultiple": {"instance", "value"},
    "Stimuli": set(), "Stimulus": None,   # a stimulus's keys are checked by the schema
    "Start": {"instance", "variable", "value"},
    "Output": {"plot", "interval", "dir", "format"},
    "Record": set(), "Variable": {"name"},
    "Plot": {"title", "ylim", "limits"}, "Signal": {"name"},
}


def read_annotation(reader: Reader, orc: etree._Element, data: dict[str, Any]) -> dict[
        tuple[str, str], str]:
    """Fill data from <orc:Scenario>; return the start values shadowed by stimuli."""
    def check(el: etree._Element) -> str:
        name = etree_localname(el)
        if el.tag != q(ORC, name) or name not in _ORC_ATTRS:
            raise reader.fail(f"unknown element <{el.tag}> in the {ORC_TYPE} annotation", el,
                              "export the scenario again with orchestrate export-ssp")
        allowed = _ORC_ATTRS[name]
        for attr in el.attrib if allowed is not None else ():
            if attr not in allowed:
                raise reader.fail(f"unknown attribute {attr!r} on <orc:{name}>", el,
                                  "allowed: " + (", ".join(sorted(allowed)) or "none"))
        return name

    def children(el: etree._Element, wanted: str) -> Iterable[etree._Element]:
        for child in el:
            if not isinstance(child.tag, str):
                continue
            if check(child) != wanted:
                raise reader.fail(f"<orc:{etree_localname(child)}> is not allowed in "
                                  f"<orc:{etree_localname(el)}>", child,
                                  f"only <orc:{wanted}> goes here")
            yield child

    check(orc)
    if orc.get("version") != ORC_VERSION:
        raise reader.fail(f"{ORC_TYPE} annotation version {orc.get('version')!r}; this "
                          f"orchestrate reads version {ORC_VERSION}", orc,
                          "export the scenario again with this orchestrate")
    if orc.get("algorithm") is not None:
        data["algorithm"] = orc.get("algorithm")
        reader.mark(("algorithm",), orc)
    step = reader.double(orc, "step")
    if step is not None:
        data["experiment"]["step"] = step
        reader.mark(("experiment", "step"), orc)
    tolerance = reader.double(orc, "tolerance")
    if tolerance is not None:
        data["experiment"]["tolerance"] = tolerance
        reader.mark(("experiment", "tolerance"), orc)
    shadowed: dict[tuple[str, str], str] = {}
    for el in orc:
        if not isinstance(el.tag, str):
            continue
        name = check(el)
        if name == "Order":
            reader.mark(("order",), el)
            data["order"] = []
            for i, inst in enumerate(children(el, "Instance")):
                data["order"].append(inst.get("name", ""))
                reader.mark(("order", i), inst)
        elif name == "StepMultiple":
            inst = el.get("instance", "")
            if inst not in data["fmus"]:
                raise reader.fail(f"step multiple for an unknown component {inst!r}", el,
                                  "components: " + ", ".join(data["fmus"]))
            text = el.get("value", "")
            try:
                value: object = int(text)
            except ValueError:
                value = text   # the schema check names it
            data["fmus"][inst]["step_multiple"] = value
            reader.mark(("fmus", inst, "step_multiple"), el)
        elif name == "Stimuli":
            reader.mark(("stimuli",), el)
            for stim in children(el, "Stimulus"):
                target = stim.get("variable", "")
                spec: dict[str, object] = {}
                for attr, text in stim.attrib.items():
                    if attr == "variable":
                        continue
                    spec[attr] = _stimulus_value(attr, text)
                if spec.get("type") == "table" and isinstance(spec.get("file"), str):
                    path = reader.file_in_package(stim, str(spec["file"]), "stimulus table")
                    spec["file"] = str(path)
                data["stimuli"][target] = spec
                reader.mark(("stimuli", target), stim)
                for attr in spec:
                    reader.mark(("stimuli", target, attr), stim)
        elif name == "Start":
            shadowed[(el.get("instance", ""), el.get("variable", ""))] = el.get("value", "")
            reader.mark(("fmus", el.get("instance", ""), "start", el.get("variable", "")), el)
        elif name == "Output":
            reader.mark(("output",), el)
            out: dict[str, object] = {}
            plot = el.get("plot")
            if plot is not None:
                if plot not in ("true", "false"):
                    raise reader.fail(f"plot={plot!r} is not true or false", el,
                                      "write plot=\"true\" or plot=\"false\"")
                out["plot"] = plot == "true"
            interval = reader.double(el, "interval")
            if interval is not None:
                out["interval"] = interval
            if el.get("dir") is not None:
                out["dir"] = el.get("dir")
            formats = (el.get("format") or "").split()
            if formats:
                out["format"] = formats[0] if len(formats) == 1 else formats
            for key in out:
                reader.mark(("output", key), el)
            for rec in el:
                if not isinstance(rec.tag, str):
                    continue
                kind = check(rec)
                if kind == "Plot":
                    plots = out.setdefault("plots", [])
                    assert isinstance(plots, list)
                    reader.mark(("output", "plots", len(plots)), rec)
                    plots.append(_plot(reader, rec, len(plots), children))
                    continue
                if kind != "Record":
                    raise reader.fail(f"<orc:{etree_localname(rec)}> is not allowed in "
                                      "<orc:Output>", rec,
                                      "only <orc:Record> and <orc:Plot> go here")
                out["record"] = []
                reader.mark(("output", "record"), rec)
                for i, var in enumerate(children(rec, "Variable")):
                    out["record"].append(var.get("name", ""))
                    reader.mark(("output", "record", i), var)
            data["output"] = out
        else:
            raise reader.fail(f"<orc:{name}> is not allowed in <orc:Scenario>", el,
                              "export the scenario again with orchestrate export-ssp")
    return shadowed


def _plot(reader: Reader, el: etree._Element, index: int,
          children: Callable[[etree._Element, str], Iterable[etree._Element]]
          ) -> dict[str, object]:
    """One <orc:Plot title ylim limits><orc:Signal name/>...</orc:Plot> as output.plots[i]."""
    plot: dict[str, object] = {"title": el.get("title", "")}
    for attr in ("ylim", "limits"):
        text = el.get(attr)
        if text is None:
            continue
        try:
            plot[attr] = [parse_double(x) for x in text.split()]
        except ValueError:
            raise reader.fail(f"{attr}={text!r} is not a list of numbers", el,
                              f"write numbers separated by spaces, e.g. {attr}=\"0 10\"") \
                from None
        reader.mark(("output", "plots", index, attr), el)
    signals: list[str] = []
    for j, signal in enumerate(children(el, "Signal")):
        signals.append(signal.get("name", ""))
        reader.mark(("output", "plots", index, "signals", j), signal)
    plot["signals"] = signals
    return plot


_STIMULUS_TEXT_FIELDS = {"type", "file", "column", "time_column", "interpolation"}


def _stimulus_value(attr: str, text: str) -> object:
    """Attribute text of a stimulus as the value the schema expects (numbers as floats; text
    that is no number stays text, so that the schema check names it)."""
    if attr in _STIMULUS_TEXT_FIELDS:
        return text
    try:
        return parse_double(text)
    except ValueError:
        return text


def restore_start_values(reader: Reader, orc: etree._Element | None, data: dict[str, Any],
                         shadowed: Mapping[tuple[str, str], str]) -> None:
    """A stimulated input's binding is the stimulus's first value (for other importers):
    drop it, and put back the start value the scenario had (<orc:Start>)."""
    fmus = data["fmus"]
    for target in data["stimuli"]:
        inst, _, var = target.partition(".")
        entry = fmus.get(inst)
        if entry is not None and var in entry.get("start", {}):
            del entry["start"][var]
            if not entry["start"]:
                del entry["start"]
    for (inst, var), text in shadowed.items():
        model = reader.models.get(inst)
        variable = model.variables.get(var) if model is not None else None
        if variable is None:
            raise reader.fail(f"start value for unknown variable {inst}.{var}", orc,
                              "export the scenario again with orchestrate export-ssp")
        try:
            value: object = (parse_double(text) if variable.type == REAL else int(text)
                             if variable.type == INTEGER else text == "true"
                             if variable.type == BOOLEAN else text)
        except ValueError:
            raise reader.fail(f"start value {text!r} of {inst}.{var} is not "
                              f"a {variable.type}", orc, "write a value of its type") from None
        fmus[inst].setdefault("start", {})[var] = value
