"""The estimation's plots (matplotlib, imported only here): measured against fitted per
experiment and signal with the residuals underneath, and the correlation matrix."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from orchestrate.estimate.output import Outcome
from orchestrate.results import atomic


def _png(fig: object) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)  # type: ignore[attr-defined]
    return buffer.getvalue()


def write_plots(outcome: Outcome, out: Path) -> list[tuple[str, bytes]]:
    """Write the PNGs into out; return (caption, bytes) of each for the report."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fit = outcome.fit
    images: list[tuple[str, bytes]] = []
    simulated = {**fit.evaluation.simulated, **fit.predictions}
    for e in fit.problem.experiments:
        if e.name not in simulated:
            continue
        y = simulated[e.name]
        n = len(e.signals)
        fig, axes = plt.subplots(2 * n, 1, figsize=(9, 2.6 * n + 1), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 1] * n}, squeeze=False)
        for j, signal in enumerate(e.signals):
            top, bottom = axes[2 * j, 0], axes[2 * j + 1, 0]
            top.plot(e.times, e.measured[:, j], ".", ms=1.5, color="0.55", label="measured")
            top.plot(e.times, y[:, j], "-", lw=1.2, color="C0",
                     label="predicted" if e.validation else "fitted")
            top.set_ylabel(signal)
            top.legend(loc="best", fontsize=8)
            bottom.plot(e.times, (e.measured[:, j] - y[:, j]) / e.sigma[j], ".", ms=1.2,
                        color="C3")
            bottom.axhline(0.0, color="k", lw=0.6)
            bottom.set_ylabel("res./σ")
        axes[-1, 0].set_xlabel("time [s]")
        role = "validation: predicted" if e.validation else "fitted"
        fig.suptitle(f"{e.name} ({role})")
        fig.tight_layout()
        png = _png(fig)
        plt.close(fig)
        atomic.write_bytes(out / f"fit_{e.name}.png", png)
        images.append((f"{e.name}: measured and {role}, residuals / sigma underneath", png))
    if outcome.stats is not None and len(fit.problem.free) > 1:
        names = [f.name for f in fit.problem.free]
        corr = np.nan_to_num(outcome.stats.correlation)
        fig, ax = plt.subplots(figsize=(1.0 + 0.6 * len(names), 0.8 + 0.6 * len(names)))
        im = ax.imshow(corr, vmin=-1, vmax=1, cmap="RdBu_r")
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(names)), names, fontsize=8)
        for i in range(len(names)):
            for j in range(len(names)):
                ax.text(j, i, f"{corr[i, j]:.2f}", ha="center", va="center", fontsize=7)
        fig.colorbar(im, ax=ax)
        ax.set_title("correlation of the estimates")
        fig.tight_layout()
        png = _png(fig)
        plt.close(fig)
        atomic.write_bytes(out / "correlation.png", png)
        images.append(("correlation matrix of the estimates", png))
    return images
