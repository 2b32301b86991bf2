"""Where a sweep's runs start (start_from, docs/sweeps.md): each run at its own trim point,
trimmed with its own parameters inside the worker; or at rest on the lower end stop with
the rotors still. Expectations come from the report's steady-state equations (22) and from
the end stops' semantics (docs/model.md), not from the code under test."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from support import scenarios_with_fmus

from orchestrate.errors import UserError
from orchestrate.sweep import load_sweep, run_sweep

# Table 1, printed reading
L1, L2, M_L, H, M_W, M1, M2 = 0.1995, 0.1743, 0.280, 0.0298, 0.158, 0.3792, 0.1739
K1, C2, D1, D2, G = 1.00e-2, 1.58e-6, 2.90e-7, 1.76e-7, 9.81


def _hover_omega1(l_w: float, c1: float) -> float:
    """Rotor 1's speed holding the printed arm level (theta = 0): with tau_phi = 0,
    omega2|omega2| = -D1 omega1^2 / (l2 C2), and tau_theta = m g l_c (22)."""
    mlc = M_L * (L1 - L2) + M1 * L1 - M2 * L2 - M_W * l_w      # m l_c, as printed (27)
    return math.sqrt(G * mlc / (L1 * c1 - D2 * D1 / (L2 * C2)))


def _write(folder: Path, base: dict[str, Any], sweep: dict[str, Any]) -> Path:
    (folder / "base.yaml").write_text(yaml.safe_dump(base, sort_keys=False))
    path = folder / "sweep.yaml"
    path.write_text(yaml.safe_dump({"base": "base.yaml", **sweep}, sort_keys=False))
    return path


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _alone(fmu: Path, stop: float = 1.0) -> dict[str, Any]:
    """The helicopter alone, inputs at their start values (not stimulated, not connected),
    starting from the FMU's own start values."""
    return {"fmus": {"heli": {"path": str(fmu)}},
            "experiment": {"stop": stop, "step": 0.01}}


TRIM = {"instance": "heli", "fix": {"theta": 0.0, "phi": 0.0, "dphi": 0.0, "dtheta": 0.0},
        "free": ["u1", "u2", "omega1", "omega2"]}
METRICS = [{"name": "theta_dev", "kind": "peak_abs", "signal": "heli.theta"},
           {"name": "omega1_end", "kind": "final_value", "signal": "heli.omega1"},
           {"name": "u1_end", "kind": "final_value", "signal": "heli.u1"}]


def test_every_draw_starts_at_its_own_trim_point(tmp_path: Path,
                                                 helicopter_fmu: Path) -> None:
    path = _write(tmp_path, _alone(helicopter_fmu),
                  {"samples": {"count": 4, "seed": 3, "parameters": {
                      "heli.l_w": {"uniform": [0.0705, 0.119]},
                      "heli.C1": {"uniform": [2.0e-5, 3.0e-5]}}},
                   "start_from": "trim", "trim": TRIM, "metrics": METRICS})
    result = run_sweep(path, workers=0, out_dir=tmp_path / "out")
    assert result.ok, result.summary()
    rows = _rows(result.csv)
    omegas = []
    for row in rows:
        expected = _hover_omega1(float(row["heli.l_w"]), float(row["heli.C1"]))
        omegas.append(expected)
        # the run holds its own hover: rotor speed as (22) says, voltage k1 omega1, the arm
        # still level after 1 s of the unstable open loop
        assert float(row["omega1_end"]) == pytest.approx(expected, rel=1e-7)
        assert float(row["u1_end"]) == pytest.approx(K1 * expected, rel=1e-7)
        assert float(row["theta_dev"]) < 1e-6
    assert max(omegas) - min(omegas) > 10.0    # the draws really differ


def test_trim_start_on_dask_workers_gives_the_same_table(tmp_path: Path,
                                                         helicopter_fmu: Path) -> None:
    path = _write(tmp_path, _alone(helicopter_fmu, 0.5),
                  {"grid": {"heli.l_w": [0.0705, 0.09, 0.119]},
                   "start_from": "trim", "trim": TRIM, "metrics": METRICS})
    here = run_sweep(path, workers=0, out_dir=tmp_path / "here")
    there = run_sweep(path, workers=2, out_dir=tmp_path / "there", progress=False)
    assert here.ok and there.ok
    assert here.csv is not None and there.csv is not None
    assert here.csv.read_bytes() == there.csv.read_bytes()


def test_a_draw_whose_trim_fails_is_a_row_with_the_reason(tmp_path: Path,
                                                          helicopter_fmu: Path) -> None:
    # u1 bounded to [0, 1] V: the light arm (l_w = 0.119) is not held by less than 2.5 V
    trim = {**TRIM, "bound": {"u1": [0.0, 1.0]}}
    path = _write(tmp_path, _alone(helicopter_fmu, 0.1),
                  {"grid": {"heli.l_w": [0.119]}, "start_from": "trim", "trim": trim,
                   "metrics": METRICS})
    result = run_sweep(path, workers=0, out_dir=tmp_path / "out")
    [row] = _rows(result.csv)
    assert row["status"] == "error"
    assert row["error"].startswith("start_from trim: trim of heli: bound violated")
    assert math.isnan(float(row["omega1_end"]))


def test_rest_on_the_lower_stop_with_the_rotors_still(tmp_path: Path,
                                                     helicopter_fmu: Path) -> None:
    base = _alone(helicopter_fmu, 2.0)
    # the base starts elsewhere (level, rotors turning): start_from rest replaces that
    base["fmus"]["heli"]["start"] = {"theta": 0.3, "omega1": 250.0, "omega2": -100.0}
    path = _write(tmp_path, base, {
        "grid": {"heli.theta_min": [-0.98, -0.9]}, "start_from": "rest",
        "rest": {"instance": "heli"},
        "metrics": [{"name": "theta_lo", "kind": "min", "signal": "heli.theta"},
                    {"name": "theta_hi", "kind": "max", "signal": "heli.theta"},
                    {"name": "omega1_hi", "kind": "peak_abs", "signal": "heli.omega1"},
                    {"name": "on_stop", "kind": "final_value", "signal": "heli.on_stop"}]})
    result = run_sweep(path, workers=0, out_dir=tmp_path / "out")
    assert result.ok, result.summary()
    for row in _rows(result.csv):
        stop = float(row["heli.theta_min"])
        # no voltage: the rotors stay still and the arm lies on its stop the whole run
        assert float(row["theta_lo"]) == stop and float(row["theta_hi"]) == stop
        assert float(row["omega1_hi"]) == 0.0
        assert float(row["on_stop"]) == -1.0


@pytest.mark.parametrize(("extra", "message", "place"), [
    ({"start_from": "trim"}, "start_from: trim needs a trim: mapping", ":"),
    ({"trim": TRIM}, "trim: given, but start_from is not set", ":"),
    ({"start_from": "trim", "trim": {**TRIM, "free": ["u1", "omega7"]}},
     "trim.free: heli (Helicopter.fmu) has no state or input 'omega7'", ":"),
    ({"start_from": "trim", "trim": {**TRIM, "fix": {"l_w": 0.1}}},
     "trim.fix: l_w is a parameter of heli", ":"),
    ({"start_from": "rest", "rest": {"instance": "hely"}},
     "instance: the base scenario has no instance 'hely'", ":"),
    ({"start_from": "launch"}, "start_from", ":"),
])
def test_mistakes_in_the_start_are_user_errors_with_the_place(
        tmp_path: Path, helicopter_fmu: Path, extra: dict[str, Any], message: str,
        place: str) -> None:
    path = _write(tmp_path, _alone(helicopter_fmu),
                  {"grid": {"heli.l_w": [0.09]}, "metrics": METRICS, **extra})
    with pytest.raises(UserError) as info:
        load_sweep(path)
    assert message in info.value.message
    assert str(info.value.where).startswith(str(path) + place)


def test_the_takeoff_campaign_draws_the_robustness_campaigns_rigs(fmus, tmp_path) -> None:
    scenarios = scenarios_with_fmus(fmus, tmp_path)
    takeoff = load_sweep(scenarios / "sweep_takeoff_lqg.yaml")
    robustness = load_sweep(scenarios / "sweep_campaign_lqg.yaml")
    assert takeoff.start is not None and takeoff.start.kind == "rest"
    assert len(takeoff.runs) == len(robustness.runs) == 200
    for a, b in zip(takeoff.runs, robustness.runs, strict=True):
        assert {k: v for k, v in a.values.items() if not k.startswith("ctrl.")} == b.values
