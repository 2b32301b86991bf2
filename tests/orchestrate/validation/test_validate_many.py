"""Several validation scenarios in one call (orchestrate.validation.suite): one summary
table, the exit status over all of them, and JUnit XML with one test case per signal per
scenario."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

from orchestrate.validation.junit import junit_xml
from orchestrate.validation.suite import (
    exit_status,
    junit_suites,
    scenario_files,
    summary_table,
    validate_all,
)
from tests.data.orchestrate import helpers
from tests.orchestrate.validation.test_validation import _rewired


def _write(folder: Path, name: str, doc: dict) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def _suite(fmus, tmp_path) -> list[Path]:
    folder = tmp_path / "scenarios"
    folder.mkdir()
    good = _rewired("helicopter_free_motion", fmus, tmp_path / "unused")
    tight = _rewired("helicopter_voltage_steps", fmus, tmp_path / "unused")
    tight["validation"]["tolerance"] = {"abs": 1e-15, "rel": 0.0}
    tight["validation"]["tolerances"] = {}
    broken = {k: v for k, v in good.items() if k != "validation"}
    for doc in (good, tight, broken):
        doc["output"].pop("dir", None)
    return [_write(folder, "a_free", good), _write(folder, "b_tight", tight),
            _write(folder, "c_broken", broken)]


def test_a_folder_runs_every_scenario_and_reports_each_signal(fmus, tmp_path):
    files = _suite(fmus, tmp_path)
    assert scenario_files([files[0].parent]) == files
    entries = validate_all(files, tmp_path / "out", plot=False)
    assert [e.name for e in entries] == ["a_free", "b_tight", "c_broken"]
    assert entries[0].passed and not entries[1].passed
    assert "has no 'validation' section" in str(entries[2].error)
    assert exit_status(entries) == 2                  # a mistake in one of them
    assert exit_status(entries[:2]) == 1 and exit_status(entries[:1]) == 0
    for e in entries[:2]:                              # --out DIR: DIR/<scenario>/
        assert (tmp_path / "out" / e.name / f"{e.name}_validation.json").is_file()
    table = summary_table(entries)
    assert [line.split()[-1] for line in table.splitlines()[2:]] == ["pass", "FAIL", "ERROR"]

    root = ET.fromstring(junit_xml(junit_suites(entries)))
    suites = {s.get("name"): s for s in root.findall("testsuite")}
    assert set(suites) == {"a_free", "b_tight", "c_broken"}
    # the helicopter's six states are the reference columns of both helicopter cases
    for name in ("a_free", "b_tight"):
        names = [c.get("name") for c in suites[name].findall("testcase")]
        assert names == [f"heli.{v}" for v in ("phi", "dphi", "theta", "dtheta", "omega1",
                                               "omega2")]
    assert suites["a_free"].get("failures") == "0"
    failures = suites["b_tight"].findall("testcase/failure")
    assert failures and all("allowed 1e-15 + 0*|ref|" in f.get("message") for f in failures)
    assert suites["c_broken"].find("testcase/error") is not None
    assert root.get("errors") == "1"


def test_the_command_takes_several_files_and_writes_junit(fmus, tmp_path):
    files = _suite(fmus, tmp_path)
    junit = tmp_path / "ci" / "junit.xml"
    proc = helpers.cli("validate", str(files[0]), str(files[1]), "--out", "out", "--junit",
                       str(junit), "--no-plot", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr            # b_tight fails
    assert "1 of 2 scenarios passed" in proc.stdout
    assert proc.stdout.index("== ") < proc.stdout.index("scenario  ")   # the summary last
    root = ET.parse(junit).getroot()
    assert (root.get("tests"), root.get("failures")) == ("12", "6")
    # one scenario with a mistake: exit 2, the JUnit file still written, with its error
    proc = helpers.cli("validate", str(files[2]), "--junit", str(junit), cwd=tmp_path)
    assert proc.returncode == 2 and "has no 'validation' section" in proc.stderr
    assert ET.parse(junit).getroot().get("errors") == "1"


def test_the_documented_ci_workflow_calls_the_command_as_it_is():
    """docs/ci/github-actions-validate.yml: valid YAML, and its orchestrate call parses with
    the real command line (and names a JUnit file that the report step publishes)."""
    import shlex

    from orchestrate.cli import parser
    from tests.support import ROOT

    workflow = yaml.safe_load((ROOT / "docs" / "ci" / "github-actions-validate.yml")
                              .read_text(encoding="utf-8"))
    steps = workflow["jobs"]["validate"]["steps"]
    (call,) = [s["run"] for s in steps if "orchestrate validate" in s.get("run", "")]
    args = parser().parse_args(shlex.split(call)[1:])
    assert args.command == "validate" and args.junit is not None
    published = [s for s in steps if "junit-report" in s.get("uses", "")]
    assert published and published[0]["with"]["report_paths"] == str(args.junit)


def test_validate_report_holds_the_per_signal_table_and_plot(fmus, tmp_path):
    from helirig.interop.browser import check_page, chromium

    files = _suite(fmus, tmp_path)
    (entry,) = validate_all(files[1:2], tmp_path / "out", report=True)   # b_tight: fails
    page = tmp_path / "out" / "report.html"
    assert page in entry.result.files
    html = page.read_text(encoding="utf-8")
    assert 'id="validation"' in html and "validation FAILED" in html
    # one row per compared signal, with its verdict and allowance
    assert html.count('<span class="status bad">FAIL</span>') == 6
    assert html.count("1e-15 + 0*|ref|") == 6
    assert "result against reference" in html          # the validation plot
    if chromium() is not None:
        result = check_page(page)
        assert result.ok, (result.console, result.problems, result.images)
        assert len(result.images) == 2                  # the run's plot and the validation's
