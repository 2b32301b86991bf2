"""Step-response figures of the closed loop co-simulated from the FMUs.

    python -m helirig.design closed-loop [--plot docs/controller_closed_loop.png]

Runs scenarios/closed_loop.yaml (FMUs from build/: python build_fmu.py) and variants (plant
corrected, counterweight at both ends, Jacobi master), and prints the controller's target
figures as a Markdown table (docs/controller.md quotes it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from helirig import ROOT
from orchestrate import run_scenario, scenario_from_dict
from orchestrate.results import metrics

THETA_STEPS = ((15.0, 0.0, -0.5), (30.0, -0.5, 0.0), (45.0, 0.0, -0.5))
VARIANTS: dict[str, dict[str, Any]] = {
    "nominal (Gauss-Seidel)": {},
    "plant corrected = true": {"heli": {"corrected": True}},
    "plant l_w = 0.0705 m": {"heli": {"l_w": 0.0705}},
    "plant l_w = 0.119 m": {"heli": {"l_w": 0.119}},
    "Jacobi master (2 steps of delay)": {"algorithm": "jacobi"},
}


def run(changes: dict[str, Any], out: Path, scenario: str = "closed_loop",
        name: str = "closed_loop_figures") -> np.ndarray:
    """scenarios/<scenario>.yaml with the FMUs of build/ and changes ({instance: {parameter:
    value}} or {"algorithm": ...}), sampled every 0.01 s; its data."""
    doc = yaml.safe_load((ROOT / "scenarios" / f"{scenario}.yaml").read_text(encoding="utf-8"))
    for entry in doc["fmus"].values():
        entry["path"] = str((ROOT / "scenarios" / entry["path"]).resolve())
    for key, value in changes.items():
        if key == "algorithm":
            doc["algorithm"] = value
        else:
            doc["fmus"][key].setdefault("parameters", {}).update(value)
    doc["output"] = {"interval": 0.01, "dir": str(out), "plot": False}
    result = run_scenario(scenario_from_dict(doc, name=name), plot=False)
    if not result.ok:
        raise SystemExit(f"run failed: {result.failure}")
    return result.data


def figures(data: np.ndarray) -> dict[str, float]:
    t, theta, phi = data["time"], data["heli.theta"], data["heli.phi"]
    steps = [metrics.step_response(t, theta, ts, a, b, end=ts + 15.0)
             for ts, a, b in THETA_STEPS]
    rms = [metrics.rms_error(t, theta, np.full_like(t, b), ts + 10.0, ts + 15.0)
           for ts, _, b in THETA_STEPS]
    phi_step = metrics.step_response(t, phi, 5.0, 0.0, 0.5, end=15.0)
    return {
        "theta rise [s]": max(s.rise_time for s in steps),
        "theta overshoot [%]": max(s.overshoot for s in steps),
        "theta settling 2 % [s]": max(s.settling_time for s in steps),
        "theta steady RMS [mrad]": 1e3 * max(rms),
        "phi rise [s]": phi_step.rise_time,
        "phi overshoot [%]": phi_step.overshoot,
        "phi settling 2 % [s]": phi_step.settling_time,
        "phi disturbance [mrad]": 1e3 * metrics.peak_deviation(t, phi, 15.0, 60.0, 0.5),
        "theta min [rad]": float(theta.min()),
        "theta max [rad]": float(theta.max()),
    }


TARGETS = {"theta rise [s]": "≤ 1.0", "theta overshoot [%]": "≤ 5",
           "theta settling 2 % [s]": "≤ 2.5", "theta steady RMS [mrad]": "≤ 1",
           "phi rise [s]": "≤ 2", "phi overshoot [%]": "≤ 5", "phi settling 2 % [s]": "≤ 3.5",
           "phi disturbance [mrad]": "≤ 5", "theta min [rad]": "≥ −0.98",
           "theta max [rad]": "≤ 0.9"}


def plot(data: np.ndarray, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = data["time"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    axes[0].plot(t, data["ctrl.theta_ref"], "k--", lw=0.8, label="theta_ref")
    axes[0].plot(t, data["heli.theta"], lw=1.0, label="theta")
    axes[0].plot(t, data["ctrl.phi_ref"], "k:", lw=0.8, label="phi_ref")
    axes[0].plot(t, data["heli.phi"], lw=1.0, label="phi")
    axes[0].set_ylabel("rad")
    axes[0].legend(fontsize=8, ncol=4)
    axes[1].plot(t, 1e3 * (data["heli.theta"] - data["ctrl.theta_ref"]), lw=0.6)
    axes[1].set_ylabel("theta - theta_ref [mrad]")
    axes[1].set_ylim(-20, 20)
    axes[2].plot(t, data["ctrl.u1"], lw=0.6, label="u1")
    axes[2].plot(t, data["ctrl.u2"], lw=0.6, label="u2")
    axes[2].set_ylabel("V")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(fontsize=8)
    fig.suptitle("Closed loop co-simulated from Helicopter, SensorNoise and Controller FMUs")
    fig.tight_layout()
    fig.savefig(out, dpi=100, metadata={"Software": None})
    plt.close(fig)


def table_lines(figs: dict[str, dict[str, float]]) -> list[str]:
    """The Markdown table of the target figures, one column per run."""
    names = list(figs)
    lines = ["| figure | target | " + " | ".join(names) + " |",
             "|---|---|" + "---|" * len(names)]
    for key, target in TARGETS.items():
        lines.append(f"| {key} | {target} | "
                     + " | ".join(f"{figs[n][key]:.3g}" for n in names) + " |")
    return lines


def report(plot_path: Path | None) -> int:
    """Print the table of the target figures; with plot_path write the nominal response."""
    out = ROOT / "results" / "closed_loop_figures"
    print("\n".join(table_lines({name: figures(run(changes, out))
                                 for name, changes in VARIANTS.items()})))
    if plot_path:
        plot(run({}, out), plot_path)
        print(f"wrote {plot_path}")
    return 0
