"""A PNG of recorded signals: one panel per unit, sharing the time axis (matplotlib, Agg,
fixed metadata so that the same data give the same bytes)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from orchestrate.recorder import Column

NO_UNIT = "(no unit)"


def _groups(names: list[str], columns: Mapping[str, Column] | None) -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {}
    for name in names:
        if columns is None or name not in columns:
            key = "signals" if columns is None else NO_UNIT
        else:
            key = columns[name].unit or NO_UNIT
        groups.setdefault(key, []).append(name)
    return groups


def plot_result(data: NDArray[np.void], columns: Mapping[str, Column] | None, path: Path,
                title: str = "") -> Path:
    """Plot every field but time against time, grouped by unit; inputs (held over each
    step by the master) are drawn as steps."""
    names = [n for n in (data.dtype.names or ()) if n != "time"]
    groups = _groups(names, columns)
    n = max(1, len(groups))
    height = 1.0 + 2.2 * n
    fig = Figure(figsize=(11.0, height), dpi=100)
    FigureCanvasAgg(fig)
    # a fixed layout (no layout engine: it would draw the figure twice), legends at the right
    fig.subplots_adjust(left=0.08, right=0.74, bottom=0.6 / height, top=1 - 0.5 / height,
                        hspace=0.25)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    t = data["time"]
    for ax, (unit, members) in zip(axes, groups.items(), strict=False):
        for name in members:
            column = columns.get(name) if columns is not None else None
            steps = column is not None and (column.causality == "input"
                                            or column.type != "Real")
            ax.plot(t, data[name].astype(np.float64), label=name, linewidth=1.0,
                    drawstyle="steps-post" if steps else "default")
        ax.set_ylabel(unit)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                  frameon=False, ncol=1 + len(members) // 12)
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", metadata={"Software": None})
    return path


def columns_from_meta(csv_path: Path) -> dict[str, Column] | None:
    """Units and causalities from the <name>.json written next to a result CSV, if any."""
    meta = csv_path.with_suffix(".json")
    try:
        entries = json.loads(meta.read_text(encoding="utf-8"))["columns"]
        return {e["name"]: Column(e["name"], e["type"], "pre", 0, e.get("unit"),
                                  e.get("causality", "output")) for e in entries}
    except (OSError, ValueError, KeyError, TypeError):
        return None
