"""Writing a scenario as an SSP 1.0 package: the SystemStructureDescription of a validated
system (components, connectors, parameter sets, connections, units, the default experiment
with the OSP step) and a deterministic ZIP holding it and every file once in resources/.
The rest of the scenario goes into orchestrate's annotation
(orchestrate.scenario.ssp.annotation)."""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import Variable
from orchestrate.run.system import System, build_system
from orchestrate.scenario.schema import Scenario
from orchestrate.scenario.ssp.annotation import write_annotation
from orchestrate.scenario.ssp.format import (
    BASE_UNITS,
    FMU_TYPE,
    GENERATOR,
    KINDS,
    NSMAP,
    OSP,
    OSP_TYPE,
    PARAMETER_SET,
    SSC,
    SSD,
    SSD_NAME,
    SSV,
    ZIP_TIME,
    fmt_double,
    q,
    schema_errors,
    ssp_type,
    value_text,
)
from orchestrate.scenario.stimuli import TableStimulus, evaluate
from orchestrate.scenario.values import scalar_as_type


@dataclass
class _Resources:
    """Files going into resources/: one entry per distinct content, unique names."""

    by_hash: dict[str, str] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)     # archive name -> file

    def add(self, path: Path) -> str:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest in self.by_hash:
            return self.by_hash[digest]
        name, i = f"resources/{path.name}", 1
        while name in self.files:
            i += 1
            name = f"resources/{path.stem}_{i}{path.suffix}"
        self.by_hash[digest] = name
        self.files[name] = path
        return name


@dataclass(frozen=True)
class ExportSummary:
    path: Path
    components: int
    connections: int
    bound: int
    resources: tuple[str, ...]


NOT_EXPORTED = frozenset({"Binary", "UInt32", "Int64", "UInt64"})
"""FMI 3.0 types a scenario sets whose values export-ssp does not carry (yet)."""


def _check_connectors(system: System) -> None:
    """UserError for a connected or stimulated variable of a type no SSP connector that
    export-ssp writes carries (the FMI 3.0 UInt32, Int64, UInt64)."""
    ends = [(ref, c.where) for c in system.connections for ref in (c.src, c.dst)]
    ends += [(s.target, s.where) for s in system.stimuli]
    for ref, where in ends:
        var = system.variable(ref)
        if var.type in NOT_EXPORTED:
            raise UserError(f"{ref} is a {var.type} variable: it has no SSP connector type "
                            f"orchestrate writes (Real, Integer, Boolean, String), so its "
                            f"connection or stimulus cannot be exported", where,
                            "run the scenario itself rather than an SSP package of it")


def _stimulus_start(system: System) -> dict[tuple[str, str], object]:
    """The value each stimulated input gets for the first step (bound in the SSP, so that an
    importer that knows nothing of stimuli starts from it)."""
    values: dict[tuple[str, str], object] = {}
    for stim in system.stimuli:
        x = float(evaluate(stim.spec, np.array([system.start]), stim.table)[0])
        values[(stim.target.instance, stim.target.variable)] = scalar_as_type(
            x, stim.variable.type)
    return values



def _typed(parent: etree._Element, ns: str, var: Variable, value: object | None = None,
           unit: bool = False) -> etree._Element:
    """<ssc:Real unit=.../> under a connector, or <ssv:Real value=.../> under a parameter."""
    el = etree.SubElement(parent, q(ns, ssp_type(var)))
    if value is not None:
        el.set("value", value_text(var, value))
    if unit and var.unit:
        el.set("unit", var.unit)
    return el


def _unit_definitions(system: System, used: set[str]) -> dict[str, Any]:
    """Unit name -> fmpy Unit (with BaseUnit) of every unit a connector uses; UserError when
    two FMUs define one name differently."""
    found: dict[str, tuple[Any, str]] = {}
    for inst in system.instances.values():
        for unit in inst.model.unit_definitions:
            if unit.name not in used:
                continue
            if unit.name in found:
                other, where = found[unit.name]
                if _base_unit(other) != _base_unit(unit):
                    raise UserError(f"unit {unit.name!r} is defined differently by {where} "
                                    f"and {inst.model.path.name}", None,
                                    "an SSP package defines each unit once; make the FMUs "
                                    "agree on the unit's BaseUnit")
                continue
            found[unit.name] = (unit, inst.model.path.name)
    return {name: unit for name, (unit, _) in sorted(found.items())}


def _base_unit(unit: Any) -> dict[str, str]:
    base = unit.baseUnit
    if base is None:
        return {}
    out = {k: str(int(getattr(base, k))) for k in BASE_UNITS if int(getattr(base, k) or 0)}
    if float(base.factor) != 1.0:
        out["factor"] = fmt_double(base.factor)
    if float(base.offset) != 0.0:
        out["offset"] = fmt_double(base.offset)
    return out


def build_ssd(system: System, fmu_sources: Mapping[str, str],
              table_sources: Mapping[str, str]) -> etree._Element:
    """The SystemStructureDescription of a validated system (FMU and table file names as
    they are in the package)."""
    scenario = system.scenario
    root = etree.Element(q(SSD, "SystemStructureDescription"), nsmap=NSMAP)
    root.set("version", "1.0")
    root.set("name", system.name)
    root.set("generationTool", GENERATOR)
    sys_el = etree.SubElement(root, q(SSD, "System"), name=system.name)
    if scenario.description is not None:
        sys_el.set("description", scenario.description)

    _check_connectors(system)
    start_of_stimulus = _stimulus_start(system)
    used = {(c.src.instance, c.src.variable) for c in system.connections}
    used |= {(c.dst.instance, c.dst.variable) for c in system.connections}
    used |= set(start_of_stimulus)
    shadowed: list[tuple[str, str, object]] = []   # start values a stimulus binding replaces
    units: set[str] = set()
    elements = etree.SubElement(sys_el, q(SSD, "Elements"))
    for name, inst in system.instances.items():
        comp = etree.SubElement(elements, q(SSD, "Component"), name=name, type=FMU_TYPE,
                                source=fmu_sources[name], implementation="CoSimulation")
        bound: dict[str, tuple[Variable, object]] = {}
        for var, value in inst.values:
            if var.type in NOT_EXPORTED:
                raise UserError(f"{name}.{var.name} is a {var.type} variable: its value has "
                                f"no SSP parameter type orchestrate writes (Real, Integer, "
                                f"Boolean, String)", system.scenario.where("fmus", name),
                                "leave it at the FMU's start value, or run the scenario "
                                "itself rather than an SSP package of it")
            bound[var.name] = (var, value)
        for (iname, vname), value in start_of_stimulus.items():
            if iname != name:
                continue
            if vname in bound:
                shadowed.append((name, vname, bound[vname][1]))
            bound[vname] = (inst.model.variables[vname], value)
        names = {v for i, v in used if i == name} | set(bound)
        connectors = [v for v in inst.model.variables.values()
                      if v.name in names and v.causality in KINDS]
        if connectors:
            conns = etree.SubElement(comp, q(SSD, "Connectors"))
            for var in connectors:
                el = etree.SubElement(conns, q(SSD, "Connector"), name=var.name,
                                      kind=KINDS[var.causality])
                _typed(el, SSC, var, unit=var.unit is not None)
                if var.unit:
                    units.add(var.unit)
        if bound:
            bindings = etree.SubElement(comp, q(SSD, "ParameterBindings"))
            binding = etree.SubElement(bindings, q(SSD, "ParameterBinding"))
            values = etree.SubElement(binding, q(SSD, "ParameterValues"))
            pset = etree.SubElement(values, q(SSV, "ParameterSet"), version="1.0",
                                    name=PARAMETER_SET)
            params = etree.SubElement(pset, q(SSV, "Parameters"))
            for var, value in bound.values():
                p = etree.SubElement(params, q(SSV, "Parameter"), name=var.name)
                _typed(p, SSV, var, value)
        if inst.step_multiple > 1:   # libcosim: a step size hint n*h gives decimation n
            annotations = etree.SubElement(comp, q(SSD, "Annotations"))
            ann = etree.SubElement(annotations, q(SSC, "Annotation"), type=OSP_TYPE)
            etree.SubElement(ann, q(OSP, "StepSizeHint"),
                             value=fmt_double(inst.step_multiple * system.step))
    if system.connections:
        connections = etree.SubElement(sys_el, q(SSD, "Connections"))
        for c in system.connections:
            etree.SubElement(connections, q(SSD, "Connection"), startElement=c.src.instance,
                             startConnector=c.src.variable, endElement=c.dst.instance,
                             endConnector=c.dst.variable)

    definitions = _unit_definitions(system, units)
    missing = units - set(definitions)
    if missing:   # a unit the FMU does not define: say nothing rather than something wrong
        for el in root.iter(q(SSC, "Real")):
            if el.get("unit") in missing:
                del el.attrib["unit"]
    if definitions:
        units_el = etree.SubElement(root, q(SSD, "Units"))
        for uname, unit in definitions.items():
            u = etree.SubElement(units_el, q(SSC, "Unit"), name=uname)
            etree.SubElement(u, q(SSC, "BaseUnit"), _base_unit(unit))

    exp = etree.SubElement(root, q(SSD, "DefaultExperiment"),
                           startTime=fmt_double(system.start), stopTime=fmt_double(system.stop))
    annotations = etree.SubElement(exp, q(SSD, "Annotations"))
    ann = etree.SubElement(annotations, q(SSC, "Annotation"), type=OSP_TYPE)
    algorithm = etree.SubElement(ann, q(OSP, "Algorithm"))
    etree.SubElement(algorithm, q(OSP, "FixedStepAlgorithm"),
                     baseStepSize=fmt_double(system.step))

    write_annotation(root, system, table_sources, shadowed)
    return root


def _write_package(out: Path, ssd: bytes, resources: _Resources) -> None:
    def entry(name: str) -> zipfile.ZipInfo:
        info = zipfile.ZipInfo(name, date_time=ZIP_TIME)
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = 0o644 << 16
        return info

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    except OSError as exc:
        raise UserError(f"cannot write {out}: {exc.strerror or exc}", Location(out),
                        "choose another output file with -o") from None
    try:
        with os.fdopen(fd, "wb") as handle, zipfile.ZipFile(handle, "w") as archive:
            archive.writestr(entry(SSD_NAME), ssd)
            for name, path in resources.files.items():
                archive.writestr(entry(name), path.read_bytes())
        os.replace(tmp, out)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise UserError(f"cannot write {out}: {exc.strerror or exc}", Location(out),
                        "choose another output file with -o") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def export_ssp(scenario: Scenario, out: str | Path) -> Path:
    """Write the scenario as an SSP 1.0 package at out (a .ssp file) and return its path.
    The scenario is validated against its FMUs first (UserError as for a run)."""
    return export(scenario, Path(out)).path


def export(scenario: Scenario, out: Path) -> ExportSummary:
    if out.suffix.lower() != ".ssp":
        raise UserError(f"{out}: an SSP package is a .ssp file", Location(out),
                        f"name it e.g. {out.with_suffix('.ssp').name}")
    system = build_system(scenario)
    resources = _Resources()
    fmu_sources = {name: resources.add(inst.model.path)
                   for name, inst in system.instances.items()}
    table_sources = {str(s.target): resources.add((scenario.base_dir / s.spec.file).resolve())
                     for s in system.stimuli if isinstance(s.spec, TableStimulus)}
    root = build_ssd(system, fmu_sources, table_sources)
    data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    errors = schema_errors(data)
    if errors:  # a bug in this module, not a user error
        raise RuntimeError("orchestrate.ssp wrote an SSD that is not valid SSP 1.0: "
                           + "; ".join(f"line {line}: {msg}" for line, msg in errors))
    _write_package(out, data, resources)
    bound = sum(len(p) for p in root.iter(q(SSV, "Parameters")))
    return ExportSummary(out, len(system.instances), len(system.connections), bound,
                         tuple(resources.files))
