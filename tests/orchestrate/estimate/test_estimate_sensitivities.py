"""The forward sensitivities of orchestrate.estimate against central differences of whole
simulations (the FMU re-initialised at p ± h and simulated at a tight tolerance), on every
column (parameters and a free initial state), both readings of the model, several parameter
sets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrate.control.target import target
from orchestrate.estimate.sensitivities import Bank, Experiment
from tests.support import scenario_file

NAMES = ["C1", "T1", "k1", "D1", "C2", "l_w", "h"]
FD_STEP = 1e-5          # relative; the truncation error of the differences is ~1e-7 here
TIGHT = 1e-13


def _experiment(tgt, duration: float = 4.0) -> Experiment:
    t = np.round(np.arange(0.0, duration + 0.005, 0.01), 10)
    u = np.column_stack([2.0 + 0.4 * np.sign(np.sin(1.7 * t)), -2.854 - 0.3 * (t > 2.0)])
    m = tgt.definition.model
    return Experiment(t, u, [m.variables["theta"].vr, m.variables["phi"].vr])


@pytest.mark.parametrize("corrected", [False, True])
def test_sensitivities_match_central_differences_of_simulations(
        fmus: dict[str, Path], tmp_path: Path, corrected: bool) -> None:
    tgt = target(scenario_file("open_loop", fmus, tmp_path,
                               **{"fmus/heli/parameters": {"corrected": corrected}}), "heli")
    model = tgt.definition.model
    params = [model.variables[n] for n in NAMES]
    printed = np.array([float(v.start_value) for v in params])
    exp = _experiment(tgt)
    rng = np.random.default_rng(7)
    worst = 0.0
    with Bank(model, tgt.iface, tgt.values, params, 0.0, "heli") as bank, \
            Bank(model, tgt.iface, tgt.values, params, 0.0, "plain",
                 sensitivities=False) as plain:
        for _ in range(3):                       # parameter sets off the printed values
            p = printed * rng.uniform(0.8, 1.2, printed.size)
            x0 = tgt.x0.copy()
            x0[3] = rng.uniform(-0.2, 0.2)         # dtheta, the free initial state
            scales = np.abs(p)
            s0 = np.zeros((6, len(p) + 1))
            s0[3, -1] = 1.0
            bank.set(p, x0, tgt.u0)
            sens = bank.simulate(exp, x0, s0, scales).dy
            for k in range(len(p) + 1):
                ys = []
                for sign in (1.0, -1.0):
                    q, x = p.copy(), x0.copy()
                    if k < len(p):
                        q[k] += sign * FD_STEP * p[k]
                        step = 2 * FD_STEP       # in the scaled parameter p / |p|
                    else:
                        x[3] += sign * FD_STEP
                        step = 2 * FD_STEP
                    plain.set(q, x, tgt.u0)
                    ys.append(plain.simulate(exp, x, None, scales, TIGHT, TIGHT).y)
                fd = (ys[0] - ys[1]) / step
                for j in range(2):               # each output's column
                    error = np.max(np.abs(fd[:, j] - sens[:, j, k])) / np.max(
                        np.abs(sens[:, j, k]))
                    worst = max(worst, error)
                    assert error <= 1e-5, [*NAMES, "dtheta0"][k]
    print(f"worst relative error (corrected={corrected}): {worst:.2e}")
