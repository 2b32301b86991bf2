"""orchestrate.estimate on synthetic data made by the independent reference model: recovery
of the truth, interval coverage over many noise seeds, identifiability warnings, bounds,
validation experiments."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from helirig.reference.synthetic import measured
from orchestrate.estimate.fit import fit
from orchestrate.estimate.output import summary
from orchestrate.estimate.run import estimate_problem, outcome_of, run_estimation
from orchestrate.estimate.sensitivities import Bank
from tests.orchestrate.estimate.estimate_support import (
    experiment,
    problem_of,
    trajectory,
    write_case,
)

PRINTED = {"C1": 2.5e-5, "T1": 1.1, "D1": 2.9e-7, "C2": 1.58e-6, "T2": 0.33}
OFF = {"C1": 1.12, "T1": 0.85, "D1": 1.15, "C2": 0.90, "T2": 1.18}    # truth / printed


def _bounds(names: list[str]) -> dict[str, dict[str, float]]:
    return {n: {"start": PRINTED[n], "min": 0.4 * PRINTED[n], "max": 2.5 * PRINTED[n]}
            for n in names}


def _truth(names: list[str]) -> dict[str, float]:
    return {n: PRINTED[n] * OFF[n] for n in names}


def test_recovers_the_truth_within_one_percent_on_a_rich_experiment(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    names = list(PRINTED)
    truth = _truth(names)
    c = trajectory(tuple(truth.items()), 11, 20.0, 0.05)
    file = write_case(tmp_path, fmus, _bounds(names),
                      [(experiment("rich", "rich.csv"), c, 5)])
    outcome = outcome_of(estimate_problem(problem_of(file)))
    assert outcome.converged
    assert outcome.stats is not None
    by_name = {e.name: e for e in outcome.stats.estimates}
    for n in names:
        assert abs(by_name[n].value / truth[n] - 1) < 0.01, n
        assert by_name[n].ci95[0] < truth[n] < by_name[n].ci95[1], n
    assert abs(by_name["rich.dtheta"].value - 0.05) < 5e-3
    for signal in outcome.residuals["rich"].values():
        assert 0.9 < signal["rms_over_sigma"] < 1.1


def test_intervals_cover_the_truth_in_88_to_99_percent_of_noise_seeds(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    """60 noise seeds on one reference trajectory, each fitted by the real estimator on
    simulations of the FMU; 3 parameters and a free initial state: 240 intervals."""
    names = ["C1", "T1", "C2"]
    truth = {**_truth(names), "short.dtheta": -0.08}
    c = trajectory(tuple(_truth(names).items()), 21, 3.0, -0.08)
    file = write_case(tmp_path, fmus, _bounds(names),
                      [(experiment("short", "short.csv"), c, 0)])
    problem = problem_of(file)
    tgt = problem.target
    covered = total = 0
    with Bank(tgt.definition.model, tgt.iface, tgt.values, problem.parameters, 0.0,
              "heli") as bank:
        for seed in range(1000, 1060):
            data = measured(c, seed)
            problem.experiments[0].measured = np.column_stack([data["theta"], data["phi"]])
            outcome = outcome_of(fit(problem, bank))
            assert outcome.converged and outcome.stats is not None
            for e in outcome.stats.estimates:
                total += 1
                covered += e.ci95[0] <= truth[e.name] <= e.ci95[1]
    fraction = covered / total
    print(f"coverage {covered}/{total} = {fraction:.3f}")
    assert 0.88 <= fraction <= 0.99


def test_flags_k1_with_C1_when_only_the_thrust_matters(fmus: dict[str, Path],
                                                       tmp_path: Path) -> None:
    """Constant u1, only theta fitted, omega1's initial value free: the data see only
    C1·omega1², with omega1 = u1/k1 + (omega1(0) - u1/k1)·exp(-t/T1), so C1 ∝ k1² with
    omega1(0) ∝ 1/k1 leaves the fit unchanged: relative direction (2, 1, -1)/√6. (R1's
    reaction torque D1·omega1² would let phi, and through the centrifugal term theta, see
    k1: D1 = 0 in the truth and the scenario.)"""
    params = {"C1": {"start": 2.5e-5, "min": 1e-5, "max": 5e-5},
              "k1": {"start": 1.0e-2, "min": 0.5e-2, "max": 2e-2}}
    c = trajectory((("C1", 2.6e-5), ("k1", 1.05e-2), ("D1", 0.0)), 31, 4.0, 0.0,
                   constant_u1=2.0)
    start = {"theta": -2.2293, "dtheta": 0.0, "omega2": -205.3}
    entry = experiment("flat", "flat.csv", outputs=("theta",), free=("omega1",), start=start)
    file = write_case(tmp_path, fmus, params, [(entry, c, 3)], fixed={"D1": 0.0})
    outcome = outcome_of(estimate_problem(problem_of(file)))
    assert outcome.stats is not None
    flats = outcome.stats.flat_directions
    assert len(flats) == 1
    direction = np.array([flats[0]["C1"], flats[0]["k1"], flats[0]["flat.omega1"]])
    direction *= np.sign(direction[0])
    assert np.allclose(direction, np.array([2.0, 1.0, -1.0]) / np.sqrt(6.0), atol=0.02)
    assert any("not identifiable" in w and "k1" in w and "C1" in w
               for w in outcome.stats.warnings)


def test_a_bound_is_never_left_and_a_parameter_at_it_is_flagged(fmus: dict[str, Path],
                                                                 tmp_path: Path) -> None:
    names = ["C1", "T1"]
    truth = _truth(names)                       # T1 = 0.935: above the bound below
    c = trajectory(tuple(truth.items()), 41, 4.0)
    params = {"C1": {"start": 2.5e-5, "min": 1e-5, "max": 5e-5},
              "T1": {"start": 0.8, "min": 0.5, "max": 0.9}}
    file = write_case(tmp_path, fmus, params, [(experiment("b", "b.csv", free=()), c, 4)])
    outcome = outcome_of(estimate_problem(problem_of(file)))
    assert outcome.stats is not None
    t1 = next(e for e in outcome.stats.estimates if e.name == "T1")
    assert t1.value <= 0.9 and t1.at_bound == "upper"
    assert t1.ci95[1] == 0.9                    # one-sided: the bound closes it
    assert any("T1 is at its upper bound" in w for w in outcome.stats.warnings)


def test_validation_experiments_are_predicted_not_fitted(fmus: dict[str, Path],
                                                         tmp_path: Path) -> None:
    names = ["C1", "T1"]
    truth = _truth(names)
    fitted = trajectory(tuple(truth.items()), 51, 3.0)
    held = trajectory(tuple(truth.items()), 52, 3.0)
    file = write_case(tmp_path, fmus, _bounds(names),
                      [(experiment("a", "a.csv", free=()), fitted, 6),
                       (experiment("v", "v.csv", free=()), held, 7)], validation=["v"])
    problem = problem_of(file)
    first = outcome_of(estimate_problem(problem))
    problem.experiments[1].measured = problem.experiments[1].measured + 0.05  # spoil it
    second = outcome_of(estimate_problem(problem))
    assert first.stats is not None and second.stats is not None
    for a, b in zip(first.stats.estimates, second.stats.estimates, strict=True):
        assert a.value == b.value                 # the held-out data do not move the fit
    assert list(first.residuals) == ["a"] and list(first.validation) == ["v"]
    assert first.validation["v"]["heli.theta"]["rms_over_sigma"] < 1.2
    assert second.validation["v"]["heli.theta"]["rms_over_sigma"] > 20




def test_multistart_finds_the_global_fit_past_a_local_minimum(fmus: dict[str, Path],
                                                              tmp_path: Path) -> None:
    """The counterweight distance l_w from 20 s of swinging (truth 0.112 m): over all the
    data at once the cost falls from a start at 0.075 m towards the lower bound 0.0705 m (a
    local minimum at the bound, behind a ridge near 0.084 m); Latin-hypercube starts over the
    bounds reach the global one."""
    c = trajectory((("l_w", 0.112),), 71, 20.0, 0.0)
    params = {"l_w": {"start": 0.075, "min": 0.0705, "max": 0.119}}
    outcomes = {}
    for count in (0, 4):
        folder = tmp_path / f"ms{count}"
        folder.mkdir()
        file = write_case(folder, fmus, params, [(experiment("osc", "osc.csv", free=()), c, 8)],
                          method={"horizon": "full", "multistart": count, "seed": 0})
        outcomes[count] = outcome_of(estimate_problem(problem_of(file)))
    alone, several = outcomes[0].stats, outcomes[4].stats
    assert alone is not None and several is not None
    assert alone.estimates[0].at_bound == "lower"              # the local minimum
    assert abs(several.estimates[0].value / 0.112 - 1) < 0.01  # the global one
    costs = [s.cost for s in outcomes[4].fit.starts]
    assert len(costs) == 5 and outcomes[4].fit.best.cost == min(costs)
    assert max(costs) > 100 * min(costs)                       # some starts found the other
    assert outcomes[0].fit.best.cost > 100 * outcomes[4].fit.best.cost


def _cosim_only(fmu: Path, out: Path) -> Path:
    """The Helicopter with its Model Exchange interface taken out of modelDescription.xml: a
    Co-Simulation-only FMU."""
    import re
    import zipfile

    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                text, n = re.subn(r"<ModelExchange\b(?:[^>]*/>|.*?</ModelExchange>)\s*", "",
                                  text, flags=re.DOTALL)
                assert n == 1
                data = text.encode("utf-8")
            dst.writestr(item, data)
    return out


def test_a_cosimulation_only_fmu_is_fitted_by_finite_differences(fmus: dict[str, Path],
                                                                 tmp_path: Path) -> None:
    names = ["C1", "T1"]
    truth = _truth(names)
    c = trajectory(tuple(truth.items()), 81, 3.0, 0.03)
    cs_only = _cosim_only(fmus["Helicopter"], tmp_path / "HeliCS.fmu")
    file = write_case(tmp_path, {"Helicopter": cs_only}, _bounds(names),
                      [(experiment("cs", "cs.csv"), c, 9)])
    problem = problem_of(file)
    assert problem.target.iface.kind == "CoSimulation"
    outcome = outcome_of(estimate_problem(problem))
    assert outcome.converged and outcome.fit.method == "finite-differences"
    assert outcome.stats is not None
    for e in outcome.stats.estimates:
        expected = truth.get(e.name, 0.03)
        assert e.ci95[0] < expected < e.ci95[1], e.name


@pytest.mark.slow
def test_the_finite_differences_run_on_dask_workers_alike(fmus: dict[str, Path],
                                                          tmp_path: Path) -> None:
    from orchestrate.sweep.execute import dask_client

    names = ["C1", "T1"]
    c = trajectory(tuple(_truth(names).items()), 81, 3.0, 0.03)
    cs_only = _cosim_only(fmus["Helicopter"], tmp_path / "HeliCS.fmu")
    file = write_case(tmp_path, {"Helicopter": cs_only}, _bounds(names),
                      [(experiment("cs", "cs.csv"), c, 9)])
    problem = problem_of(file)
    here = estimate_problem(problem)
    with dask_client(2, None) as client:
        there = estimate_problem(problem, client)
    assert there.simulations == here.simulations
    assert np.array_equal(there.theta, here.theta)
    assert there.workers == 2 and "on 2 dask workers" in summary(outcome_of(there))


@pytest.mark.parametrize("jacobian", ["sensitivities", "finite-differences"])
def test_a_parameter_of_another_fmu_is_fitted_the_same_way(test_fmus: dict[str, Path],
                                                           tmp_path: Path,
                                                           jacobian: str) -> None:
    """The project's test FMU Lag (x' = (K u - x) / tau), its data from the exact solution
    for an input held between samples (not from the FMU), noise 0.01."""
    import yaml

    from orchestrate.estimate.data import write_table

    K, tau, x0, h = 2.6, 0.37, 0.3, 0.01
    rng = np.random.default_rng(5)
    t = np.round(np.arange(0.0, 4.0 + h / 2, h), 10)
    u = np.repeat(rng.uniform(-1.0, 1.0, t.size // 25 + 1), 25)[:t.size]
    x = np.empty(t.size)
    x[0] = x0
    for k in range(t.size - 1):
        x[k + 1] = K * u[k] + (x[k] - K * u[k]) * np.exp(-h / tau)
    write_table(tmp_path / "lag.csv", {"time": t, "u": u, "x": x + rng.normal(0, 0.01, t.size)})
    (tmp_path / "lag.yaml").write_text(yaml.safe_dump({
        "fmus": {"lag": {"path": str(test_fmus["Lag"])}},
        "experiment": {"start": 0.0, "stop": 1.0, "step": 0.01}}))
    (tmp_path / "fit.yaml").write_text(yaml.safe_dump({
        "scenario": "lag.yaml", "instance": "lag",
        "parameters": {"K": {"start": 1.5, "min": 0.5, "max": 5.0},
                       "tau": {"start": 0.8, "min": 0.05, "max": 3.0}},
        "experiments": [{"name": "steps", "data": "lag.csv", "inputs": {"lag.u": "u"},
                         "outputs": {"lag.x": "x"}, "sigma": {"lag.x": 0.01},
                         "start": {"x": x0}}],
        "method": {"jacobian": jacobian}}, sort_keys=False))
    outcome, files = run_estimation(tmp_path / "fit.yaml", tmp_path / "out", report=True)
    assert outcome.converged and outcome.fit.method == jacobian
    page = (tmp_path / "out" / "report.html").read_text()
    assert tmp_path / "out" / "report.html" in files and "fit_steps.png" in {f.name for f in files}
    assert "tau" in page and "data:image/png;base64," in page
    assert outcome.stats is not None
    for e, truth in zip(outcome.stats.estimates, (K, tau), strict=True):
        assert e.ci95[0] < truth < e.ci95[1], e.name
        assert abs(e.value / truth - 1) < 0.02, e.name


def test_multiple_shooting_reaches_single_shootings_optimum(fmus: dict[str, Path],
                                                            tmp_path: Path) -> None:
    """10 s of data in four segments of 2.5 s: free segment states joined by continuity
    residuals give the parameters, the free initial state and the intervals of the single
    shooting fit (the segment states are not reported)."""
    names = ["C1", "T1", "C2"]
    c = trajectory(tuple(_truth(names).items()), 11, 10.0, 0.05)
    results = {}
    for shooting, method in (("single", {}), ("multiple", {"shooting": "multiple",
                                                           "segment": 2.5})):
        folder = tmp_path / shooting
        folder.mkdir()
        file = write_case(folder, fmus, _bounds(names),
                          [(experiment("rich", "rich.csv"), c, 5)], method=method)
        results[shooting] = outcome_of(estimate_problem(problem_of(file)))
    single, multiple = results["single"], results["multiple"]
    assert multiple.converged and single.stats is not None and multiple.stats is not None
    assert [e.name for e in multiple.stats.estimates] == [e.name for e in single.stats.estimates]
    assert multiple.fit.simulations > 4 * len(multiple.fit.starts)   # segments were simulated
    for a, b in zip(single.stats.estimates, multiple.stats.estimates, strict=True):
        assert abs(b.value - a.value) < 1e-3 * a.std, a.name
        assert abs(b.std / a.std - 1) < 0.01, a.name
    assert abs(multiple.fit.best.cost / single.fit.best.cost - 1) < 1e-6


def test_points_the_fmu_rejects_are_data_not_crashes(fmus: dict[str, Path],
                                                     tmp_path: Path) -> None:
    """h = 0 (with J_A = 0) makes the azimuth inertia vanish: the FMU refuses to initialise.
    At such a trial point the residuals are not finite (the trust region rejects it); a start
    there is reported and skipped, and the other starts still fit."""
    from orchestrate.estimate.fit import Objective

    c = trajectory((("h", 0.0330),), 91, 3.0)
    params = {"h": {"start": 0.0, "min": 0.0, "max": 0.06}}
    file = write_case(tmp_path, fmus, params, [(experiment("z", "z.csv", free=()), c, 2)],
                      method={"multistart": 2, "seed": 3})
    problem = problem_of(file)
    tgt = problem.target
    with Bank(tgt.definition.model, tgt.iface, tgt.values, problem.parameters, 0.0,
              "heli") as bank:
        objective = Objective(problem, bank, 1e-10)
        scale = problem.free[0].scale
        assert np.all(np.isnan(objective.residuals(np.array([0.0]))))
        assert np.all(np.isfinite(objective.residuals(np.array([0.03 / scale]))))
    outcome = outcome_of(estimate_problem(problem))
    first = outcome.fit.starts[0]
    assert first.theta is None and "cannot be simulated" in first.message
    assert outcome.converged and outcome.stats is not None
    assert abs(outcome.stats.estimates[0].value / 0.0330 - 1) < 0.01


def test_the_growing_horizon_starts_short_on_short_experiments() -> None:
    """Windows of 2.5 s (too short for 2.5 s to grow) are fitted over 0.5 s, 1 s, then all;
    20 s of data over 2.5 s, 5 s, 10 s, then all; horizon_start sets the first window."""
    from types import SimpleNamespace

    from orchestrate.estimate.fit import windows
    from orchestrate.estimate.spec import Method

    def problem(length: float, **method: Any) -> Any:
        times = np.linspace(3.0, 3.0 + length, round(length / 0.01) + 1)
        return SimpleNamespace(spec=SimpleNamespace(method=Method(**method)),
                               fitted=[SimpleNamespace(times=times)])

    assert windows(problem(2.5)) == pytest.approx([0.5, 1.0, np.inf])
    assert windows(problem(20.0)) == [2.5, 5.0, 10.0, np.inf]
    assert windows(problem(20.0, horizon_start=4.0)) == [4.0, 8.0, np.inf]
    assert windows(problem(2.5, horizon="full")) == [np.inf]
