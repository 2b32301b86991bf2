"""report.html (orchestrate.results.report, report_dir, graph_svg, provenance): one self-contained
page per run, checked as text and in a real browser (headless Chromium)."""

from __future__ import annotations

import base64
import hashlib
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from fmpy import read_model_description

from helirig.interop.browser import check_page, chromium, screenshot
from orchestrate.results.report.graph_svg import Node, system_svg
from orchestrate.results.report.html import Image, Report, render
from tests.data.orchestrate import helpers
from tests.support import ROOT, controller_or_skip, scenario_file

SVG = "{http://www.w3.org/2000/svg}"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def closed_loop_report(fmus, tmp_path_factory) -> Path:
    """orchestrate run scenarios/closed_loop.yaml --report, as a user types it."""
    controller_or_skip(fmus)
    tmp = tmp_path_factory.mktemp("report")
    path = scenario_file("closed_loop", fmus, tmp)
    proc = helpers.cli("run", str(path), "--out", "out", "--report", "--no-progress", cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    assert "out/report.html" in proc.stdout
    return tmp / "out" / "report.html"


def test_the_page_needs_nothing_outside_itself(closed_loop_report):
    html = closed_loop_report.read_text(encoding="utf-8")
    assert "Content-Security-Policy" in html and "default-src 'none'" in html
    assert "<script" not in html and "<link" not in html
    sources = re.findall(r'\b(?:src|href)="([^"]*)"', html)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)
    for s in sources:
        assert base64.b64decode(s.split(",", 1)[1]).startswith(PNG_SIGNATURE)


def test_the_page_names_the_fmus_by_guid_and_hash(closed_loop_report, fmus):
    html = closed_loop_report.read_text(encoding="utf-8")
    for name in ("Helicopter", "SensorNoise", "Controller"):
        fmu = fmus[name]
        assert read_model_description(str(fmu)).guid in html
        assert hashlib.sha256(fmu.read_bytes()).hexdigest() in html
    assert "fmpy" in html and "python" in html


def test_the_page_gives_the_command_and_the_stated_panels(closed_loop_report):
    html = closed_loop_report.read_text(encoding="utf-8")
    assert re.search(r"<td>command</td><td>orchestrate run \S+closed_loop\.yaml --out out "
                     r"--report --no-progress</td>", html)
    # the tracking-error panel scenarios/closed_loop.yaml states, in the metrics table
    assert "<td>tracking error</td><td>ctrl.theta_ref \u2212 heli.theta</td>" in html


def test_report_command_rebuilds_the_page_from_the_folder(closed_loop_report, tmp_path):
    folder = closed_loop_report.parent
    proc = helpers.cli("report", str(folder), "--out", str(tmp_path / "again.html"),
                       cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "again.html").read_text(encoding="utf-8") == \
        closed_loop_report.read_text(encoding="utf-8")
    empty = tmp_path / "empty"
    empty.mkdir()
    proc = helpers.cli("report", str(empty), cwd=tmp_path)
    assert proc.returncode == 2 and "holds no result of 'orchestrate run'" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_metrics_give_the_designed_step_response(closed_loop_report):
    html = closed_loop_report.read_text(encoding="utf-8")
    # modelDescription/Controller.toml: the elevation prefilter (wf/(s+wf))^4 with wf = 6
    # rad/s rises (10-90 %) in 4.94/wf; the loop follows it
    rises = [float(x) for x in re.findall(
        r"ctrl\.theta_ref \u2192 heli\.theta</td><td>[^<]*</td><td>rise ([0-9.]+) s", html)]
    assert len(rises) == 3                   # the square wave's steps at 15, 30 and 45 s
    assert rises == pytest.approx([4.94 / 6.0] * 3, rel=0.03)


def test_the_system_graph_is_a_picture_of_instances_and_connections():
    nodes = [Node("heli", "Helicopter", 14), Node("sensor", "SensorNoise", 2),
             Node("ctrl", "Controller", 2)]
    connections = [("heli.theta", "sensor.theta"), ("sensor.theta_meas", "ctrl.theta_meas"),
                   ("ctrl.u1", "heli.u1"), ("heli.phi", "ctrl.phi_meas")]
    root = ET.fromstring(system_svg(nodes, connections, {"ctrl.theta_ref": "square"}))
    assert len(root.findall(f".//{SVG}rect")) == 3
    arrows = [p for p in root.iter(f"{SVG}path") if p.get("marker-end")]
    assert len(arrows) == len(connections) + 1
    titles = {p.findtext(f"{SVG}title") for p in arrows}
    assert {f"{a} -> {b}" for a, b in connections} <= titles
    text = " ".join(t.text or "" for t in root.iter(f"{SVG}text"))
    assert "+12 more outputs" in text and "+1 more output " in text + " " and "square" in text


def test_text_is_escaped():
    page = render(Report(title="<b>x</b>", status="completed",
                         warnings=["a <script>alert(1)</script>"],
                         figures=[Image('say "hi"', PNG_SIGNATURE)]))
    assert "<b>x</b>" not in page and "<script>" not in page
    assert "&lt;script&gt;" in page


# ---- in a browser ------------------------------------------------------------------------------

needs_chromium = pytest.mark.skipif(
    chromium() is None, reason="needs Chromium (Debian: apt-get install chromium; .ci/run "
                               "installs it)")


@needs_chromium
def test_the_report_loads_in_a_browser_without_errors(closed_loop_report):
    result = check_page(closed_loop_report)
    assert result.loaded, "the page did not finish loading"
    assert result.console == [] and result.problems == []
    assert result.images and all(i["ok"] for i in result.images)
    assert result.images[0]["width"] == 1100          # the plot at 11 in x 100 dpi
    assert result.svgs == 1
    shot = screenshot(closed_loop_report, ROOT / "results" / "report_screenshot.png")
    assert shot.read_bytes().startswith(PNG_SIGNATURE)
    print(f"screenshot: {shot}")


@needs_chromium
def test_the_browser_check_sees_broken_images_and_console_errors(closed_loop_report, tmp_path):
    html = closed_loop_report.read_text(encoding="utf-8").replace(
        "</main>", '<img src="data:image/png;base64,iVBORw0KGgo=" alt="truncated">'
                   '<img src="https://example.com/x.png" alt="remote">'
                   '<script>console.error("boom")</script></main>')
    bad = tmp_path / "bad.html"
    bad.write_text(html, encoding="utf-8")
    result = check_page(bad)
    assert not result.ok
    failed = {i["alt"] for i in result.images if not i["ok"]}
    assert failed == {"truncated", "remote"}
    assert any("boom" in line for line in result.console)
    assert any("img-src" in p for p in result.problems)      # the policy blocked the remote one
