"""JUnit XML for CI systems (GitLab, Jenkins, GitHub test reporters): one ``<testsuite>`` per
scenario, one ``<testcase>`` per compared signal (classname ``validation.<scenario>``, name
the signal), a ``<failure>`` whose message gives the error and the allowance, and an
``<error>`` test case when a scenario could not run. The layout is the one pytest's
``--junitxml`` writes (``<testsuites>`` root, counts on each suite), which those reporters
read."""

from __future__ import annotations

import math
import socket
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrate.results import atomic

if TYPE_CHECKING:
    from orchestrate.validation.compare import SignalCheck


@dataclass(frozen=True)
class Case:
    name: str
    classname: str
    time: float = 0.0
    failure: str | None = None          # message of a failed comparison
    error: str | None = None            # message when the case could not be evaluated
    details: str = ""                   # body of the failure/error, or system-out


@dataclass
class Suite:
    name: str
    cases: list[Case] = field(default_factory=list)
    time: float = 0.0
    file: str = ""


def _g(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.3g}"


def check_message(check: SignalCheck) -> str:
    """One line: the error, where it is largest, and the allowance."""
    tube = ("" if check.tube_outliers is None
            else f"; tube outliers {check.tube_outliers}")
    return (f"{check.result_column}: max |error| {_g(check.max_abs_error)} at t = "
            f"{check.at_time:.6g} s, allowed {_g(check.tolerance_abs)} + "
            f"{_g(check.tolerance_rel)}*|ref| ({_g(check.worst_margin)} of allowed){tube}")


def check_case(scenario: str, check: SignalCheck, time: float = 0.0) -> Case:
    message = check_message(check)
    if check.passed:
        return Case(check.result_column, f"validation.{scenario}", time, details=message)
    why = []
    if not check.passed_tolerance:
        why.append("outside the tolerance")
    if check.tube_outliers:
        why.append(f"{check.tube_outliers} points outside the tube")
    return Case(check.result_column, f"validation.{scenario}", time,
                failure=f"{message} \u2014 {' and '.join(why)}",
                details=f"reference column {check.reference_column!r}\n{message}")


def error_case(scenario: str, message: str, name: str = "run", time: float = 0.0) -> Case:
    return Case(name, f"validation.{scenario}", time, error=message, details=message)


def _suite(suite: Suite, timestamp: str, host: str) -> ET.Element:
    failures = sum(c.failure is not None for c in suite.cases)
    errors = sum(c.error is not None for c in suite.cases)
    attrs = {"name": suite.name, "errors": str(errors), "failures": str(failures),
             "skipped": "0", "tests": str(len(suite.cases)), "time": f"{suite.time:.3f}",
             "timestamp": timestamp, "hostname": host}
    if suite.file:
        attrs["file"] = suite.file
    element = ET.Element("testsuite", attrs)
    for case in suite.cases:
        item = ET.SubElement(element, "testcase", {"classname": case.classname,
                                                   "name": case.name,
                                                   "time": f"{case.time:.3f}"})
        if suite.file:
            item.set("file", suite.file)
        if case.error is not None:
            ET.SubElement(item, "error", {"message": case.error}).text = case.details
        elif case.failure is not None:
            ET.SubElement(item, "failure", {"message": case.failure}).text = case.details
        elif case.details:
            ET.SubElement(item, "system-out").text = case.details
    return element


def junit_xml(suites: Sequence[Suite], name: str = "orchestrate validate",
              timestamp: datetime | None = None) -> bytes:
    when = (timestamp or datetime.now(UTC)).isoformat(timespec="seconds")
    host = socket.gethostname()
    root = ET.Element("testsuites", {
        "name": name,
        "tests": str(sum(len(s.cases) for s in suites)),
        "failures": str(sum(c.failure is not None for s in suites for c in s.cases)),
        "errors": str(sum(c.error is not None for s in suites for c in s.cases)),
        "time": f"{sum(s.time for s in suites):.3f}"})
    for suite in suites:
        root.append(_suite(suite, when, host))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write_junit(path: Path, suites: Sequence[Suite], name: str = "orchestrate validate") -> Path:
    return atomic.write_bytes(path, junit_xml(suites, name))
