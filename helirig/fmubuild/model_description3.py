"""modelDescription.xml and sources/buildDescription.xml of an FMU's FMI 3.0 variant, from the
same interface table as the FMI 2.0 one (model_description.py).

The FMI 3.0 FMU has the same variables with the same value references, plus the independent
variable `time` (value reference 0, which FMI 2.0 leaves unused): Real becomes
Float64, Integer Int32, Boolean Boolean, and an Integer with `items` an Enumeration whose
type <TypeDefinitions> declares (item i has value i). <ModelStructure> names value
references (FMI 3.0) where FMI 2.0 names indices, and the instantiationToken replaces the
GUID. The table's event indicators (state events; FMI 2.0 only counts them) are
<EventIndicator> elements naming their variables. SensorNoise and Controller (no continuous
states, time events at their sample instants) have event mode in Co-Simulation; an FMU with
directional derivatives also provides adjoint ones (the transposed product of the same
Jacobian).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from helirig.fmubuild.interface import (
    BINARY_CAPACITY,
    GENERATION_TOOL,
    INTEGER_RANGES,
    LOG_CATEGORIES,
    UNITS,
    ModelInterface,
    Variable,
)
from helirig.fmubuild.model_description import (
    Dependencies,
    _dependency_lists,
    _flag,
    _xml_bound,
    _xml_value,
)

FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
TIME = "time"   # the independent variable FMI 3.0 requires, value reference 0 (fmi3GetFloat64)


def enumeration_type(v: Variable) -> str:
    """The <EnumerationType> name of an Integer with items."""
    return f"{v.name}_type"


def has_event_mode(iface: ModelInterface) -> bool:
    """Co-Simulation event mode for the FMUs whose only discontinuities are time events (the
    sampled ones, without continuous states; MODEL_HAS_EVENT_MODE of the generated C)."""
    return not iface.states


def _common(iface: ModelInterface) -> dict[str, str]:
    derivatives = "true" if iface.provides_directional_derivative else "false"
    return {
        "modelIdentifier": iface.name,
        "needsExecutionTool": _flag(iface, "needsExecutionTool"),
        "canBeInstantiatedOnlyOncePerProcess": _flag(iface, "canBeInstantiatedOnlyOncePerProcess"),
        "canGetAndSetFMUState": _flag(iface, "canGetAndSetFMUstate"),
        "canSerializeFMUState": _flag(iface, "canSerializeFMUstate"),
        "providesDirectionalDerivatives": derivatives,
        "providesAdjointDerivatives": derivatives,
    }


def _model_exchange_attributes(iface: ModelInterface) -> dict[str, str]:
    return {**_common(iface), "needsCompletedIntegratorStep": "false"}


def _co_simulation_attributes(iface: ModelInterface) -> dict[str, str]:
    events = "true" if has_event_mode(iface) else "false"
    return {
        **_common(iface),
        "canHandleVariableCommunicationStepSize":
            _flag(iface, "canHandleVariableCommunicationStepSize"),
        "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": events,
        "hasEventMode": events,
    }


def _xml(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")


def model_description3_xml(iface: ModelInterface, dependencies: Dependencies | None = None,
                           dependencies_source: str = "dependencies") -> bytes:
    """modelDescription.xml of the FMI 3.0 FMU with both interfaces, byte-for-byte
    reproducible (the dependencies as for model_description_xml)."""
    outputs_deps, initial_deps = _dependency_lists(iface, dependencies, dependencies_source)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": iface.name,
        "instantiationToken": iface.instantiation_token,
        "description": iface.description,
        "version": iface.version,
        "generationTool": GENERATION_TOOL,
        "variableNamingConvention": "flat",
    })
    if iface.model_exchange:
        ET.SubElement(root, "ModelExchange", _model_exchange_attributes(iface))
    if iface.co_simulation:
        ET.SubElement(root, "CoSimulation", _co_simulation_attributes(iface))
    used_units = sorted({v.unit for v in iface.variables if v.unit})
    if used_units:
        units = ET.SubElement(root, "UnitDefinitions")
        for unit in used_units:
            u = ET.SubElement(units, "Unit", {"name": unit})
            ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[unit].items()})
    enumerations = [v for v in iface.variables if v.items]
    if enumerations:
        types = ET.SubElement(root, "TypeDefinitions")
        for v in enumerations:
            t = ET.SubElement(types, "EnumerationType", {"name": enumeration_type(v)})
            for value, item in enumerate(v.items):
                ET.SubElement(t, "Item", {"name": item, "value": str(value)})
    cats = ET.SubElement(root, "LogCategories")
    for cname, cdesc in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", {"name": cname,
                                         "description": cdesc.replace("fmi2", "fmi3")})
    exp = {"startTime": repr(iface.experiment.start), "stopTime": repr(iface.experiment.stop)}
    if iface.experiment.tolerance is not None:
        exp["tolerance"] = repr(iface.experiment.tolerance)
    exp["stepSize"] = repr(iface.experiment.step)
    ET.SubElement(root, "DefaultExperiment", exp)
    vr = {v.name: v.value_reference for v in iface.variables}
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", {"name": TIME, "valueReference": "0",
                                  "description": "Simulation time", "causality": "independent",
                                  "variability": "continuous"})
    for v in iface.variables:
        if iface.fmi_version == 3:
            _variable3(mv, v, vr, iface)
            continue
        attrs = {"name": v.name, "valueReference": str(v.value_reference),
                 "description": v.description.replace("fmi2GetDerivatives",
                                                      "fmi3GetContinuousStateDerivatives"),
                 "causality": v.causality, "variability": v.variability}
        if v.initial is not None and v.causality != "parameter":
            attrs["initial"] = v.initial
        if v.items:
            attrs["declaredType"] = enumeration_type(v)
        if v.unit:
            attrs["unit"] = v.unit
        lower = v.min if v.min is not None else (0.0 if v.check != "finite" else None)
        if lower is not None:
            attrs["min"] = _xml_bound(v, lower)
        if v.max is not None:
            attrs["max"] = _xml_bound(v, v.max)
        if v.start is not None:
            attrs["start"] = _xml_value(v.start)
        if v.derivative_of is not None:
            attrs["derivative"] = str(vr[v.derivative_of])
        ET.SubElement(mv, "Enumeration" if v.items else FMI3_TYPES[v.type], attrs)

    def unknown(element: str, name: str, deps: list[str] | None) -> None:
        attrs = {"valueReference": str(vr[name])}
        if deps is not None:
            attrs["dependencies"] = " ".join(str(i) for i in sorted(vr[d] for d in deps))
        ET.SubElement(ms, element, attrs)

    ms = ET.SubElement(root, "ModelStructure")
    for v in iface.variables:
        if v.causality == "output":
            unknown("Output", v.name, outputs_deps[v.name])
    for v in iface.variables:
        if v.derivative_of is not None:
            unknown("ContinuousStateDerivative", v.name, outputs_deps[v.name])
    for v in iface.variables:
        if v.clocks:
            continue   # clocked outputs are no initial unknowns
        if (v.causality == "output" and v.initial == "calculated") \
                or v.causality == "calculatedParameter" or v.derivative_of is not None:
            unknown("InitialUnknown", v.name,
                    None if initial_deps is None else initial_deps[v.name])
    for name in iface.event_indicators:
        # no dependencies attribute: an indicator may depend on every state and input (the
        # Helicopter's, resting on a stop, is the elevation acceleration)
        unknown("EventIndicator", name, None)
    return _xml(root)


def _bound3(v: Variable, bound: float) -> str:
    return str(int(bound)) if v.type in INTEGER_RANGES else repr(bound)


def _value3(v: Variable, value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(int(value)) if v.type in INTEGER_RANGES else repr(value)


def _variable3(mv: ET.Element, v: Variable, vr: dict[str, int], iface: ModelInterface) -> None:
    """One variable of an FMI 3.0-only table: its FMI 3.0 type, <Dimension>, the start value
    (of an array: one per element; String and Binary: <Start>), a Clock's interval, the
    clock of a clocked variable."""
    attrs = {"name": v.name, "valueReference": str(v.value_reference),
             "description": v.description, "causality": v.causality,
             "variability": v.variability}
    if v.type == "Clock":
        attrs["intervalVariability"] = v.interval_variability or ""
        if v.interval is not None:
            attrs["intervalDecimal"] = repr(v.interval)
        ET.SubElement(mv, "Clock", attrs)
        return
    if v.initial is not None and v.causality not in ("parameter", "structuralParameter"):
        attrs["initial"] = v.initial
    if v.items:
        attrs["declaredType"] = enumeration_type(v)
    if v.unit:
        attrs["unit"] = v.unit
    if v.clocks:
        attrs["clocks"] = " ".join(str(vr[c]) for c in v.clocks)
    lower = v.min if v.min is not None else (0.0 if v.check != "finite" else None)
    if lower is not None and v.type not in ("String", "Binary", "Boolean"):
        attrs["min"] = _bound3(v, lower)
    if v.max is not None and v.type not in ("String", "Binary", "Boolean"):
        attrs["max"] = _bound3(v, v.max)
    if v.type == "Binary":
        attrs["maxSize"] = str(BINARY_CAPACITY)
    if v.start is not None and v.type not in ("String", "Binary"):
        values = v.start if isinstance(v.start, tuple) else (v.start,)
        if v.dimensions and len(values) == 1:
            # one value per element (a structural parameter's size: its start)
            count = 1
            for d in v.dimensions:
                count *= int(iface.variable(d).start or 0) if isinstance(d, str) else d
            values = values * count
        attrs["start"] = " ".join(_value3(v, x) for x in values)
    element = "Enumeration" if v.items else FMI3_TYPES.get(v.type, v.type)
    e = ET.SubElement(mv, element, attrs)
    for d in v.dimensions:
        ET.SubElement(e, "Dimension", {"valueReference": str(vr[d])} if isinstance(d, str)
                      else {"start": str(d)})
    if v.type == "String" and v.start is not None:
        ET.SubElement(e, "Start", {"value": str(v.start)})
    if v.type == "Binary" and isinstance(v.start, bytes):
        ET.SubElement(e, "Start", {"value": v.start.hex()})


def build_description_xml(iface: ModelInterface, source_files: list[str]) -> bytes:
    """sources/buildDescription.xml: one C99 build of the .c files in sources/ (the header
    folder is sources/ itself; the FMI headers are the importer's)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": iface.name})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    return _xml(root)
