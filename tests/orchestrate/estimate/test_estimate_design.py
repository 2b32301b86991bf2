"""orchestrate estimate FILE --design: the candidates ranked by the Fisher information of
the free parameters at their starts. Expectation: the test FMU Lag (x' = (K u - x) / tau)
under a constant input from rest, whose output K u (1 - exp(-t / tau)) has the closed-form
sensitivities u (1 - exp(-t/tau)) and -K u t / tau^2 exp(-t/tau)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from orchestrate.errors import UserError
from orchestrate.estimate.design import rank
from orchestrate.estimate.spec import load_estimation

K, TAU, SIGMA = 2.0, 0.5, 0.01
ROOT = Path(__file__).resolve().parents[3]


def _analytic(u: float, t: np.ndarray) -> np.ndarray:
    """Fisher information of (K, tau) in physical units from the closed-form response."""
    e = np.exp(-t / TAU)
    jac = np.column_stack([u * (1 - e), -K * u * t / TAU ** 2 * e]) / SIGMA
    return jac.T @ jac


def _files(tmp_path: Path, lag: Path, amplitudes: dict[str, float],
           extra: dict[str, Any] | None = None) -> Path:
    for name, u in amplitudes.items():
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump({
            "fmus": {"lag": {"path": str(lag), "start": {"x": 0.0}}},
            "stimuli": {"lag.u": {"type": "constant", "value": u}},
            "experiment": {"start": 0.0, "stop": 1.0, "step": 0.01},
            "output": {"interval": 0.01}}))
    (tmp_path / "model.yaml").write_text(yaml.safe_dump({
        "fmus": {"lag": {"path": str(lag)}},
        "experiment": {"start": 0.0, "stop": 1.0, "step": 0.01}}))
    path = tmp_path / "design.yaml"
    path.write_text(yaml.safe_dump({
        "scenario": "model.yaml", "instance": "lag",
        "parameters": {"K": {"start": K, "min": 0.5, "max": 5.0},
                       "tau": {"start": TAU, "min": 0.05, "max": 3.0}},
        "candidates": [{"name": name, "scenario": f"{name}.yaml", "outputs": ["lag.x"],
                        "sigma": {"lag.x": SIGMA}} for name in amplitudes],
        **(extra or {})}, sort_keys=False))
    return path


def test_ranking_by_the_closed_form_information(tmp_path: Path,
                                                test_fmus: dict[str, Path]) -> None:
    path = _files(tmp_path, test_fmus["Lag"], {"small": 0.5, "large": 2.0, "unit": 1.0},
                  {"limits": {"lag.x": [-5.0, 5.0]}})
    spec, src = load_estimation(path)
    results = rank(spec, src)
    assert [r.name for r in results] == ["large", "unit", "small"]
    t = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 10)
    for r in results:
        u = {"small": 0.5, "large": 2.0, "unit": 1.0}[r.name]
        info = _analytic(u, t)
        cov = np.linalg.inv(info)
        scaled = info * np.outer([K, TAU], [K, TAU])
        assert r.log_det == pytest.approx(np.linalg.slogdet(scaled)[1], abs=1e-5)
        assert r.std["K"] == pytest.approx(np.sqrt(cov[0, 0]), rel=1e-5)
        assert r.std["tau"] == pytest.approx(np.sqrt(cov[1, 1]), rel=1e-5)
        corr = cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1])
        assert r.worst_correlation == pytest.approx(abs(corr), rel=1e-5)
        assert r.feasible and r.samples == t.size


def test_a_candidate_beyond_the_limits_is_ranked_last_and_says_where(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    # x = K u (1 - exp(-t / tau)) passes 1.5 at t = tau ln 4 for u = 1 (the larger one never)
    path = _files(tmp_path, test_fmus["Lag"], {"large": 2.0, "unit": 0.7},
                  {"limits": {"lag.x": [-1.5, 1.5]}})
    results = rank(*load_estimation(path))
    assert [r.name for r in results] == ["unit", "large"]
    [violation] = results[1].violations
    crossing = -TAU * np.log(1 - 1.5 / 4.0)
    assert violation.startswith("lag.x above 1.5 from t = ")
    assert float(violation.split("t = ")[1].split(" s")[0]) == pytest.approx(crossing, abs=0.011)


def test_segments_know_less_than_one_simulation(tmp_path: Path,
                                               test_fmus: dict[str, Path]) -> None:
    """Each segment's initial state free: a lower bound of the whole window's information
    (the state's value at a segment's start is learnt afresh)."""
    path = _files(tmp_path, test_fmus["Lag"], {"unit": 1.0})
    spec, src = load_estimation(path)
    whole = rank(spec, src)[0]
    doc = yaml.safe_load(path.read_text())
    doc["candidates"][0]["segment"] = 0.25
    path.write_text(yaml.safe_dump(doc))
    cut = rank(*load_estimation(path))[0]
    assert cut.log_det < whole.log_det
    assert all(cut.std[n] > whole.std[n] for n in ("K", "tau"))


def test_the_command_prints_the_ranking_and_writes_design_json(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    path = _files(tmp_path, test_fmus["Lag"], {"small": 0.5, "large": 2.0})
    done = subprocess.run([sys.executable, "-m", "orchestrate", "estimate", str(path),
                           "--design", "--out", str(tmp_path / "out")], cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "| 1 | large |" in done.stdout and "| 2 | small |" in done.stdout
    ranking = json.loads((tmp_path / "out" / "design.json").read_text())["ranking"]
    assert [r["name"] for r in ranking] == ["large", "small"]


def test_design_without_candidates_and_fit_without_experiments_are_user_errors(
        tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    path = _files(tmp_path, test_fmus["Lag"], {"unit": 1.0})
    done = subprocess.run([sys.executable, "-m", "orchestrate", "estimate", str(path),
                           "--out", str(tmp_path / "out")], cwd=ROOT, capture_output=True,
                          text=True)
    assert done.returncode == 2
    assert "nothing to fit" in done.stderr and "--design" in done.stderr
    assert "Traceback" not in done.stderr
    doc = yaml.safe_load(path.read_text())
    doc["candidates"][0]["sigma"] = {"lag.y": 0.01}
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(UserError, match=r"output lag\.x has no sigma"):
        load_estimation(path)
