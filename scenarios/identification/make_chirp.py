"""Writes chirp.csv, the theta reference of takeoff_chirp.yaml: 0 during the take-off (to
8 s), then a chirp between 0 and -0.4 rad whose frequency rises linearly from 0.05 Hz at 8 s
to 0.5 Hz at 60 s, every 10 ms.  python scenarios/identification/make_chirp.py"""

from pathlib import Path

import numpy as np

t = np.round(np.arange(0.0, 60.0 + 1e-9, 0.01), 10)
f0, f1, t0, t1 = 0.05, 0.5, 8.0, 60.0
tau = np.clip(t - t0, 0.0, None)
phase = 2.0 * np.pi * (f0 * tau + 0.5 * (f1 - f0) / (t1 - t0) * tau ** 2)
theta = np.where(t < t0, 0.0, -0.2 * (1.0 - np.cos(phase)))
rows = zip(t.tolist(), theta.tolist(), strict=True)
lines = ["time,theta_ref", *(f"{a!r},{b!r}" for a, b in rows)]
Path(__file__).with_name("chirp.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
