"""helirig.identify: the unknown rig and its closed loop (the reference model with end stops
in a loop with Controller.fmu and SensorNoise.fmu), the LQG designed on given parameters.
Expectations: orchestrate's co-simulation of the FMUs (the loop's semantics), the
reference model's steady state (22), the robustness campaign's draws."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import scenarios_with_fmus

from helirig.design import lqg
from helirig.design.scenario import phi_reference, theta_reference
from helirig.identify.loop import closed_loop
from helirig.identify.rig import WORKED, campaign_rigs
from helirig.reference import model as rm
from orchestrate import run_scenario, scenario_from_dict
from orchestrate.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[2]


def test_the_loop_on_the_reference_model_is_orchestrates_loop_on_the_fmus(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    """Take-off from rest on the stop, the θ square wave's first step: the loop around the
    reference model equals orchestrate's co-simulation of Helicopter.fmu (end stops on,
    the same parameters), SensorNoise.fmu and Controller.fmu, up to the plants' integration
    error (states 1e-10, FMU against reference, docs/model.md)."""
    doc = yaml.safe_load((ROOT / "scenarios" / "closed_loop.yaml").read_text())
    for name, entry in doc["fmus"].items():
        entry["path"] = str(fmus[{"heli": "Helicopter", "sensor": "SensorNoise",
                                  "ctrl": "Controller"}[name]])
    p = WORKED.plant
    doc["fmus"]["heli"]["parameters"] = {
        **{n: getattr(p, n) for n in ("l_w", "C1", "C2", "T1", "T2")},
        "corrected": True, "end_stops": True}
    doc["fmus"]["heli"]["start"] = {"phi": 0.0, "dphi": 0.0, "theta": -0.98, "dtheta": 0.0,
                                    "omega1": 0.0, "omega2": 0.0}
    doc["fmus"]["sensor"]["parameters"]["seed"] = WORKED.seed
    doc["fmus"]["ctrl"]["parameters"]["rotors_at_rest"] = True
    doc["experiment"]["stop"] = 17.0
    doc["output"] = {"interval": 0.01, "dir": str(tmp_path), "plot": False}
    result = run_scenario(scenario_from_dict(doc, name="loop"), plot=False)
    assert result.ok
    data = result.data
    log = closed_loop(WORKED, theta_reference, phi_reference, 17.0, {"rotors_at_rest": True},
                      build=fmus["Helicopter"].parent)
    assert log.on_stop[50] == -1 and log.x[-1, 2] < -0.4      # rested, took off, stepped
    for j, name in enumerate(("phi", "dphi", "theta", "dtheta")):
        assert np.max(np.abs(data[f"heli.{name}"] - log.x[:, j])) < 1e-6, name
    assert np.max(np.abs(data["ctrl.u1"] - log.u[:, 0])) < 1e-6
    assert np.max(np.abs(data["sensor.phi_meas"] - log.meas[:, 1])) < 1e-6


def test_campaign_rigs_are_the_robustness_campaigns_draws(fmus, tmp_path) -> None:
    rigs = campaign_rigs(count=5)
    sweep = load_sweep(scenarios_with_fmus(fmus, tmp_path) / "sweep_campaign_pid.yaml")
    by_run = {r.index: r.values for r in sweep.runs}
    for i in (0, 3):
        for corrected, offset in ((False, 0), (True, 100)):
            rig = rigs[5 * corrected + i]
            values = by_run[offset + i]
            assert rig.plant.corrected is corrected
            assert rig.seed == values["sensor.seed"]
            for name in ("l_w", "C1", "C2", "T1", "T2"):
                assert getattr(rig.plant, name) == values[f"heli.{name}"]


def test_lqg_designed_on_given_parameters_holds_their_hover(
        helicopter_fmu: Path, tmp_path: Path) -> None:
    """--parameters: the linear model is taken at the steady state of the plant with those
    parameters (the reference model's hover (22)), and the parameter set carries them as the
    controller's model."""
    chosen = {"l_w": 0.105, "C1": 2.2e-5, "C2": 1.817e-6, "T1": 1.21, "T2": 0.3036,
              "corrected": True}
    path = tmp_path / "parameters.yaml"
    path.write_text(yaml.safe_dump({"parameters": chosen}))
    model = lqg.read_parameters(path)
    m = lqg.hover_model(helicopter_fmu, parameters=model)
    w1, w2, u1, u2 = rm.hover(rm.Params().replace(**chosen), 0.0)
    assert m.u0 == pytest.approx([u1, u2], rel=1e-8)
    assert m.x0[4:] == pytest.approx([w1, w2], rel=1e-8)
    text = lqg.parameter_yaml(lqg.design_at(m), "test", model)
    written = yaml.safe_load(text)["parameters"]
    assert {k: written[k] for k in chosen} == chosen and written["mode"] == 1


@pytest.mark.parametrize("content", ["parameters: [1, 2]\n", "l_w: 0.1\n", ": :\n"])
def test_a_parameter_file_that_is_none_is_refused_naming_it(tmp_path: Path,
                                                            content: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    with pytest.raises(ValueError, match=f"--parameters {path}"):
        lqg.read_parameters(path)


def test_worked_rig_is_the_issues_rig() -> None:
    p, n = WORKED.plant, rm.Params()
    assert p.corrected and p.l_w == 0.105
    assert [getattr(p, k) / getattr(n, k) for k in ("C1", "C2", "T1", "T2")] == \
        pytest.approx([0.88, 1.15, 1.10, 0.92])
    assert not math.isclose(p.C1, n.C1)


def test_the_estimation_files_are_valid_and_cut_the_record_into_windows(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    from helirig.identify.experiment import (
        WINDOWS,
        estimation_file,
        plant_scenario,
        start_guess,
        write_data,
    )
    from helirig.identify.loop import Log
    from orchestrate.estimate.problem import build_problem
    from orchestrate.estimate.spec import load_estimation

    t = np.round(np.arange(0.0, 24.0 + 1e-9, 0.01), 10)
    rng = np.random.default_rng(3)
    u = np.column_stack([3.0 + 0.1 * rng.standard_normal(t.size), np.full(t.size, -4.0)])
    meas = 0.01 * rng.standard_normal((t.size, 2))
    log = Log(t, np.zeros((t.size, 6)), u, meas, np.zeros((t.size, 2)),
              np.zeros(t.size, dtype=np.int64))
    data = write_data(log, tmp_path / "data" / "experiment.csv")
    scenario = tmp_path / "plant.yaml"
    scenario.write_text(yaml.safe_dump(plant_scenario(True, start_guess(log, 3.0),
                                                      fmus["Helicopter"].parent)))
    path = tmp_path / "estimate.yaml"
    path.write_text(yaml.safe_dump(estimation_file(data, scenario, log, tmp_path)))
    problem = build_problem(*load_estimation(path))
    assert [e.name for e in problem.experiments] == [f"w{i:02d}" for i in range(len(WINDOWS))]
    for e, (t0, t1) in zip(problem.experiments, WINDOWS, strict=True):
        assert e.times[0] == pytest.approx(t0) and e.times[-1] == pytest.approx(t1)
        k = round(t0 / 0.01)
        # every window starts at its own guess: the measured angles at its first sample
        assert e.x0[2] == meas[k, 0] and e.x0[0] == meas[k, 1]
        assert len(e.free) == 6
    # rotor guess: the first-order motor model, here from a constant u2 = -4 V from rest
    w2 = problem.experiments[-1].x0[5]
    t0 = WINDOWS[-1][0]
    assert w2 == pytest.approx(-4.0 / 1.39e-2 * (1 - math.exp(-t0 / 0.33)), rel=1e-3)


def test_the_chirp_is_the_scenarios_table_stimulus() -> None:
    from helirig.identify.experiment import CHIRP, chirp_reference
    from orchestrate.scenario.stimuli import TableStimulus, load_table

    ref = chirp_reference()
    stimulus = TableStimulus(type="table", file=str(CHIRP), interpolation="hold")
    t = np.round(np.arange(0.0, 60.0, 0.01), 10)
    table = load_table(CHIRP, None, None)
    expected = stimulus.evaluate(t, table)
    assert np.array_equal([ref(x) for x in t], expected)


def test_campaign_rigs_with_their_true_model_meet_every_target(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    """The campaign's short version without the fit (CI): on a printed and a corrected rig
    of the campaign's draws, the LQG redesigned on the rig's true parameters and reading
    meets every target from a take-off; the printed-model LQG misses the coupling on the
    corrected rig (the lever arm it does not know)."""
    from helirig.design.closed_loop_figures import figures
    from helirig.identify.campaign import run_on_rig
    from helirig.identify.rig import UNCERTAIN
    from helirig.identify.targets import meets_all, met
    from helirig.identify.worked import LQG_PRINTED, LQG_TAKEOFF, redesign

    build = fmus["Helicopter"].parent
    rigs = campaign_rigs(count=2)
    for rig in (rigs[0], rigs[3]):
        truth: dict[str, float | bool] = dict(rig.truth())
        truth["corrected"] = rig.plant.corrected
        path = tmp_path / f"{rig.name}.yaml"
        path.write_text(yaml.safe_dump({"parameters": truth}))
        design = redesign(path, tmp_path / f"{rig.name}_lqg.yaml", fmus["Helicopter"])
        assert {k: design[k] for k in (*UNCERTAIN, "corrected")} == truth
        figs = figures(run_on_rig(rig, {**design, **LQG_TAKEOFF}, tmp_path / rig.name, build))
        assert meets_all(figs), {k: v for k, v in met(figs).items() if not v}
    printed = figures(run_on_rig(rigs[3], LQG_PRINTED, tmp_path / "printed", build))
    assert rigs[3].plant.corrected and printed["phi disturbance [mrad]"] > 5.0
