"""SSP 1.0 packages: orchestrate.ssp.export_ssp writes a scenario as one, load_ssp reads it
back, and `orchestrate run x.ssp` runs it (docs/ssp.md).

What is shown:

* the SystemStructure.ssd written for the open and the closed loop (and for a scenario using
  every feature) is valid against the SSP 1.0 schemas fmpy ships (SSD together with SSV, so
  the inline parameter sets are checked too), with the prefixes libcosim and Ecos look for;
* the package holds each FMU once (two instances of one FMU share resources/X.fmu) and
  table files, components with source="resources/...", connectors with kind, type and unit
  (ssd:Units with the FMU's BaseUnit exponents), connections, parameter sets binding the
  scenario's parameters and start values (and each stimulated input's first value), the
  start and stop time and the OSP step annotation; the same scenario gives the same bytes;
* export then load gives the same scenario (every key; only the FMU and table paths point
  into the extracted package), and running both gives bit-identical result files;
* `orchestrate export-ssp` and `orchestrate run x.ssp` on the command line;
* mistakes in a package are one message naming <package>/SystemStructure.ssd, the line and
  the fix (exit status 2).
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest
import yaml
from lxml import etree
from support import scenario_file

from orchestrate import UserError, load_scenario, run_scenario, scenario_from_dict
from orchestrate.__main__ import main
from orchestrate.results.ssp_export import export_ssp
from orchestrate.scenario.ssp import (
    NSMAP,
    ORC_TYPE,
    OSP_TYPE,
    PARAMETER_SET,
    SSD,
    SSD_NAME,
    SSV,
    load_ssp,
    schema_errors,
)

ROOT = Path(__file__).resolve().parents[3]
NS = dict(NSMAP)


# ---- scenarios ---------------------------------------------------------------------------------


def everything(fmus: dict[str, Path], tmp: Path) -> Path:
    """A scenario using every key: two helicopters of one FMU, Integer and Boolean values,
    step multiple, order, tolerance, every stimulus type (a table among them), a start value
    on a stimulated input, recording, interval, output dir, description."""
    table = tmp / "u2.csv"
    table.write_text("time,u2\n0.0,-2.854\n0.5,-2.9\n1.0,-3.1\n", encoding="utf-8")
    data = {
        "description": "every feature of a scenario, for the SSP round trip",
        "fmus": {
            "h1": {"path": str(fmus["Helicopter"]),
                   "parameters": {"corrected": True, "m1": 0.38},
                   "start": {"theta": -2.2293, "omega1": 200.0, "omega2": -205.3,
                             "u1": 1.25}},
            "h2": {"path": str(fmus["Helicopter"]), "start": {"theta": -2.0},
                   "step_multiple": 2},
            "sensor": {"path": str(fmus["SensorNoise"]),
                       "parameters": {"seed": 11, "sigma_phi": 0.001}},
        },
        "connections": ["h1.theta -> sensor.theta", "h1.phi -> sensor.phi"],
        "stimuli": {
            "h1.u1": {"type": "ramp", "time": 0.2, "duration": 0.5, "before": 2.0,
                      "after": 2.5},
            "h1.u2": {"type": "table", "file": "u2.csv", "interpolation": "hold"},
            "h2.u1": {"type": "sine", "amplitude": 0.5, "frequency": 2.0, "offset": 2.0,
                      "phase": 0.1},
            "h2.u2": {"type": "square", "period": 0.4, "first": -2.8, "second": -3.0,
                      "duty": 0.25},
        },
        "experiment": {"start": 0.0, "stop": 2.0, "step": 0.01, "tolerance": 1e-9},
        "algorithm": "jacobi",
        "order": ["sensor", "h2", "h1"],
        "output": {"interval": 0.02, "record": ["h1.*", "sensor.theta_meas", "h2.theta"],
                   "dir": "out", "plot": False},
    }
    path = tmp / "everything.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def comparable(scenario: Any) -> dict[str, Any]:
    """The scenario's data without the file paths (they point into the package)."""
    data = scenario.model_dump()
    for entry in data["fmus"].values():
        entry["path"] = Path(entry["path"]).name
    for spec in data["stimuli"].values():
        if spec.get("file") is not None:
            spec["file"] = Path(spec["file"]).name
    return data


def ssd_of(package: Path) -> etree._Element:
    with zipfile.ZipFile(package) as archive:
        return etree.fromstring(archive.read(SSD_NAME))


def rewrite(package: Path, out: Path, edit: Any) -> Path:
    """A copy of package with SystemStructure.ssd replaced by edit(text)."""
    with zipfile.ZipFile(package) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == SSD_NAME:
                data = edit(data.decode()).encode()
            dst.writestr(info, data)
    return out


def line_of(package: Path, needle: str) -> int:
    with zipfile.ZipFile(package) as archive:
        text = archive.read(SSD_NAME).decode()
    return text[:text.index(needle)].count("\n") + 1


@pytest.fixture(scope="module")
def packages(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
             ) -> dict[str, tuple[Path, Path]]:
    """name -> (scenario YAML, exported package) for the open loop, the closed loop and the
    scenario with every feature."""
    if "Controller" not in fmus:
        pytest.skip("the closed loop needs Controller.fmu")
    tmp = tmp_path_factory.mktemp("ssp")
    out: dict[str, tuple[Path, Path]] = {}
    for name in ("open_loop", "closed_loop"):
        yml = scenario_file(name, fmus, tmp, **{"output/plot": False})
        out[name] = (yml, export_ssp(load_scenario(yml), tmp / f"{name}.ssp"))
    yml = everything(fmus, tmp)
    out["everything"] = (yml, export_ssp(load_scenario(yml), tmp / "pkg" / "everything.ssp"))
    return out


# ---- the package -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["open_loop", "closed_loop", "everything"])
def test_the_ssd_is_valid_against_the_ssp_schemas(packages, name):
    root = ssd_of(packages[name][1])
    assert root.tag == f"{{{SSD}}}SystemStructureDescription"
    assert root.get("version") == "1.0"
    assert schema_errors(etree.tostring(root)) == []
    # and independently of orchestrate.ssp's combined schema: the SSD against
    # SystemStructureDescription.xsd, each inline parameter set against
    # SystemStructureParameterValues.xsd, straight from fmpy's folder
    folder = Path(fmpy.__file__).parent / "ssp" / "schema"
    etree.XMLSchema(file=str(folder / "SystemStructureDescription.xsd")).assertValid(root)
    ssv = etree.XMLSchema(file=str(folder / "SystemStructureParameterValues.xsd"))
    sets = root.findall(".//ssv:ParameterSet", NS)
    assert sets
    for pset in sets:
        ssv.assertValid(etree.fromstring(etree.tostring(pset)))
    # libcosim and Ecos match element names with their prefixes literally
    assert root.nsmap["ssd"] == SSD and root.nsmap["ssc"] == NSMAP["ssc"]
    assert root.nsmap["ssv"] == SSV and root.nsmap["osp"] == NSMAP["osp"]


def test_the_schema_check_sees_mistakes_in_the_inline_parameter_sets(packages):
    text = etree.tostring(ssd_of(packages["closed_loop"][1]))
    assert schema_errors(text.replace(b'kind="parameter"', b'kind="param"', 1))
    bad = schema_errors(text.replace(b'<ssv:Real value="0.0022"/>', b'<ssv:Real/>'))
    assert bad and "'value' is required" in bad[0][1]


def test_closed_loop_package_layout(packages):
    _, package = packages["closed_loop"]
    with zipfile.ZipFile(package) as archive:
        assert archive.namelist() == [SSD_NAME, "resources/Helicopter.fmu",
                                      "resources/SensorNoise.fmu", "resources/Controller.fmu"]
    root = ssd_of(package)
    comps = root.findall("ssd:System/ssd:Elements/ssd:Component", NS)
    assert [(c.get("name"), c.get("source")) for c in comps] == [
        ("heli", "resources/Helicopter.fmu"), ("sensor", "resources/SensorNoise.fmu"),
        ("ctrl", "resources/Controller.fmu")]
    heli = comps[0]
    kinds = {c.get("name"): (c.get("kind"), c[0].tag.rpartition("}")[2], c[0].get("unit"))
             for c in heli.findall("ssd:Connectors/ssd:Connector", NS)}
    assert kinds["u1"] == ("input", "Real", "V")
    assert kinds["theta"] == ("output", "Real", "rad")
    assert kinds["omega1"] == ("output", "Real", "rad/s")
    sensor_kinds = {c.get("name"): (c.get("kind"), c[0].tag.rpartition("}")[2])
                    for c in comps[1].findall("ssd:Connectors/ssd:Connector", NS)}
    assert sensor_kinds["seed"] == ("parameter", "Integer")
    assert sensor_kinds["theta_meas"] == ("output", "Real")
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector"))
             for c in root.findall("ssd:System/ssd:Connections/ssd:Connection", NS)]
    assert ("ctrl", "u1", "heli", "u1") in conns and len(conns) == 6
    units = {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib)
             for u in root.findall("ssd:Units/ssc:Unit", NS)}
    assert units["V"] == {"kg": "1", "m": "2", "s": "-3", "A": "-1"}
    assert units["rad/s"] == {"s": "-1", "rad": "1"}
    exp = root.find("ssd:DefaultExperiment", NS)
    assert (exp.get("startTime"), exp.get("stopTime")) == ("0.0", "60.0")
    osp = exp.find("ssd:Annotations/ssc:Annotation", NS)
    assert osp.get("type") == OSP_TYPE
    assert osp.find("osp:Algorithm/osp:FixedStepAlgorithm", NS).get("baseStepSize") == "0.01"
    orc = root.find("ssd:Annotations/ssc:Annotation", NS)
    assert orc.get("type") == ORC_TYPE


def test_parameters_start_values_and_first_stimulus_values_are_bound(packages):
    root = ssd_of(packages["closed_loop"][1])

    def bound(name: str) -> dict[str, str]:
        comp = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{name}']", NS)
        sets = comp.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                            "ssv:ParameterSet", NS)
        assert [s.get("name") for s in sets] == [PARAMETER_SET]
        return {p.get("name"): p[0].get("value")
                for p in sets[0].findall("ssv:Parameters/ssv:Parameter", NS)}

    assert bound("heli") == {"phi": "0.0", "dphi": "0.0", "theta": "0.0", "dtheta": "0.0",
                             "omega1": "279.26", "omega2": "-286.57"}
    assert bound("sensor") == {"sigma_phi": "0.0022", "sigma_theta": "0.0008", "Ts": "0.01",
                               "seed": "1"}
    # the references' values over the first step, for importers that know no stimuli
    assert bound("ctrl") == {"Ts": "0.01", "theta_ref": "0.0", "phi_ref": "0.0"}


def test_one_fmu_for_two_instances_and_table_files_in_resources(packages):
    _, package = packages["everything"]
    with zipfile.ZipFile(package) as archive:
        assert archive.namelist() == [SSD_NAME, "resources/Helicopter.fmu",
                                      "resources/SensorNoise.fmu", "resources/u2.csv"]
    root = ssd_of(package)
    sources = [c.get("source") for c in root.iterfind(".//ssd:Component", NS)]
    assert sources == ["resources/Helicopter.fmu"] * 2 + ["resources/SensorNoise.fmu"]
    h2 = root.find(".//ssd:Component[@name='h2']", NS)
    hint = h2.find("ssd:Annotations/ssc:Annotation/osp:StepSizeHint", NS)
    assert hint.get("value") == "0.02"        # libcosim: step multiple 2 of 0.01 s
    h1 = root.find(".//ssd:Component[@name='h1']", NS)
    values = {p.get("name"): (p[0].tag.rpartition("}")[2], p[0].get("value"))
              for p in h1.iterfind(".//ssv:Parameter", NS)}
    assert values["corrected"] == ("Boolean", "true")
    assert values["u1"] == ("Real", "2.0")     # the ramp's first value, not the start 1.25
    assert values["u2"] == ("Real", "-2.854")  # the table's first row


def test_the_same_scenario_gives_the_same_bytes(packages, tmp_path):
    yml, package = packages["everything"]
    again = export_ssp(load_scenario(yml), tmp_path / "again.ssp")
    assert again.read_bytes() == package.read_bytes()


def test_export_refuses_a_name_without_ssp(packages, tmp_path):
    with pytest.raises(UserError, match=r"is a .ssp file") as err:
        export_ssp(load_scenario(packages["open_loop"][0]), tmp_path / "x.zip")
    assert "x.ssp" in str(err.value.fix)


def test_export_checks_the_scenario_against_its_fmus(fmus, tmp_path):
    path = scenario_file("open_loop", fmus, tmp_path, **{"fmus/heli/start/thta": 1.0})
    with pytest.raises(UserError, match="has no variable 'thta'"):
        export_ssp(load_scenario(path), tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


# ---- round trip --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["open_loop", "closed_loop", "everything"])
def test_export_then_load_gives_the_same_scenario(packages, name):
    yml, package = packages[name]
    original, loaded = load_scenario(yml), load_ssp(package)
    assert comparable(loaded) == comparable(original)
    assert list(loaded.fmus) == list(original.fmus)          # the listing order
    for inst in original.fmus:
        for section in ("parameters", "start"):
            assert list(getattr(loaded.fmus[inst], section)) == list(
                getattr(original.fmus[inst], section))
        assert Path(loaded.fmus[inst].path).read_bytes() == Path(
            original.base_dir / original.fmus[inst].path).read_bytes()
    assert loaded.name == package.stem and loaded.file == package


@pytest.mark.parametrize("name", ["open_loop", "closed_loop", "everything"])
def test_running_the_package_is_bit_identical_to_running_the_yaml(packages, name, tmp_path):
    yml, package = packages[name]
    a = run_scenario(yml, tmp_path / "yaml", plot=False)
    b = run_scenario(package, tmp_path / "ssp", plot=False)
    assert a.ok and b.ok
    assert a.data.dtype == b.data.dtype
    for column in a.data.dtype.names:
        assert np.array_equal(a.data[column], b.data[column]), column
    assert b.csv.read_bytes() == a.csv.read_bytes()


def test_output_dir_of_the_package_is_relative_to_the_package(packages, tmp_path):
    _, package = packages["everything"]
    copied = tmp_path / "elsewhere" / "e.ssp"
    copied.parent.mkdir()
    shutil.copy(package, copied)
    result = run_scenario(copied)
    assert result.ok
    assert result.csv == (copied.parent / "out" / "e.csv").resolve()


def test_the_extracted_package_lives_as_long_as_the_scenario(packages):
    scenario = load_ssp(packages["closed_loop"][1])
    fmu = Path(scenario.fmus["heli"].path)
    assert fmu.is_file()
    del scenario
    import gc

    gc.collect()
    assert not fmu.exists()


def test_a_package_can_be_exported_again(packages, tmp_path):
    _, package = packages["everything"]
    again = export_ssp(load_ssp(package), tmp_path / "everything.ssp")
    assert comparable(load_ssp(again)) == comparable(load_ssp(package))


def test_a_package_of_another_tool_runs_with_libcosims_meaning(packages, tmp_path):
    """Without orchestrate's annotation: the step from the OSP annotation, step multiples
    from osp:StepSizeHint, Jacobi, every binding a parameter or start value."""
    _, package = packages["everything"]

    def strip(text: str) -> str:
        root = etree.fromstring(text.encode())
        annotations = root.find("ssd:Annotations", NS)
        root.remove(annotations)
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8").decode()

    foreign = load_ssp(rewrite(package, tmp_path / "foreign.ssp", strip))
    assert foreign.algorithm == "jacobi"
    assert foreign.experiment.step == 0.01 and foreign.experiment.tolerance is None
    assert foreign.fmus["h2"].step_multiple == 2
    assert foreign.stimuli == {}
    assert foreign.fmus["h1"].start["u1"] == 2.0 and foreign.fmus["h1"].start["u2"] == -2.854
    assert run_scenario(foreign, tmp_path / "run", plot=False).ok


# ---- command line ------------------------------------------------------------------------------


def test_cli_export_writes_stem_ssp_in_the_current_directory(packages, tmp_path, monkeypatch,
                                                            capsys):
    yml, package = packages["closed_loop"]
    monkeypatch.chdir(tmp_path)
    assert main(["export-ssp", str(yml)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("wrote closed_loop.ssp: 3 components, 6 connections, 13 bound "
                          "values; resources/Helicopter.fmu, resources/SensorNoise.fmu, "
                          "resources/Controller.fmu")
    assert (tmp_path / "closed_loop.ssp").read_bytes() == package.read_bytes()


def test_cli_export_to_a_given_file_and_run_it(packages, tmp_path, monkeypatch, capsys):
    yml, _ = packages["open_loop"]
    monkeypatch.chdir(tmp_path)
    assert main(["export-ssp", str(yml), "-o", "pkg/ol.ssp"]) == 0
    assert "wrote pkg/ol.ssp: 1 components" in capsys.readouterr().out
    assert main(["run", "pkg/ol.ssp", "--no-plot", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("ol: completed 2000 steps of 0.01 s (gauss-seidel: heli)")
    assert "results/ol/ol.csv (2001 rows" in out
    assert (tmp_path / "results" / "ol" / "ol.csv").is_file()


def test_cli_mistakes_exit_with_status_2(packages, tmp_path, monkeypatch, capsys):
    yml, _ = packages["open_loop"]
    monkeypatch.chdir(tmp_path)
    assert main(["export-ssp", str(yml), "-o", "ol.fmu"]) == 2
    assert "an SSP package is a .ssp file" in capsys.readouterr().err
    (tmp_path / "fake.ssp").write_text("not a zip")
    assert main(["run", "fake.ssp"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: fake.ssp: is not an SSP package (not a ZIP archive)")
    assert "fix:" in err


# ---- mistakes in a package ---------------------------------------------------------------------


def test_missing_package(tmp_path):
    with pytest.raises(UserError, match="SSP package not found"):
        load_ssp(tmp_path / "none.ssp")


def test_not_a_zip(tmp_path):
    path = tmp_path / "x.ssp"
    path.write_text("hello")
    with pytest.raises(UserError, match=r"not an SSP package \(not a ZIP archive\)") as err:
        load_ssp(path)
    assert err.value.file == path and "orchestrate export-ssp" in err.value.fix


def test_no_system_structure_inside(tmp_path):
    path = tmp_path / "x.ssp"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("resources/Helicopter.fmu", b"")
    with pytest.raises(UserError, match=f"no {SSD_NAME} inside"):
        load_ssp(path)


def test_an_entry_outside_the_package_is_refused(packages, tmp_path):
    path = tmp_path / "x.ssp"
    shutil.copy(packages["open_loop"][1], path)
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("../evil.txt", b"x")
    with pytest.raises(UserError, match="outside itself"):
        load_ssp(path)


def test_xml_syntax_error_names_the_line(packages, tmp_path):
    _, package = packages["open_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('<ssd:Connector name="u2" kind="input">',
                                      '<ssd:Connector name="u2" kind="input"', 1))
    with pytest.raises(UserError, match="XML syntax error") as err:
        load_ssp(bad)
    assert err.value.file == bad / SSD_NAME
    assert err.value.line == line_of(package, '<ssd:Connector name="u2"') + 1


def test_schema_violation_names_the_line(packages, tmp_path):
    _, package = packages["open_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('name="u2" kind="input"', 'name="u2" kind="in"', 1))
    with pytest.raises(UserError, match=r"not valid SSP 1.0: .*kind") as err:
        load_ssp(bad)
    line = line_of(package, 'name="u2" kind')
    assert str(err.value).startswith(f"{bad / SSD_NAME}:{line}: ")
    assert "SystemStructureDescription.xsd" in err.value.fix


def test_component_whose_fmu_is_missing(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('source="resources/Controller.fmu"',
                                      'source="resources/Controler.fmu"'))
    with pytest.raises(UserError, match=r"component 'ctrl': the FMU 'resources/Controler.fmu' "
                                        r"is not in the package") as err:
        load_ssp(bad)
    assert err.value.line == line_of(package, '<ssd:Component name="ctrl"')
    assert "resources/Controller.fmu" in err.value.fix


def test_unknown_variable_in_a_connector(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('<ssd:Connector name="theta_meas" kind="output">',
                                      '<ssd:Connector name="theta_mes" kind="output">'))
    with pytest.raises(UserError, match=r"connector 'theta_mes' is no variable of "
                                        r"SensorNoise.fmu") as err:
        load_ssp(bad)
    assert err.value.fix.startswith("did you mean 'theta_meas'")
    assert err.value.line == line_of(package, '<ssd:Connector name="theta_meas" kind="out')


def test_unknown_variable_in_a_parameter_set(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('<ssv:Parameter name="sigma_theta">',
                                      '<ssv:Parameter name="sigma_teta">'))
    with pytest.raises(UserError, match="parameter 'sigma_teta' is no variable") as err:
        load_ssp(bad)
    assert err.value.fix.startswith("did you mean 'sigma_theta'")
    assert "settable variables of SensorNoise.fmu: phi, theta, sigma_phi" in err.value.fix
    assert err.value.line == line_of(package, '<ssv:Parameter name="sigma_theta">')


def test_connection_to_an_undeclared_connector(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('endElement="heli" endConnector="u2"',
                                      'endElement="heli" endConnector="u3"'))
    with pytest.raises(UserError, match="component 'heli' declares no connector 'u3'") as err:
        load_ssp(bad)
    assert err.value.line == line_of(package, 'startConnector="u2"')


def test_wrong_connector_kind(packages, tmp_path):
    _, package = packages["open_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('name="theta" kind="output"', 'name="theta" '
                                      'kind="input"'))
    with pytest.raises(UserError, match="connector 'theta' has kind 'input' but") as err:
        load_ssp(bad)
    assert err.value.fix == 'write kind="output"'


def test_a_value_of_the_wrong_type_is_reported_at_its_parameter(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('<ssv:Integer value="1"/>', '<ssv:Real value="1.5"/>'))
    scenario = load_ssp(bad)
    with pytest.raises(UserError, match=r"sensor.seed is an Integer variable") as err:
        run_scenario(scenario, tmp_path / "r", plot=False)
    assert err.value.file == bad / SSD_NAME
    assert err.value.line == line_of(package, '<ssv:Parameter name="seed">')


def test_unknown_stimulus_target_is_reported_at_its_annotation_line(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('variable="ctrl.phi_ref"', 'variable="ctrl.phi_rf"'))
    with pytest.raises(UserError, match="has no variable 'phi_rf'") as err:
        run_scenario(bad, tmp_path / "r", plot=False)
    assert err.value.line == line_of(package, 'variable="ctrl.phi_ref"')
    assert "did you mean 'phi_ref'?" in err.value.fix


def test_unknown_stimulus_key_is_a_schema_error_at_its_line(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('type="step" time="5.0"', 'type="step" tme="5.0"'))
    with pytest.raises(UserError, match="unknown key 'tme'") as err:
        load_ssp(bad)
    assert err.value.line == line_of(package, 'type="step"')


def test_unsupported_linear_transformation(packages, tmp_path):
    _, package = packages["closed_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp", lambda t: t.replace(
        'endElement="heli" endConnector="u1"/>',
        'endElement="heli" endConnector="u1"><ssc:LinearTransformation factor="2"/>'
        '</ssd:Connection>'))
    with pytest.raises(UserError, match="LinearTransformation is not supported"):
        load_ssp(bad)


def test_no_step_anywhere(packages, tmp_path):
    _, package = packages["open_loop"]

    def strip(text: str) -> str:
        root = etree.fromstring(text.encode())
        root.remove(root.find("ssd:Annotations", NS))
        exp = root.find("ssd:DefaultExperiment", NS)
        exp.remove(exp.find("ssd:Annotations", NS))
        return etree.tostring(root).decode()

    with pytest.raises(UserError, match="no communication step") as err:
        load_ssp(rewrite(package, tmp_path / "bad.ssp", strip))
    assert "baseStepSize" in err.value.fix


def test_errors_name_the_file_inside_the_package(packages, tmp_path):
    _, package = packages["open_loop"]
    bad = rewrite(package, tmp_path / "bad.ssp",
                  lambda t: t.replace('stopTime="20.0"', 'stopTime="20.005"'))
    with pytest.raises(UserError, match="is not a whole number of steps") as err:
        run_scenario(bad, tmp_path / "r", plot=False)
    assert str(err.value).startswith(f"{bad / SSD_NAME}:{line_of(package, 'stopTime')}: ")


def test_scenario_from_dict_is_unaffected(fmus, tmp_path):
    """The .ssp dispatch lives in load_scenario only."""
    data = yaml.safe_load((ROOT / "scenarios" / "open_loop.yaml").read_text())
    data["fmus"]["heli"]["path"] = str(fmus["Helicopter"])
    assert scenario_from_dict(data).name == "scenario"
