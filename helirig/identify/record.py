"""The campaign's record: one rig's result (its truth, the reading kept and the estimates,
the figures of both LQGs), kept as JSON lines as the rigs finish (a campaign can be resumed),
the campaign's table and its plot."""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from helirig.identify.rig import Rig
from helirig.identify.targets import meets_all


@dataclass(frozen=True)
class RigResult:
    """One rig of the campaign: its truth, what was identified, the figures of both LQGs."""

    rig: Rig
    reading: bool | None                    # the reading kept (None: no estimate converged)
    estimates: dict[str, float]
    costs: dict[bool, float]                # per reading: where its fit ended (inf: failed)
    identified: dict[str, float]            # figures of the identified LQG
    printed: dict[str, float]               # figures of the printed-model LQG
    error: str = ""
    noise_cost: float = math.nan            # the cost the noise alone gives (N / 2)
    multistart: bool = False                # the fallback's further starts were needed
    seconds: float = math.nan
    converged: bool = False                 # the kept reading's fit converged

    @property
    def identified_ok(self) -> bool:
        return not self.error and meets_all(self.identified)

    @property
    def printed_ok(self) -> bool:
        return meets_all(self.printed)


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _figures(values: dict[str, Any]) -> dict[str, float]:
    return {k: math.nan if v is None else float(v) for k, v in values.items()}


def to_json(result: RigResult) -> dict[str, Any]:
    return {"rig": result.rig.name, "corrected": result.rig.plant.corrected,
            "truth": result.rig.truth(), "seed": result.rig.seed,
            "reading": None if result.reading is None else
            ("corrected" if result.reading else "printed"),
            "estimates": result.estimates,
            "costs": {("corrected" if k else "printed"): _number(v)
                      for k, v in result.costs.items()},
            "noise_cost": _number(result.noise_cost), "multistart": result.multistart,
            "identified": {k: _number(v) for k, v in result.identified.items()},
            "printed": {k: _number(v) for k, v in result.printed.items()},
            "error": result.error, "seconds": _number(result.seconds),
            "converged": result.converged}


def from_json(line: dict[str, Any], rig: Rig) -> RigResult:
    reading = {None: None, "printed": False, "corrected": True}[line["reading"]]
    return RigResult(rig, reading, {k: float(v) for k, v in line["estimates"].items()},
                     {k == "corrected": math.inf if v is None else float(v)
                      for k, v in line["costs"].items()},
                     _figures(line["identified"]), _figures(line["printed"]),
                     str(line["error"]),
                     math.nan if line["noise_cost"] is None else float(line["noise_cost"]),
                     bool(line["multistart"]),
                     math.nan if line["seconds"] is None else float(line["seconds"]),
                     bool(line.get("converged", False)))


def append_record(path: Path, result: RigResult) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as f:
        f.write(json.dumps(to_json(result), sort_keys=True) + "\n")


def read_record(path: Path, rigs: Sequence[Rig]) -> list[RigResult]:
    """The results recorded for these rigs (a rig is matched by name and truth: a record of
    other draws is not mistaken for this campaign's)."""
    if not path.is_file():
        return []
    by_name = {r.name: r for r in rigs}
    out = []
    for text in path.read_text(encoding="utf-8").splitlines():
        if not text.strip():
            continue
        line = json.loads(text)
        rig = by_name.get(line["rig"])
        if rig is not None and line["truth"] == rig.truth() and line["seed"] == rig.seed:
            out.append(from_json(line, rig))
    return out


def summary(results: Sequence[RigResult]) -> list[str]:
    """The campaign table: per reading the share of rigs on which each LQG meets every
    target, the medians of their coupling (the φ disturbance), how often the reading was
    identified, the further starts needed, the failures."""
    key = "phi disturbance [mrad]"
    lines = ["| reading | rigs | LQG, printed model: every target | LQG, identified model: "
             "every target | coupling median, printed / identified [mrad] | reading "
             "identified | further starts | failed |", "|---|---|---|---|---|---|---|---|"]
    for reading in (False, True):
        group = [r for r in results if r.rig.plant.corrected is reading]
        if not group:
            continue
        n = len(group)
        printed = sum(r.printed_ok for r in group)
        ident = sum(r.identified_ok for r in group)
        right = sum(r.reading is reading for r in group)
        failed = sum(bool(r.error) for r in group)
        medians = [_median([r.printed.get(key, math.nan) for r in group]),
                   _median([r.identified.get(key, math.nan) for r in group if not r.error])]
        lines.append(f"| {'corrected' if reading else 'printed'} | {n} | "
                     f"{100 * printed / n:.0f} % | {100 * ident / n:.0f} % | "
                     f"{medians[0]:.3g} / {medians[1]:.3g} | {right} of {n} | "
                     f"{sum(r.multistart for r in group)} | {failed} |")
    return lines


def errors(results: Sequence[RigResult]) -> list[str]:
    """How far the estimates are from the truth: per parameter the median and the largest
    relative error over the rigs whose reading was identified."""
    right = [r for r in results if r.reading is r.rig.plant.corrected and r.estimates]
    lines = ["| parameter | median relative error | largest | rigs |", "|---|---|---|---|"]
    for name in (right[0].estimates if right else {}):
        e = [abs(r.estimates[name] / r.rig.truth()[name] - 1.0) for r in right]
        lines.append(f"| {name} | {100 * _median(e):.2g} % | {100 * max(e):.2g} % | "
                     f"{len(e)} |")
    return lines


def _median(values: Sequence[float]) -> float:
    """The median of the finite values (NaN when there are none)."""
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def plot(results: Sequence[RigResult], path: Path) -> Path:
    """The coupling (the φ disturbance, target 5 mrad) of the printed-model and the
    identified LQG on every rig, per reading, rigs sorted by the printed-model LQG's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = "phi disturbance [mrad]"
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, reading in zip(axes, (False, True), strict=True):
        group = sorted((r for r in results if r.rig.plant.corrected is reading),
                       key=lambda r: r.printed.get(key, math.nan))
        x = range(len(group))
        ax.semilogy(x, [r.printed.get(key, math.nan) for r in group], "o", ms=3,
                    color="tab:red", label="LQG, printed model")
        ax.semilogy(x, [r.identified.get(key, math.nan) if not r.error else math.nan
                        for r in group], "o", ms=3, color="tab:blue",
                    label="LQG, identified model")
        ax.axhline(5.0, color="k", lw=0.8, ls="--", label="target 5 mrad")
        ok = sum(r.identified_ok for r in group)
        ax.set_title(f"{'corrected' if reading else 'printed'} rigs: identified LQG meets "
                     f"every target on {ok} of {len(group)}", fontsize=10)
        ax.set_xlabel("rig (sorted by the printed-model LQG's coupling)")
        ax.grid(True, which="both", lw=0.3)
    axes[0].set_ylabel(key)
    axes[0].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
