"""A PNG of panels laid out by orchestrate.results.layout: one axis per panel on a shared time axis,
limits as dashed lines, step responses marked where a stimulus steps (matplotlib, Agg, fixed
metadata so that the same data give the same bytes)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from orchestrate.results import atomic
from orchestrate.results.layout import (
    Panel,
    PanelSpec,
    StepMark,
    Trace,
    Wiring,
    panels_for,
    step_marks,
)
from orchestrate.run.signals import Signal

PANEL_HEIGHT = 2.3      # inches


def trace_values(data: NDArray[np.void], trace: Trace) -> NDArray[np.float64]:
    """The trace's values: the column, or the difference of two."""
    values = np.asarray(data[trace.terms[0]], dtype=np.float64)
    if len(trace.terms) == 2:
        values = values - np.asarray(data[trace.terms[1]], dtype=np.float64)
    return values


def _mark_text(mark: StepMark) -> str:
    r = mark.result

    def seconds(x: float) -> str:
        return "\u2014" if not np.isfinite(x) else f"{x:.3g} s"

    return (f"{mark.response}: rise {seconds(r.rise_time)}, overshoot {r.overshoot:.3g} %, "
            f"settling {seconds(r.settling_time)}")


def plot_panels(data: NDArray[np.void], panels: Sequence[Panel], path: Path | BinaryIO,
                title: str = "", marks: Sequence[StepMark] = ()) -> Path | BinaryIO:
    """Draw the panels against time into a PNG at path (a file name or a binary stream)."""
    n = max(1, len(panels))
    height = 1.0 + PANEL_HEIGHT * n
    fig = Figure(figsize=(11.0, height), dpi=100)
    FigureCanvasAgg(fig)
    # a fixed layout (no layout engine: it would draw the figure twice), legends at the right
    fig.subplots_adjust(left=0.08, right=0.72, bottom=0.6 / height, top=1 - 0.75 / height,
                        hspace=0.32)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(data["time"], dtype=np.float64)
    for ax, panel in zip(axes, panels, strict=False):
        for trace in panel.traces:
            ax.plot(t, trace_values(data, trace), label=trace.label, linewidth=1.0,
                    drawstyle="steps-post" if trace.held else "default")
        for limit in panel.limits:
            ax.axhline(limit, color="0.35", linestyle="--", linewidth=0.8)
        if panel.ylim is not None:
            ax.set_ylim(*panel.ylim)
        ax.set_title(panel.title, loc="left", fontsize="medium")
        if panel.unit:
            ax.set_ylabel(f"[{panel.unit}]")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                  frameon=False, ncol=1 + len(panel.traces) // 12)
    for number, mark in enumerate(marks):
        if mark.panel >= len(panels):
            continue
        ax = axes[mark.panel]
        r = mark.result
        ax.axvline(r.time, color="tab:gray", linestyle=":", linewidth=0.9)
        level = r.start_value + 0.9 * (r.final_value - r.start_value)
        ax.annotate(_mark_text(mark), xy=(r.time, level), xytext=(4, -4 - 11 * (number % 2)),
                    textcoords="offset points", fontsize=6.5, color="0.2", va="top",
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.8",
                          "alpha": 0.85})
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    if isinstance(path, Path):
        atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png",
                                                        metadata={"Software": None}))
    else:
        fig.savefig(path, format="png", metadata={"Software": None})
    return path


def plot_by_meaning(data: NDArray[np.void], signals: Sequence[Signal], wiring: Wiring,
                    specs: Sequence[PanelSpec], path: Path | BinaryIO,
                    title: str = "") -> tuple[list[Panel], list[StepMark]]:
    """The run's plot: the stated panels, else the default layout, with the step responses
    marked; returns what was drawn."""
    panels = panels_for(signals, wiring, specs)
    marks = step_marks(panels, signals, wiring, data)
    plot_panels(data, panels, path, title, marks)
    return panels, marks
