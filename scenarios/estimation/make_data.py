"""Make the worked example's data (docs/estimation.md): three experiments of the helicopter
open loop, simulated by the independent reference model (helirig.reference, not the FMU)
with "true" parameters off the printed ones, plus the angle sensors' noise (seeded).

    python scenarios/estimation/make_data.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from helirig.reference.model import Params
from helirig.reference.synthetic import clean, measured, voltages
from orchestrate.estimate.data import write_table

# the truth the example should find (the scenario keeps Table 1's printed values)
TRUTH = Params().replace(C1=2.80e-5, T1=0.935, C2=1.42e-6, T2=0.3894)
DURATION = 10.0
# name -> (voltage seed, noise seed, initial dtheta)
EXPERIMENTS = {"swing": (1, 101, 0.05), "steps": (2, 102, -0.10), "check": (3, 103, 0.0)}


def x0(dtheta: float) -> np.ndarray:
    return np.array([0.0, 0.0, -2.2293, dtheta, 200.0, -205.3])


def main() -> None:
    folder = Path(__file__).with_name("data")
    for name, (u_seed, noise_seed, dtheta) in EXPERIMENTS.items():
        c = clean(TRUTH, x0(dtheta), voltages(u_seed, DURATION), DURATION)
        write_table(folder / f"{name}.csv", measured(c, noise_seed))
        print(f"wrote {folder / name}.csv")


if __name__ == "__main__":
    main()
