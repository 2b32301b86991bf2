"""JUnit XML (orchestrate.validation.junit): one test case per signal per scenario, the error and
the allowance in the failure message, in the layout pytest's own --junitxml writes (which
GitLab, Jenkins and GitHub test reporters read): checked against a file pytest writes."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np

from orchestrate.validation.compare import SignalCheck
from orchestrate.validation.junit import Suite, check_case, error_case, junit_xml


def _check(column: str, error: float, margin: float, outliers: int | None) -> SignalCheck:
    t = np.linspace(0, 1, 5)
    return SignalCheck(reference_column=column.split(".")[-1], result_column=column,
                       max_abs_error=error, at_time=0.25, worst_margin=margin,
                       tolerance_abs=1e-6, tolerance_rel=1e-5, tube_outliers=outliers,
                       time=t, reference=t, result=t, tube=None)


def _ours() -> ET.Element:
    suites = [Suite("free_motion", [check_case("free_motion", _check("heli.theta", 3e-7, 0.3, 0)),
                                    check_case("free_motion", _check("heli.phi", 4e-3, 390.0, 7))],
                    time=1.5),
              Suite("broken", [error_case("broken", "Helicopter.fmu: fmi2DoStep failed")])]
    return ET.fromstring(junit_xml(suites))


def _pytest_reference(tmp_path) -> ET.Element:
    test = tmp_path / "test_ref.py"
    test.write_text("def test_ok():\n    pass\n\n\ndef test_bad():\n    assert 1 == 2\n\n\n"
                    "import pytest\n\n\n@pytest.fixture\ndef broken():\n    raise RuntimeError\n"
                    "\n\ndef test_error(broken):\n    pass\n", encoding="utf-8")
    out = tmp_path / "ref.xml"
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test),
                    f"--junitxml={out}", "-o", "junit_family=xunit2"], cwd=tmp_path,
                   capture_output=True, check=False)
    return ET.parse(out).getroot()


def _shape(root: ET.Element) -> dict[str, set[str]]:
    """Tag -> attribute names, over the whole tree."""
    shape: dict[str, set[str]] = {}
    for element in root.iter():
        shape.setdefault(element.tag, set()).update(element.attrib)
    return shape


def test_the_layout_is_the_one_pytest_writes(tmp_path):
    ours, reference = _shape(_ours()), _shape(_pytest_reference(tmp_path))
    for tag in ("testsuites", "testsuite", "testcase", "failure", "error"):
        assert tag in ours and tag in reference
        # every attribute pytest puts on the element, we put on it too
        assert reference[tag] <= ours[tag] | {"file", "line"}, tag


def test_one_case_per_signal_with_error_and_allowance_in_the_failure():
    root = _ours()
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("3", "1", "1")
    free, broken = root.findall("testsuite")
    assert (free.get("name"), free.get("tests"), free.get("failures")) == \
        ("free_motion", "2", "1")
    ok, bad = free.findall("testcase")
    assert (ok.get("classname"), ok.get("name")) == ("validation.free_motion", "heli.theta")
    assert ok.find("failure") is None and ok.find("error") is None
    message = bad.find("failure").get("message")
    assert "max |error| 0.004 at t = 0.25 s" in message
    assert "allowed 1e-06 + 1e-05*|ref| (390 of allowed)" in message
    assert "7 points outside the tube" in message
    assert broken.find("testcase/error").get("message") == "Helicopter.fmu: fmi2DoStep failed"
