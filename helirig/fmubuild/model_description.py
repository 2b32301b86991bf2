"""modelDescription.xml of one FMU: both interfaces, the variables, and <ModelStructure>.

The dependencies in <ModelStructure> of an FMU with continuous states come from a file its
code generator writes (the table's ``[model_exchange] dependencies``); they are checked here
against the interface before they are written.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from helirig.fmubuild.interface import (
    GENERATION_TOOL,
    LOG_CATEGORIES,
    UNITS,
    InterfaceError,
    ModelInterface,
    Variable,
)


def _xml_value(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def _xml_bound(v: Variable, bound: float) -> str:
    """A min/max attribute: xs:int for an Integer variable, xs:double otherwise."""
    return str(int(bound)) if v.type == "Integer" else repr(bound)


Dependencies = dict[str, dict[str, list[str]]]


def _dependency_lists(iface: ModelInterface, dependencies: Dependencies | None,
                      where: str) -> tuple[dict[str, list[str]], dict[str, list[str]] | None]:
    """Per output and state derivative the knowns it depends on (continuous time), and per
    initial unknown those of initialisation (None: the attribute is left out, which means
    "depends on every known")."""
    by_name = {v.name: v for v in iface.variables}
    inputs = {v.name for v in iface.variables if v.causality == "input"}
    if dependencies is None:
        if iface.states:
            raise InterfaceError(f"{iface.source}: an FMU with states needs the dependency "
                                 f"lists of {iface.dependencies}")
        return {v.name: list(v.depends_on) for v in iface.variables
                if v.causality == "output"}, None
    continuous = dependencies.get("continuous", {})
    initial = dependencies.get("initial", {})
    states = set(iface.states)
    exact = {v.name for v in iface.variables if v.initial == "exact"} | inputs
    needed_c = {v.name for v in iface.variables
                if v.causality == "output" or v.derivative_of is not None}
    for table, knowns, needed, kind in (
            (continuous, states | inputs, needed_c, "states and inputs"),
            (initial, exact, None, "inputs and variables with initial=\"exact\"")):
        for unknown, deps in table.items():
            if unknown not in by_name:
                raise InterfaceError(f"{where}: {unknown!r} is not a variable of {iface.name}")
            stray = [d for d in deps if d not in knowns]
            if stray:
                raise InterfaceError(f"{where}: {unknown} depends on {stray}, but dependencies "
                                     f"are on {kind} only; regenerate it (python build_fmu.py)")
        if needed is not None and needed - set(table):
            raise InterfaceError(f"{where}: no dependencies for {sorted(needed - set(table))}; "
                                 f"regenerate it (python build_fmu.py)")
    return dict(continuous), dict(initial)


def _flag(iface: ModelInterface, name: str) -> str:
    """A capability attribute ([capabilities] of the table, else the default)."""
    return "true" if iface.capability(name) else "false"


def _attributes(iface: ModelInterface, specific: dict[str, str]) -> dict[str, str]:
    """The attributes of <ModelExchange> or <CoSimulation>: the interface's own (specific)
    between the ones both share."""
    return {
        "modelIdentifier": iface.name,
        "needsExecutionTool": _flag(iface, "needsExecutionTool"),
        **specific,
        "canBeInstantiatedOnlyOncePerProcess": _flag(iface, "canBeInstantiatedOnlyOncePerProcess"),
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": _flag(iface, "canGetAndSetFMUstate"),
        "canSerializeFMUstate": _flag(iface, "canSerializeFMUstate"),
        "providesDirectionalDerivative": "true" if iface.provides_directional_derivative
        else "false",
    }


def _model_exchange_attributes(iface: ModelInterface) -> dict[str, str]:
    return _attributes(iface, {"completedIntegratorStepNotNeeded": "true"})


def _co_simulation_attributes(iface: ModelInterface) -> dict[str, str]:
    return _attributes(iface, {
        "canHandleVariableCommunicationStepSize":
            _flag(iface, "canHandleVariableCommunicationStepSize"),
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
    })


def model_description_xml(iface: ModelInterface, source_files: list[str],
                          dependencies: Dependencies | None = None,
                          dependencies_source: str = "dependencies") -> bytes:
    """modelDescription.xml for an FMI 2.0 FMU with both interfaces, byte-for-byte
    reproducible. `dependencies` are the generated lists an FMU with states needs
    (see _dependency_lists); `dependencies_source` names their file in messages."""
    outputs_deps, initial_deps = _dependency_lists(iface, dependencies, dependencies_source)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": iface.name,
        "guid": iface.guid,
        "description": iface.description,
        "version": iface.version,
        "generationTool": GENERATION_TOOL,
        "variableNamingConvention": "flat",
        "numberOfEventIndicators": str(iface.number_of_event_indicators),
    })
    interfaces = [("ModelExchange", _model_exchange_attributes(iface))]
    if iface.co_simulation:
        interfaces.append(("CoSimulation", _co_simulation_attributes(iface)))
    for element, attributes in interfaces:
        interface = ET.SubElement(root, element, attributes)
        files = ET.SubElement(interface, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", {"name": name})
    used_units = sorted({v.unit for v in iface.variables if v.unit})
    units = ET.SubElement(root, "UnitDefinitions") if used_units else None   # none: no element
    for unit in used_units:
        u = ET.SubElement(units, "Unit", {"name": unit})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[unit].items()})
    cats = ET.SubElement(root, "LogCategories")
    for cname, cdesc in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", {"name": cname, "description": cdesc})
    exp = {"startTime": repr(iface.experiment.start), "stopTime": repr(iface.experiment.stop),
           "stepSize": repr(iface.experiment.step)}
    if iface.experiment.tolerance is not None:
        exp["tolerance"] = repr(iface.experiment.tolerance)
    ET.SubElement(root, "DefaultExperiment", exp)
    index = {v.name: i for i, v in enumerate(iface.variables, start=1)}
    mv = ET.SubElement(root, "ModelVariables")
    for v in iface.variables:
        attrs = {"name": v.name, "valueReference": str(v.value_reference),
                 "description": v.description, "causality": v.causality,
                 "variability": v.variability}
        if v.initial is not None and v.causality != "parameter":
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        tattrs: dict[str, str] = {}
        if v.start is not None:
            tattrs["start"] = _xml_value(v.start)
        if v.unit:
            tattrs["unit"] = v.unit
        lower = v.min if v.min is not None else (0.0 if v.check != "finite" else None)
        if lower is not None:
            tattrs["min"] = _xml_bound(v, lower)
        if v.max is not None:
            tattrs["max"] = _xml_bound(v, v.max)
        if v.derivative_of is not None:
            tattrs["derivative"] = str(index[v.derivative_of])
        ET.SubElement(sv, v.type, tattrs)

    def unknown(parent: ET.Element, name: str, deps: list[str] | None) -> None:
        attrs = {"index": str(index[name])}
        if deps is not None:
            attrs["dependencies"] = " ".join(str(i) for i in sorted(index[d] for d in deps))
        ET.SubElement(parent, "Unknown", attrs)

    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in iface.variables if v.causality == "output"]
    if outputs:
        out_el = ET.SubElement(ms, "Outputs")
        for v in outputs:
            unknown(out_el, v.name, outputs_deps[v.name])
    derivatives = [v for v in iface.variables if v.derivative_of is not None]
    if derivatives:
        der_el = ET.SubElement(ms, "Derivatives")
        for v in derivatives:
            unknown(der_el, v.name, outputs_deps[v.name])
    unknowns = [v for v in iface.variables
                if (v.causality == "output" and v.initial == "calculated")
                or v.causality == "calculatedParameter" or v.derivative_of is not None]
    if unknowns:
        ini = ET.SubElement(ms, "InitialUnknowns")
        for v in sorted(unknowns, key=lambda v: index[v.name]):
            unknown(ini, v.name, None if initial_deps is None else initial_deps[v.name])
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")
