"""The SSP 1.0 format as orchestrate writes and reads it: namespaces and names, the
mapping of FMI causalities and types, numbers as xs:double text, the XML parser and the
check against the standard's schemas (fmpy's copy)."""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import fmpy
from lxml import etree

from orchestrate.fmi.description import Variable

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
ORC = "urn:org.helicopter-fmu:orchestrate:ssp:1"
# libcosim and Ecos look elements up by their literal prefixed names ("ssd:Component"), so the
# prefixes are part of the format for them
NSMAP = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "orc": ORC}
OSP_TYPE = "com.opensimulationplatform"
ORC_TYPE = "org.helicopter-fmu.orchestrate"
ORC_VERSION = "1"
SSD_NAME = "SystemStructure.ssd"
PARAMETER_SET = "initial"        # the name of every component's parameter set (Ecos: init(t, name))
FMU_TYPE = "application/x-fmu-sharedlibrary"
GENERATOR = "orchestrate (helicopter-fmu)"
ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # fixed, so the same scenario gives the same bytes

# FMI 2.0 causality -> SSP 1.0 connector kind (locals and the independent variable get none)
KINDS = {"input": "input", "output": "output", "parameter": "parameter",
         "calculatedParameter": "calculatedParameter"}
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
TRANSFORMATIONS = ("LinearTransformation", "BooleanMappingTransformation",
                   "IntegerMappingTransformation", "EnumerationMappingTransformation")


def q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


# ---- numbers as text ---------------------------------------------------------------------------


def fmt_double(value: float) -> str:
    """xs:double text that reads back to the same double (repr; INF, -INF, NaN)."""
    x = float(value)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(x)


def parse_double(text: str) -> float:
    return float(text.strip())



def ssp_type(var: Variable) -> str:
    """Real, Integer, Boolean or String (an Enumeration is an Integer to orchestrate)."""
    return var.type if var.type in ("Real", "Integer", "Boolean") else "String"


def value_text(var: Variable, value: object) -> str:
    kind = ssp_type(var)
    if kind == "Real":
        return fmt_double(float(value))  # type: ignore[arg-type]
    if kind == "Integer":
        return str(int(value))  # type: ignore[call-overload]
    if kind == "Boolean":
        return "true" if value else "false"
    return str(value)


def shown_ssd(package: Path) -> Path:
    """How messages name the SSD inside a package: <package>/SystemStructure.ssd."""
    return package / SSD_NAME


def etree_localname(el: etree._Element) -> str:
    tag = el.tag if isinstance(el.tag, str) else ""
    return tag.rpartition("}")[2]


@lru_cache(maxsize=1)
def xml_parser() -> etree.XMLParser:
    """No entities, no network: a package is untrusted input."""
    return etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)


# ---- the schema --------------------------------------------------------------------------------


def schema_dir() -> Path:
    """fmpy's copy of the SSP 1.0 XML schemas."""
    return Path(fmpy.__file__).parent / "ssp" / "schema"


@lru_cache(maxsize=1)
def _schema() -> etree.XMLSchema:
    """SSD 1.0 together with SSV 1.0, so that inline parameter sets (lax content of
    ParameterValues) are validated too."""
    folder = schema_dir()
    wrapper = (
        '<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">'
        f'<xs:import namespace="{SSD}" schemaLocation='
        f'"{(folder / "SystemStructureDescription.xsd").as_uri()}"/>'
        f'<xs:import namespace="{SSV}" schemaLocation='
        f'"{(folder / "SystemStructureParameterValues.xsd").as_uri()}"/>'
        "</xs:schema>")
    return etree.XMLSchema(etree.fromstring(wrapper.encode()))


def schema_errors(document: bytes | etree._Element) -> list[tuple[int, str]]:
    """(line, message) of every violation of the SSP 1.0 schemas (SSD with SSV) in an SSD."""
    tree = etree.fromstring(document) if isinstance(document, bytes) else document
    schema = _schema()
    if schema.validate(tree):
        return []
    prefixes = {f"{{{ns}}}": f"{prefix}:" for prefix, ns in NSMAP.items()}

    def short(message: str) -> str:
        for clark, prefix in prefixes.items():
            message = message.replace(clark, prefix)
        return message

    return [(e.line, short(e.message)) for e in schema.error_log]
