"""report.html: one self-contained page per run. No network: the styles are inline, every
image is a data: URI, the system graph is inline SVG, and a Content-Security-Policy forbids
loading anything else (no scripts at all). This module only renders;
orchestrate.results.report.folder gathers the content from a result folder."""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass
from html import escape
from pathlib import Path

from orchestrate.results import atomic

REPORT = "report.html"   # the page of a result folder

CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0;
       color: #1d2733; background: #fafbfc; }
header { background: #23384d; color: white; padding: 14px 28px; }
header h1 { margin: 0; font-size: 1.45em; }
header p { margin: 4px 0 0; opacity: 0.85; }
main { padding: 8px 28px 40px; max-width: 1200px; }
section { margin-top: 22px; }
h2 { font-size: 1.1em; border-bottom: 1px solid #d5dde6; padding-bottom: 3px; }
table { border-collapse: collapse; font-size: 0.88em; margin: 6px 0; }
th, td { border: 1px solid #d5dde6; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #eef3f8; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
code, pre { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: 0.86em; }
pre { background: #f1f4f7; border: 1px solid #d5dde6; padding: 8px; overflow-x: auto; }
.status { display: inline-block; padding: 2px 10px; border-radius: 10px; font-weight: bold; }
.ok { background: #d6f0dc; color: #17612c; }
.bad { background: #f8d7d7; color: #8a1c1c; }
.warn { background: #fff4d6; color: #7a5a00; }
figure { margin: 10px 0; }
figure img { max-width: 100%; border: 1px solid #d5dde6; background: white; }
figcaption { font-size: 0.85em; color: #556; }
.graph { overflow-x: auto; background: white; border: 1px solid #d5dde6; padding: 6px; }
details summary { cursor: pointer; }
"""


@dataclass(frozen=True)
class Image:
    caption: str
    png: bytes


@dataclass(frozen=True)
class Table:
    """A table: a header row and rows of cells (str; numbers are right-aligned when the
    column is listed in `numeric`)."""

    header: Sequence[str]
    rows: Sequence[Sequence[str]]
    numeric: frozenset[int] = frozenset()
    verdicts: int | None = None    # column of pass / FAIL cells, coloured


@dataclass
class Report:
    title: str
    status: str                         # completed | failed | interrupted
    passed: bool | None = None          # the validation verdict, None without validation
    description: str = ""
    summary: Sequence[tuple[str, str]] = ()
    scenario_file: str = ""
    scenario_text: str = ""
    graph_svg: str = ""
    provenance: Table | None = None
    tools: Sequence[tuple[str, str]] = ()
    figures: Sequence[Image] = ()
    metrics: Table | None = None
    validation: Table | None = None
    validation_figures: Sequence[Image] = ()
    warnings: Sequence[str] = ()
    log_tail: Sequence[str] = ()
    log_name: str = "run.log"


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _table(table: Table) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in table.header)
    head = f"<thead><tr>{head}</tr></thead>" if any(table.header) else ""
    body = []
    for row in table.rows:
        cells = []
        for i, cell in enumerate(row):
            cls = ""
            if table.verdicts == i:
                cls = ' class="status ok"' if cell.lower().startswith("pass") \
                    else ' class="status bad"'
                cells.append(f"<td><span{cls}>{escape(cell)}</span></td>")
                continue
            if i in table.numeric:
                cls = ' class="num"'
            cells.append(f"<td{cls}>{escape(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table>{head}<tbody>{''.join(body)}</tbody></table>"


def _figure(image: Image) -> str:
    caption = escape(image.caption)
    return (f'<figure><img src="{data_uri(image.png)}" alt="{caption}">'
            f"<figcaption>{caption}</figcaption></figure>")


def _status(report: Report) -> str:
    kind = "ok" if report.status == "completed" else "bad"
    badge = f'<span class="status {kind}">{escape(report.status)}</span>'
    if report.passed is not None:
        verdict = "validation passed" if report.passed else "validation FAILED"
        badge += f' <span class="status {"ok" if report.passed else "bad"}">{verdict}</span>'
    if report.warnings:
        n = len(report.warnings)
        badge += f' <span class="status warn">{n} warning{"s" if n != 1 else ""}</span>'
    return badge


def render(report: Report) -> str:
    """The page's HTML text."""
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f'<meta http-equiv="Content-Security-Policy" content="{CSP}">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{escape(report.title)} \u2014 orchestrate report</title>",
             f"<style>{STYLE}</style>", "</head>", "<body>",
             f"<header><h1>{escape(report.title)}</h1>"
             + (f"<p>{escape(report.description)}</p>" if report.description else "")
             + "</header>", "<main>"]
    parts.append(f'<section id="summary"><h2>Summary</h2><p>{_status(report)}</p>')
    if report.summary:
        parts.append(_table(Table(("", ""), list(report.summary))))
    parts.append("</section>")
    if report.graph_svg:
        parts.append('<section id="system"><h2>System</h2>'
                     f'<div class="graph">{report.graph_svg}</div></section>')
    if report.figures:
        parts.append('<section id="plots"><h2>Plots</h2>'
                     + "".join(_figure(f) for f in report.figures) + "</section>")
    if report.metrics is not None and report.metrics.rows:
        parts.append('<section id="metrics"><h2>Metrics</h2>' + _table(report.metrics)
                     + "</section>")
    if report.validation is not None:
        parts.append('<section id="validation"><h2>Validation</h2>'
                     + _table(report.validation)
                     + "".join(_figure(f) for f in report.validation_figures) + "</section>")
    parts.append('<section id="warnings"><h2>Warnings</h2>')
    if report.warnings:
        parts.append("<ul>" + "".join(f"<li><code>{escape(w)}</code></li>"
                                      for w in report.warnings) + "</ul>")
    else:
        parts.append("<p>none</p>")
    parts.append("</section>")
    if report.scenario_text:
        parts.append(f'<section id="scenario"><h2>Scenario <code>'
                     f'{escape(report.scenario_file)}</code></h2>'
                     f"<pre>{escape(report.scenario_text)}</pre></section>")
    if report.provenance is not None or report.tools:
        parts.append('<section id="provenance"><h2>Provenance</h2>')
        if report.provenance is not None:
            parts.append(_table(report.provenance))
        if report.tools:
            parts.append(_table(Table(("", ""), list(report.tools))))
        parts.append("</section>")
    if report.log_tail:
        parts.append(f'<section id="log"><h2>Last lines of <code>{escape(report.log_name)}'
                     f"</code></h2><pre>{escape(chr(10).join(report.log_tail))}</pre>"
                     "</section>")
    parts.extend(["</main>", "</body>", "</html>", ""])
    return "\n".join(parts)


def write_report(path: Path, report: Report) -> Path:
    return atomic.write_text(path, render(report))
