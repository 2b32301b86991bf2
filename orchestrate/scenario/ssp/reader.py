"""Reading an SSP package into plain data (as libcosim's ssp_parser does): the archive
checked and extracted, the SSD parsed and checked against the SSP 1.0 schemas, and its
components, connectors, parameter sets, connections, experiment and orchestrate's annotation
turned into the data of a scenario, with the SSD line of every node. Turning that data into
a scenario is orchestrate.scenario.ssp.loader."""

from __future__ import annotations

import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import unquote, urlparse

from lxml import etree

from orchestrate.errors import Location, UserError
from orchestrate.fmi import archive
from orchestrate.fmi.description import FmuFileError, FmuModel, read_model, variable_hint
from orchestrate.scenario.ssp.annotation import read_annotation, restore_start_values
from orchestrate.scenario.ssp.format import (
    FMU_TYPE,
    KINDS,
    ORC,
    ORC_TYPE,
    OSP,
    OSP_TYPE,
    SSC,
    SSD,
    SSD_NAME,
    SSV,
    TRANSFORMATIONS,
    etree_localname,
    parse_double,
    q,
    schema_errors,
    shown_ssd,
    ssp_type,
    xml_parser,
)


class Reader:
    """Turns a parsed SSD into the data of a scenario plus the line of every node."""

    def __init__(self, package: Path, folder: Path, root: etree._Element):
        self.package = package
        self.shown = shown_ssd(package)
        self.folder = folder
        self.root = root
        self.lines: dict[tuple[str | int, ...], tuple[int, int]] = {}
        self.models: dict[str, FmuModel] = {}
        self.connectors: dict[str, dict[str, etree._Element]] = {}
        self.hints: dict[str, tuple[float | None, etree._Element]] = {}

    # -- helpers --------------------------------------------------------------------------------
    def at(self, el: etree._Element | None) -> Location:
        return Location(self.shown, el.sourceline if el is not None else None)

    def mark(self, path: tuple[str | int, ...], el: etree._Element) -> None:
        self.lines[path] = (el.sourceline or 0, 1)

    def fail(self, message: str, el: etree._Element | None, fix: str | None = None
             ) -> UserError:
        return UserError(message, self.at(el), fix)

    def double(self, el: etree._Element, attr: str, default: float | None = None
               ) -> float | None:
        text = el.get(attr)
        if text is None:
            return default
        try:
            return parse_double(text)
        except ValueError:
            raise self.fail(f"{attr}={text!r} is not a number", el,
                            f"write a number, e.g. {attr}=\"0.01\"") from None

    def file_in_package(self, el: etree._Element, uri: str, what: str) -> Path:
        parsed = urlparse(uri)
        if parsed.scheme or parsed.netloc or uri.startswith("/"):
            raise self.fail(f"{what} {uri!r} is not a relative path inside the package", el,
                            "put the file into the package and refer to it relative to "
                            f"{SSD_NAME}, e.g. resources/{PurePosixPath(parsed.path).name}")
        path = (self.folder / unquote(parsed.path)).resolve()
        if not path.is_relative_to(self.folder.resolve()) or not path.is_file():
            inside = sorted(str(p.relative_to(self.folder)) for p in self.folder.rglob("*")
                            if p.is_file() and p.name != SSD_NAME)
            raise self.fail(f"{what} {uri!r} is not in the package", el,
                            "add the file to the package or correct the name; the package "
                            "holds: " + (", ".join(inside) or "nothing besides " + SSD_NAME))
        return path

    # -- the parts ------------------------------------------------------------------------------
    def components(self) -> dict[str, dict[str, object]]:
        system = self.root.find(q(SSD, "System"))
        assert system is not None  # the schema requires it
        elements = system.find(q(SSD, "Elements"))
        if elements is None or len(elements) == 0:
            raise self.fail("the system has no components", elements if elements is not None
                            else system, "add <ssd:Component> elements under <ssd:Elements>")
        self.mark(("fmus",), elements)
        fmus: dict[str, dict[str, object]] = {}
        for comp in elements:
            if comp.tag != q(SSD, "Component"):
                kind = etree_localname(comp)
                raise self.fail(f"<ssd:{kind}> elements are not supported (orchestrate runs "
                                "one flat system of FMU components)", comp,
                                "flatten the system into FMU components")
            name = comp.get("name", "")
            if name in fmus:
                raise self.fail(f"two components are named {name!r}", comp,
                                "give every component its own name")
            ctype = comp.get("type", FMU_TYPE)
            if ctype != FMU_TYPE:
                raise self.fail(f"component {name!r} has type {ctype!r}; orchestrate runs "
                                f"FMUs ({FMU_TYPE})", comp, "use an FMU component")
            if comp.get("implementation", "any") == "ModelExchange":
                raise self.fail(f"component {name!r} asks for ModelExchange", comp,
                                "orchestrate runs co-simulation FMUs: use implementation="
                                "\"CoSimulation\" or leave it out")
            path = self.file_in_package(comp, comp.get("source", ""), f"component {name!r}: "
                                        "the FMU")
            try:
                model = read_model(path)
            except FmuFileError as exc:
                raise self.fail(f"component {name!r}: {comp.get('source')} {exc.message}",
                                comp, exc.fix) from None
            self.models[name] = model
            self.mark(("fmus", name), comp)
            self.mark(("fmus", name, "path"), comp)
            entry: dict[str, object] = {"path": str(path)}
            self.read_connectors(name, comp, model)
            parameters, start = self.read_bindings(name, comp, model)
            if parameters:
                entry["parameters"] = parameters
            if start:
                entry["start"] = start
            self.read_hint(name, comp)
            fmus[name] = entry
        return fmus

    def read_connectors(self, name: str, comp: etree._Element, model: FmuModel) -> None:

        found: dict[str, etree._Element] = {}
        conns = comp.find(q(SSD, "Connectors"))
        for el in conns if conns is not None else ():
            cname = el.get("name", "")
            var = model.variables.get(cname)
            if var is None:
                names = [v.name for v in model.variables.values() if v.causality in KINDS]
                raise self.fail(f"component {name!r}: connector {cname!r} is no variable of "
                                f"{model.path.name}", el, _choices(cname, names, model,
                                                                   "inputs, outputs and "
                                                                   "parameters"))
            kind = el.get("kind")
            want = KINDS.get(var.causality)
            if want is not None and kind != want:
                raise self.fail(f"component {name!r}: connector {cname!r} has kind {kind!r} "
                                f"but {model.path.name} has it as {var.causality}", el,
                                f"write kind=\"{want}\"")
            typed = [c for c in el if c.tag.startswith(f"{{{SSC}}}")]
            if typed and etree_localname(typed[0]) != ssp_type(var):
                raise self.fail(f"component {name!r}: connector {cname!r} is declared "
                                f"{etree_localname(typed[0])} but {model.path.name} has it as "
                                f"{var.type}", typed[0], f"write <ssc:{ssp_type(var)}/>")
            found[cname] = el
        self.connectors[name] = found

    def read_bindings(self, name: str, comp: etree._Element, model: FmuModel
                      ) -> tuple[dict[str, object], dict[str, object]]:

        bound: dict[str, tuple[object, etree._Element]] = {}
        bindings = comp.find(q(SSD, "ParameterBindings"))
        for binding in bindings if bindings is not None else ():
            if binding.find(q(SSD, "ParameterMapping")) is not None:
                raise self.fail("parameter mappings are not supported", binding,
                                "name the FMU variables in the parameter set itself")
            btype = binding.get("type", "application/x-ssp-parameter-set")
            if btype != "application/x-ssp-parameter-set":
                raise self.fail(f"parameter binding of type {btype!r} is not supported",
                                binding, "use an SSV parameter set")
            source = binding.get("source")
            if source is not None:
                if binding.get("sourceBase", "SSD") != "SSD":
                    raise self.fail("parameter sources inside a component are not supported",
                                    binding, "put the .ssv file into the package")
                path = self.file_in_package(binding, source, "parameter source")
                try:
                    doc = etree.parse(str(path), xml_parser()).getroot()
                except etree.XMLSyntaxError as exc:
                    raise UserError(f"XML syntax error: {exc.msg}",
                                    Location(self.package / source, exc.lineno),
                                    "fix the .ssv file") from None
                pset = doc if doc.tag == q(SSV, "ParameterSet") else None
            else:
                values = binding.find(q(SSD, "ParameterValues"))
                pset = values.find(q(SSV, "ParameterSet")) if values is not None else None
            if pset is None:
                raise self.fail("parameter binding without an ssv:ParameterSet", binding,
                                "give it <ssd:ParameterValues><ssv:ParameterSet ...> or a "
                                "source=\"resources/x.ssv\"")
            prefix = binding.get("prefix", "")
            params = pset.find(q(SSV, "Parameters"))
            for p in params if params is not None else ():
                pname = prefix + p.get("name", "")
                if pname not in model.variables:
                    settable = [v.name for v in model.variables.values()
                                if v.causality == "parameter" or v.settable_before_init]
                    raise self.fail(f"component {name!r}: parameter {pname!r} is no variable "
                                    f"of {model.path.name}", p,
                                    _choices(pname, settable, model, "settable variables"))
                bound[pname] = (self.parameter_value(p), p)
        parameters: dict[str, object] = {}
        start: dict[str, object] = {}
        for pname, (value, el) in bound.items():
            section = "parameters" if model.variables[pname].causality == "parameter" \
                else "start"
            (parameters if section == "parameters" else start)[pname] = value
            self.mark(("fmus", name, section), el.getparent())
            self.mark(("fmus", name, section, pname), el)
        return parameters, start

    def parameter_value(self, p: etree._Element) -> object:
        typed = [c for c in p if isinstance(c.tag, str)]
        kind = etree_localname(typed[0]) if typed else ""
        text = typed[0].get("value", "") if typed else ""
        try:
            if kind == "Real":
                return parse_double(text)
            if kind == "Integer":
                return int(text.strip())
            if kind == "Boolean":
                if text.strip() not in ("true", "false", "1", "0"):
                    raise ValueError(text)
                return text.strip() in ("true", "1")
            if kind == "String":
                return text
        except ValueError:
            raise self.fail(f"parameter {p.get('name')!r}: {text!r} is not "
                            f"{'an' if kind == 'Integer' else 'a'} {kind}", typed[0],
                            "write a value of the parameter's type") from None
        raise self.fail(f"parameter {p.get('name')!r}: {kind or 'no'} values are not supported",
                        p, "give a Real, Integer, Boolean or String value")

    def read_hint(self, name: str, comp: etree._Element) -> None:
        """libcosim's step size hint (osp:StepSizeHint), for packages of other tools."""
        annotations = comp.find(q(SSD, "Annotations"))
        for ann in annotations if annotations is not None else ():
            hint = ann.find(q(OSP, "StepSizeHint")) if ann.get("type") == OSP_TYPE else None
            if hint is not None:
                self.hints[name] = (self.double(hint, "value"), hint)

    def connections(self, fmus: Mapping[str, object]) -> list[str]:
        system = self.root.find(q(SSD, "System"))
        assert system is not None
        conns = system.find(q(SSD, "Connections"))
        out: list[str] = []
        if conns is None:
            return out
        self.mark(("connections",), conns)
        for i, c in enumerate(conns):
            ends = []
            text = (f"{c.get('startElement')}.{c.get('startConnector')} -> "
                    f"{c.get('endElement')}.{c.get('endConnector')}")
            for side in ("start", "end"):
                element, connector = c.get(f"{side}Element"), c.get(f"{side}Connector", "")
                if element is None:
                    raise self.fail(f"connection {text}: connections to the system's own "
                                    "connectors are not supported", c,
                                    f"give {side}Element=\"...\" (a component)")
                if element not in fmus:
                    raise self.fail(f"connection {text}: no component named {element!r}", c,
                                    "components: " + ", ".join(fmus))
                if connector not in self.connectors[element]:
                    declared = ", ".join(self.connectors[element]) or "none"
                    raise self.fail(f"connection {text}: component {element!r} declares no "
                                    f"connector {connector!r}", c,
                                    "declare it under the component's <ssd:Connectors> "
                                    f"(declared: {declared})")
                ends.append(f"{element}.{connector}")
            for t in c:
                if isinstance(t.tag, str) and etree_localname(t) in TRANSFORMATIONS:
                    raise self.fail(f"connection {ends[0]} -> {ends[1]}: "
                                    f"{etree_localname(t)} is not supported", t,
                                    "orchestrate connects variables one to one; remove it")
            self.mark(("connections", i), c)
            out.append(f"{ends[0]} -> {ends[1]}")
        return out

    def experiment(self) -> tuple[dict[str, object], float | None]:
        exp = self.root.find(q(SSD, "DefaultExperiment"))
        if exp is None or exp.get("stopTime") is None:
            raise self.fail("no stop time", exp if exp is not None else self.root,
                            "add <ssd:DefaultExperiment startTime=\"0\" stopTime=\"10\"/>")
        self.mark(("experiment",), exp)
        self.mark(("experiment", "start"), exp)
        self.mark(("experiment", "stop"), exp)
        data: dict[str, object] = {"start": self.double(exp, "startTime", 0.0),
                                   "stop": self.double(exp, "stopTime")}
        base = None
        annotations = exp.find(q(SSD, "Annotations"))
        for ann in annotations if annotations is not None else ():
            algo = ann.find(f"{q(OSP, 'Algorithm')}/{q(OSP, 'FixedStepAlgorithm')}") \
                if ann.get("type") == OSP_TYPE else None
            if algo is not None:
                base = self.double(algo, "baseStepSize")
                self.mark(("experiment", "step"), algo)
        return data, base

    def orchestrate_annotation(self) -> etree._Element | None:
        annotations = self.root.find(q(SSD, "Annotations"))
        for ann in annotations if annotations is not None else ():
            if ann.get("type") == ORC_TYPE:
                scenario = ann.find(q(ORC, "Scenario"))
                if scenario is None:
                    raise self.fail(f"the {ORC_TYPE} annotation holds no <orc:Scenario>", ann,
                                    "export the scenario again with orchestrate export-ssp")
                return scenario
        return None


def _choices(word: str, names: list[str], model: FmuModel, what: str) -> str:
    """'did you mean 'x'? <what> of X.fmu: a, b, c' for an unknown variable name."""
    return variable_hint(word, model, names, f"{what} of {model.path.name}")


@dataclass
class Package:
    """An SSP package read into plain data: the scenario's data, the SSD line of every
    node, where messages point, and the folder the package was extracted to (it lives as
    long as this object)."""

    file: Path
    data: dict[str, Any]
    lines: dict[tuple[str | int, ...], tuple[int, int]]
    shown: Path
    folder: tempfile.TemporaryDirectory[str]


def read_package(path: str | Path) -> Package:
    """Extract and read an SSP package (written by export_ssp, or by another tool within
    what orchestrate runs)."""
    file = Path(path)
    where = Location(file)
    if not file.exists():
        raise UserError("SSP package not found", where,
                        "check the path (it is relative to the current directory)")
    if not file.is_file() or not zipfile.is_zipfile(file):
        raise UserError("is not an SSP package (not a ZIP archive)", where,
                        "give a .ssp file, e.g. one written by orchestrate export-ssp")
    names = [info.filename for info in archive.check(file, "package")]
    if SSD_NAME not in names:
        raise UserError(f"is not an SSP package (no {SSD_NAME} inside)", where,
                        "an SSP package is a ZIP archive with SystemStructure.ssd at "
                        "its top level; export one with orchestrate export-ssp")
    tmp = tempfile.TemporaryDirectory(prefix="orchestrate-ssp-")
    folder = Path(tmp.name)
    try:
        archive.extract(file, folder, "package")
    except BaseException:
        tmp.cleanup()
        raise
    try:
        root = etree.fromstring((folder / SSD_NAME).read_bytes(), xml_parser())
    except etree.XMLSyntaxError as exc:
        line, col = exc.position if exc.position else (exc.lineno, None)
        raise UserError(f"XML syntax error: {exc.msg}", Location(shown_ssd(file), line, col),
                        f"fix {SSD_NAME} (or export the package again)") from None
    reader = Reader(file, folder, root)
    if root.tag != q(SSD, "SystemStructureDescription"):
        raise reader.fail(f"the root element is <{root.tag}>, not "
                          "<ssd:SystemStructureDescription>", root,
                          f"use the SSP 1.0 namespace {SSD}")
    version = root.get("version")
    if version is None or version.split("-")[0] != "1.0":
        raise reader.fail(f"SSP version {version!r}; orchestrate reads SSP 1.0", root,
                          "write version=\"1.0\" (SSP 1.0)")
    errors = schema_errors(root)
    if errors:
        line, message = errors[0]
        raise UserError(f"not valid SSP 1.0: {message}", Location(reader.shown, line),
                        "correct it (see the SSP 1.0 schemas SystemStructureDescription.xsd "
                        "and SystemStructureParameterValues.xsd) or export the package again")

    fmus = reader.components()
    data: dict[str, Any] = {"fmus": fmus}
    system = root.find(q(SSD, "System"))
    assert system is not None
    if system.get("description") is not None:
        data["description"] = system.get("description")
        reader.mark(("description",), system)
    data["connections"] = reader.connections(fmus)
    experiment, base_step = reader.experiment()
    data["experiment"] = experiment
    data["stimuli"] = {}
    orc = reader.orchestrate_annotation()
    shadowed: dict[tuple[str, str], str] = {}
    if orc is not None:
        shadowed = read_annotation(reader, orc, data)
    else:                      # a package of another tool: what libcosim would run
        data["algorithm"] = "jacobi"
    if "step" not in experiment:
        if base_step is None:
            raise reader.fail("no communication step", root.find(q(SSD, "DefaultExperiment")),
                              "add the OSP annotation to ssd:DefaultExperiment: "
                              "<ssc:Annotation type=\"com.opensimulationplatform\"><osp:Algorithm>"
                              "<osp:FixedStepAlgorithm baseStepSize=\"0.01\"/></osp:Algorithm>"
                              "</ssc:Annotation>")
        experiment["step"] = base_step
    if orc is None:
        for name, (hint, el) in reader.hints.items():
            if hint is not None and hint > 0 and base_step:
                fmus[name]["step_multiple"] = max(1, round(hint / base_step))
                reader.mark(("fmus", name, "step_multiple"), el)
    restore_start_values(reader, orc, data, shadowed)
    return Package(file, data, reader.lines, reader.shown, tmp)
