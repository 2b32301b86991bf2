"""build_fmu.py: reproducible FMUs, clear failures, interface tables and their docs."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from helirig.fmubuild.docs import interface_markdown
from helirig.fmubuild.interface import InterfaceError, load_interface
from helirig.fmubuild.model_description import model_description_xml
from helirig.fmubuild.pipeline import (
    INTERFACE_DIR,
    SOURCE_DIR,
    available_models,
    load_dependencies,
)

ROOT = Path(__file__).resolve().parents[2]


def _build(out: Path, *args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(out), *args],
                          capture_output=True, text=True, env=env, cwd=ROOT)


def test_build_prints_what_it_built_and_is_byte_reproducible(tmp_path: Path) -> None:
    first, second = _build(tmp_path / "a", "SensorNoise"), _build(tmp_path / "b", "SensorNoise")
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert f"built {tmp_path / 'a' / 'SensorNoise.fmu'}" in first.stdout
    assert f"built {tmp_path / 'a' / 'fmi3' / 'SensorNoise.fmu'}" in first.stdout   # both
    assert "warning" not in (first.stdout + first.stderr).lower()
    for fmu in ("SensorNoise.fmu", "fmi3/SensorNoise.fmu"):
        digest = [hashlib.sha256((tmp_path / d / fmu).read_bytes()).hexdigest()
                  for d in ("a", "b")]
        assert digest[0] == digest[1], fmu


def test_fmi_option_builds_one_version(tmp_path: Path) -> None:
    only2, only3 = _build(tmp_path / "2", "--fmi", "2", "SensorNoise"), \
        _build(tmp_path / "3", "--fmi", "3", "SensorNoise")
    assert only2.returncode == 0 and only3.returncode == 0, only2.stderr + only3.stderr
    assert (tmp_path / "2" / "SensorNoise.fmu").is_file()
    assert not (tmp_path / "2" / "fmi3").exists()
    assert (tmp_path / "3" / "fmi3" / "SensorNoise.fmu").is_file()
    assert not (tmp_path / "3" / "SensorNoise.fmu").exists()
    with zipfile.ZipFile(tmp_path / "3" / "fmi3" / "SensorNoise.fmu") as zf:
        names = zf.namelist()
    assert "binaries/x86_64-linux/SensorNoise.so" in names
    assert "sources/buildDescription.xml" in names


def test_fmu_layout(fmus: dict[str, Path]) -> None:
    for name, path in fmus.items():
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
        assert "modelDescription.xml" in names
        assert f"binaries/linux64/{name}.so" in names
        assert "sources/fmu_variables.c" in names and "sources/fmi2Functions.h" not in names


def test_only_fmi2_functions_are_exported(fmus: dict[str, Path], tmp_path: Path) -> None:
    for name, path in fmus.items():
        with zipfile.ZipFile(path) as zf:
            zf.extract(f"binaries/linux64/{name}.so", tmp_path)
        out = subprocess.run(["nm", "-D", "--defined-only",
                              str(tmp_path / "binaries" / "linux64" / f"{name}.so")],
                             capture_output=True, text=True, check=True).stdout
        symbols = [line.split()[-1] for line in out.splitlines() if " T " in line]
        assert symbols and all(s.startswith("fmi2") for s in symbols), symbols


def test_missing_compiler_is_a_clear_error(tmp_path: Path) -> None:
    env = {**os.environ, "CC": "no-such-compiler-xyz"}
    result = _build(tmp_path, "SensorNoise", env=env)
    assert result.returncode == 2
    assert "no-such-compiler-xyz" in result.stderr and "Traceback" not in result.stderr


def test_unknown_fmu_name(tmp_path: Path) -> None:
    result = _build(tmp_path, "Nope")
    assert result.returncode == 2 and "unknown FMU(s) Nope" in result.stderr


@pytest.mark.parametrize(("old", "new", "message"), [
    ('variability = "continuous"', 'variability = "continuous"\nvariability = "fixed"',
     "line 34"),
    ('name = "theta"', 'name = "phi"', "variable 2 (phi): duplicate variable name 'phi'"),
    ('unit = "rad"', 'unit = "furlong"', "variable 1 (phi): unknown unit 'furlong'"),
    ('check = "positive"', 'check = "odd"', "`check` must be one of"),
    ('[model]', '[modell]\n[model]', "unknown table(s) ['modell']"),
])
def test_interface_table_mistakes_name_the_place(tmp_path: Path, old: str, new: str,
                                                 message: str) -> None:
    text = (INTERFACE_DIR / "SensorNoise.toml").read_text(encoding="utf-8")
    assert old in text
    bad = tmp_path / "SensorNoise.toml"
    bad.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(InterfaceError) as info:
        load_interface(bad)
    assert str(bad) in str(info.value) and message in str(info.value)


@pytest.mark.parametrize(("old", "new", "message"), [
    ('items = ["pid", "lqg"]', 'items = ["pid", "lqg", "mpc"]', "`max` 2"),
    ('items = ["pid", "lqg"]', 'items = [\n  "pid", "lqg"]', "on one line of its own"),
    ('items = ["pid", "lqg"]', 'items = ["pid", "l q g"]', "must be a list of identifiers"),
    ('name = "Ts"', 'name = "time"', "independent variable"),
])
def test_fmi3_table_keys_are_checked(tmp_path: Path, old: str, new: str, message: str) -> None:
    """The FMI 3.0 enumeration items (one line, identifiers, min 0 and max n - 1) and the
    name `time` (FMI 3.0's independent variable)."""
    text = (INTERFACE_DIR / "Controller.toml").read_text(encoding="utf-8")
    assert old in text
    bad = tmp_path / "Controller.toml"
    bad.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(InterfaceError) as info:
        load_interface(bad)
    assert message in str(info.value)


_INDICATORS = 'event_indicators = ["stop_lower_indicator", "stop_upper_indicator"]'


@pytest.mark.parametrize(("old", "new", "message"), [
    ('states = ["phi",', 'states = ["nope", "phi",',
     "[model_exchange]: state 'nope' must be a continuous Real output or local variable"),
    ('states = ["phi",', 'states = ["u1", "phi",', "state 'u1' must be"),
    ('dependencies = "dependencies.json"', '', "needs `dependencies`"),
    ('[model_exchange]', '[model_exchange]\nevents = 1', "unknown key(s) ['events']"),
    (_INDICATORS, 'event_indicators = 2', "`event_indicators` must be a list of variable"),
    (_INDICATORS, 'event_indicators = true', "`event_indicators` must be a list of variable"),
    (_INDICATORS, 'event_indicators = ["nope"]',
     "[model_exchange]: event indicator 'nope' must be a calculated continuous Real output or "
     "local variable"),
    (_INDICATORS, 'event_indicators = ["on_stop"]', "event indicator 'on_stop' must be"),
    (_INDICATORS, 'event_indicators = ["u1"]', "event indicator 'u1' must be"),
    (_INDICATORS, 'event_indicators = ["theta_min"]', "indicator 'theta_min' must be"),
    (_INDICATORS, 'event_indicators = ["theta"]', "event indicator 'theta' must be"),
    (_INDICATORS, 'event_indicators = ["der(theta)"]', "indicator 'der(theta)' must be"),
    (_INDICATORS, 'event_indicators = ["stop_lower_indicator", "stop_lower_indicator"]',
     "`event_indicators` lists a variable twice"),
    ('provides_directional_derivative = true', 'provides_directional_derivative = "yes"',
     "must be true or false"),
])
def test_model_exchange_table_mistakes_name_the_place(tmp_path: Path, old: str, new: str,
                                                      message: str) -> None:
    text = (INTERFACE_DIR / "Helicopter.toml").read_text(encoding="utf-8")
    assert old in text
    bad = tmp_path / "Helicopter.toml"
    bad.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(InterfaceError) as info:
        load_interface(bad)
    assert str(bad) in str(info.value) and message in str(info.value)


def test_stale_or_missing_dependency_lists_are_clear_errors(tmp_path: Path) -> None:
    iface = load_interface(INTERFACE_DIR / "Helicopter.toml")
    good, where = load_dependencies(iface)
    assert good is not None and where.endswith("dependencies.json")
    stale = {"continuous": {**good["continuous"], "F1": ["omega1", "C1"]},
             "initial": good["initial"]}
    with pytest.raises(InterfaceError, match=r"F1 depends on \['C1'\].*regenerate"):
        model_description_xml(iface, [], stale, where)
    short = {"continuous": {k: v for k, v in good["continuous"].items() if k != "der(phi)"},
             "initial": good["initial"]}
    with pytest.raises(InterfaceError, match=r"no dependencies for \['der\(phi\)'\]"):
        model_description_xml(iface, [], short, where)
    sources = tmp_path / "fmu_src"
    shutil.copytree(SOURCE_DIR, sources)
    (sources / "helicopter" / "dependencies.json").unlink()
    with pytest.raises(InterfaceError, match=r"is missing; run python build_fmu\.py"):
        load_dependencies(iface, sources)


def test_interfaces_doc_is_up_to_date() -> None:
    interfaces = [load_interface(INTERFACE_DIR / f"{n}.toml") for n in available_models()]
    on_disk = (ROOT / "docs" / "interfaces.md").read_text(encoding="utf-8")
    assert on_disk == interface_markdown(interfaces), "run: python build_fmu.py --docs"


def test_check_generated_flag() -> None:
    result = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--check-generated"],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout


def test_event_indicators_reach_the_xml_and_the_c_header() -> None:
    """[model_exchange] event_indicators names the indicators' variables: FMI 2.0 counts them
    (numberOfEventIndicators, an attribute of fmiModelDescription), FMI 3.0 has an
    <EventIndicator> per variable in <ModelStructure>, in the table's order; the generated C
    has their count and value references; a table without the key declares none."""
    import xml.etree.ElementTree as ET

    from helirig.fmubuild.c_variables import c_header, c_source
    from helirig.fmubuild.model_description3 import model_description3_xml

    heli = load_interface(INTERFACE_DIR / "Helicopter.toml")
    controller = load_interface(INTERFACE_DIR / "Controller.toml")
    names = ("stop_lower_indicator", "stop_upper_indicator")
    assert (heli.event_indicators, controller.event_indicators) == (names, ())
    assert (heli.number_of_event_indicators, controller.number_of_event_indicators) == (2, 0)
    # appended to the table: the value references before them stay (stop_impacts was 46)
    vrs = [heli.variable(n).value_reference for n in names]
    assert heli.variable("stop_impacts").value_reference == 46 and vrs == [47, 48]
    assert "#define MODEL_NUMBER_OF_EVENT_INDICATORS 2\n" in c_header(heli)
    assert "#define MODEL_NUMBER_OF_EVENT_INDICATORS 0\n" in c_header(controller)
    for version in (2, 3):
        assert ("fmu_event_indicator_vr[MODEL_NUMBER_OF_EVENT_INDICATORS + 1] = {47, 48, 0};"
                in c_source(heli, version))
        assert ("fmu_event_indicator_vr[MODEL_NUMBER_OF_EVENT_INDICATORS + 1] = {0};"
                in c_source(controller, version))
    deps, where = load_dependencies(heli)
    root2 = ET.fromstring(model_description_xml(heli, [], deps, where))
    assert root2.get("numberOfEventIndicators") == "2"
    assert 'numberOfEventIndicators="0"' in model_description_xml(controller, []).decode()
    root3 = ET.fromstring(model_description3_xml(heli, deps, where))
    assert root3.get("numberOfEventIndicators") is None
    structure = root3.find("ModelStructure")
    assert structure is not None
    assert [e.attrib for e in structure.findall("EventIndicator")] == [
        {"valueReference": str(vr)} for vr in vrs]
    assert [e.tag for e in structure][-2:] == ["EventIndicator", "EventIndicator"]
    by_vr = {v.get("valueReference"): v for v in root3.find("ModelVariables") or []}
    for vr, name in zip(vrs, names, strict=True):
        assert by_vr[str(vr)].tag == "Float64" and by_vr[str(vr)].get("name") == name
        assert by_vr[str(vr)].get("variability") == "continuous"
    structure3 = ET.fromstring(model_description3_xml(controller)).find("ModelStructure")
    assert structure3 is not None and structure3.findall("EventIndicator") == []
