"""The report of a result folder: everything report.html shows, read from the files a run
wrote (``<name>.json`` with the system and provenance, the result file, ``run.log``, and
``<name>_validation.json`` / ``.png`` after ``orchestrate validate``), so that
``orchestrate report RESULT_DIR`` gives the same page as ``orchestrate run --report``."""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrate.results.formats import SUFFIX, ResultError, read_result
from orchestrate.results.layout import Panel, PanelSpec, StepMark, Wiring, spec_from_dict
from orchestrate.results.metrics import rms
from orchestrate.results.panel_plot import plot_by_meaning, trace_values
from orchestrate.results.provenance import command_in_log
from orchestrate.results.report.graph_svg import Node, system_svg
from orchestrate.results.report.html import REPORT, Image, Report, Table, write_report

LOG_LINES = 30


class ReportError(Exception):
    """The folder holds no result of orchestrate run; the message says what is missing."""


def find_meta(folder: Path) -> tuple[Path, dict[str, Any]]:
    """The run's <name>.json in folder, and its content."""
    candidates = []
    for path in sorted(folder.glob("*.json")):
        if path.name.endswith("_validation.json"):
            continue
        try:
            content = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(content, dict) and "columns" in content:
            candidates.append((path, content))
    if not candidates:
        raise ReportError(f"{folder} holds no result of 'orchestrate run' (no <name>.json "
                          "with the run's columns)")
    return candidates[0]


def _result_file(meta_path: Path, meta: Mapping[str, Any]) -> Path | None:
    listed = [meta_path.parent / Path(f).name for f in meta.get("files", {}).values()]
    guesses = listed + [meta_path.with_suffix(s) for s in SUFFIX.values()]
    return next((p for p in guesses if p.is_file()), None)


def _g(x: float, unit: str = "") -> str:
    if not math.isfinite(x):
        return "\u2014"
    return f"{x:.4g}{(' ' + unit) if unit else ''}"


def _metrics(data: NDArray[np.void], panels: Sequence[Panel],
             marks: Sequence[StepMark]) -> Table:
    rows = []
    for m in marks:
        r = m.result
        rows.append(("step response", f"{m.stimulus} \u2192 {m.response}",
                     f"{r.time:.4g} s: {r.start_value:.4g} \u2192 {r.final_value:.4g}",
                     f"rise {_g(r.rise_time, 's')}, overshoot {_g(r.overshoot, '%')}, "
                     f"settling {_g(r.settling_time, 's')}"))
    for panel in panels:
        for trace in panel.traces:
            if len(trace.terms) != 2:
                continue
            values = trace_values(data, trace)
            unit = panel.unit or ""
            rows.append(("tracking error", trace.label, "whole run",
                         f"RMS {_g(rms(values), unit)}, max |e| "
                         f"{_g(float(np.max(np.abs(values))), unit)}"))
    return Table(("figure", "signal", "where", "value"), rows)


def _log(folder: Path) -> list[str]:
    try:
        return (folder / "run.log").read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return []


def _validation(meta_path: Path) -> tuple[Table | None, list[Image], bool | None]:
    stem = meta_path.stem
    path = meta_path.with_name(f"{stem}_validation.json")
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None, [], None
    rows = []
    for s in content.get("signals", []):
        allowed = ("" if "tolerance_abs" not in s
                   else f"{s['tolerance_abs']:.3g} + {s['tolerance_rel']:.3g}*|ref|")
        tube = s.get("tube_outliers")
        rows.append((s["signal"], _g(s["max_abs_error"]), _g(s["at_time"]), allowed,
                     _g(s["of_allowed"]), "off" if tube is None else str(tube),
                     "pass" if s["passed"] else "FAIL"))
    table = Table(("signal", "max |error|", "at t [s]", "allowed", "of allowed",
                   "tube outliers", "result"), rows, frozenset({1, 2, 4, 5}), verdicts=6)
    images = []
    png = meta_path.with_name(f"{stem}_validation.png")
    if png.is_file():
        images.append(Image(f"{stem}: result against reference (left), |error| against the "
                            "allowance (right)", png.read_bytes()))
    return table, images, bool(content.get("passed"))


def _provenance(meta: Mapping[str, Any], log: Sequence[str]) -> tuple[Table | None,
                                                                      list[tuple[str, str]]]:
    prov = meta.get("provenance") or {}
    fmus = prov.get("fmus") or []
    table = None
    if fmus:
        table = Table(("instance", "model", "GUID", "SHA-256", "file"),
                      [(f.get("instance", ""), f.get("model", ""), f.get("guid", ""),
                        f.get("sha256", ""), f.get("file", "")) for f in fmus])
    tools: list[tuple[str, str]] = []
    command = command_in_log(log)
    if command:
        tools.append(("command", command))
    git = prov.get("git")
    tools.append(("git commit", "not in a git repository" if not git else
                  git["commit"] + (" (with uncommitted changes)" if git.get("dirty") else "")))
    tools.extend((name, version) for name, version in (prov.get("tools") or {}).items())
    if prov.get("platform"):
        tools.append(("platform", prov["platform"]))
    return table, tools


def _graph(meta: Mapping[str, Any]) -> str:
    system = meta.get("system")
    if not system:
        return ""
    nodes = [Node(i["name"], i.get("model", ""), int(i.get("outputs", 0)))
             for i in system.get("instances", [])]
    by_name = {n.name: n for n in nodes}
    ordered = [by_name[n] for n in meta.get("order", []) if n in by_name]
    ordered += [n for n in nodes if n not in ordered]
    return system_svg(ordered, [tuple(c) for c in system.get("connections", [])],
                      system.get("stimuli", {}))


def _summary(meta: Mapping[str, Any], result: Path | None) -> list[tuple[str, str]]:
    rows = [("scenario", str(meta.get("scenario", ""))),
            ("status", str(meta.get("status", "")))]
    if meta.get("failure"):
        rows.append(("failure", str(meta["failure"])))
    order = " \u2192 ".join(meta.get("order", []))
    rows.append(("algorithm", f"{meta.get('algorithm', '')}: {order}"))
    rows.append(("experiment", f"{meta.get('start')} to {meta.get('stop')} s, step "
                               f"{meta.get('step')} s, output every "
                               f"{meta.get('output_interval')} s"))
    run = meta.get("run") or {}
    if run:
        rows.append(("steps", f"{run.get('steps')} of {run.get('n_steps')}"))
        rows.append(("wall time", f"{run.get('wall_time', 0.0):.3f} s (real-time factor "
                                  f"{run.get('real_time_factor', 0.0):.4g})"))
    realtime = meta.get("realtime")
    if realtime:
        rows.append(("real time", f"x{realtime['factor']:g} ({realtime['policy']}): achieved "
                                  f"x{realtime['achieved_factor']:.4g}, "
                                  f"{realtime['overruns']} over-runs, jitter mean "
                                  f"{realtime['jitter_mean'] * 1e3:.3g} ms, p99 "
                                  f"{realtime['jitter_p99'] * 1e3:.3g} ms, max "
                                  f"{realtime['jitter_max'] * 1e3:.3g} ms"))
    if result is not None:
        rows.append(("result", result.name))
    return rows


def wiring_of(meta: Mapping[str, Any]) -> Wiring:
    system = meta.get("system") or {}
    return Wiring([tuple(c) for c in system.get("connections", [])],
                  list(system.get("stimuli", {})))


def specs_of(meta: Mapping[str, Any]) -> list[PanelSpec]:
    return [spec_from_dict(p) for p in meta.get("plots") or []]


def build_report(folder: Path) -> Report:
    meta_path, meta = find_meta(folder)
    name = meta_path.stem
    result = _result_file(meta_path, meta)
    figures: list[Image] = []
    metrics = None
    if result is not None:
        try:
            data, signals = read_result(result)
        except ResultError:
            data, signals = None, []
        if data is not None and len(data) > 1:
            png = io.BytesIO()
            panels, marks = plot_by_meaning(data, [s for s in signals if s.name != "time"],
                                            wiring_of(meta), specs_of(meta), png, name)
            figures.append(Image(f"{name}: signals by meaning (a connected pair is drawn once, "
                                 "from its source)", png.getvalue()))
            metrics = _metrics(data, panels, marks)
    validation, validation_figures, passed = _validation(meta_path)
    log = _log(folder)
    provenance, tools = _provenance(meta, log)
    warnings = [line for line in log if line.startswith(("WARNING", "ERROR", "CRITICAL"))]
    tail = log[-LOG_LINES:]
    if meta.get("failure"):
        warnings = [str(meta["failure"]), *warnings]
    return Report(
        title=name, status=str(meta.get("status", "")), passed=passed,
        description=str(meta.get("description") or ""), summary=_summary(meta, result),
        scenario_file=str(meta.get("scenario_file") or meta.get("scenario", "")),
        scenario_text=str(meta.get("scenario_text") or ""), graph_svg=_graph(meta),
        provenance=provenance, tools=tools, figures=figures, metrics=metrics,
        validation=validation, validation_figures=validation_figures, warnings=warnings,
        log_tail=tail)


def write_dir_report(folder: Path, out: Path | None = None) -> Path:
    """report.html for the result folder (at out, default folder/report.html)."""
    return write_report(out or folder / REPORT, build_report(folder))
