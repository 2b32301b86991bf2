"""FMI 3.0 Co-Simulation FMUs through orchestrate.fmi.v3: the test-only Gain3.fmu
(tests/data/orchestrate/fmi3/gain3.c, built against fmpy's FMI 3.0 headers) alone and mixed
with the FMI 2.0 Probe.fmu, in both step loops, against fmpy.simulate_fmu and hand-computed
values; requested termination (terminateSimulation), Discard and its retry; what is refused."""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from orchestrate import UserError, run_scenario, scenario_from_dict
from orchestrate.control.evaluator import NotLinearizable, interface
from orchestrate.fmi.description import FmuFileError, read_model
from orchestrate.fmi.info import describe
from orchestrate.run.recorder import read_csv
from tests.data.orchestrate import helpers

H = 0.01


@pytest.fixture(scope="module")
def gain3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_fmi3(tmp_path_factory.mktemp("gain3"))


@pytest.fixture(scope="module")
def probe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def _run(data: dict, tmp: Path, name: str, loop: str):
    output = {**data.get("output", {}), "dir": str(tmp / f"{name}_{loop}"), "plot": False}
    scenario = scenario_from_dict({**data, "output": output}, base_dir=tmp)
    return run_scenario(scenario, loop=loop)


def _both(data: dict, tmp: Path, name: str):
    """The run with the C loop and the Python loop; their CSV files are byte-identical."""
    c, py = _run(data, tmp, name, "c"), _run(data, tmp, name, "python")
    assert c.loop == "c" and py.loop == "python"
    assert c.csv.read_bytes() == py.csv.read_bytes()
    return c


def _alone(gain3: Path, **parameters: object) -> dict:
    return {"fmus": {"g": {"path": str(gain3), "parameters": {"k": 3.0, **parameters}}},
            "stimuli": {"g.u": {"type": "sine", "amplitude": 1.0, "frequency": 1.0},
                        "g.ni": {"type": "step", "time": 0.5, "after": 4},
                        "g.bi": {"type": "square", "period": 0.2, "first": 0, "second": 1}},
            "experiment": {"stop": 1.0, "step": H}}


def test_the_description_of_an_fmi3_fmu_is_version_free(gain3):
    model = read_model(gain3)
    assert model.fmi_version == "3.0"
    types = {v.name: v.type for v in model.variables.values()}
    assert types["u"] == "Real" and types["ni"] == "Integer" and types["bi"] == "Boolean"
    assert types["big"] == "Int64" and types["label"] == "String"
    assert model.moves(model.variables["bo"]) and model.moves(model.variables["big"])
    assert not model.moves(model.variables["label"])
    assert model.capabilities is not None and model.capabilities.can_get_and_set_state
    assert model.depends["y"] == ("u",) and model.depends["x"] == ()


def test_gain3_alone_agrees_with_fmpy_and_with_the_hand_computed_values(gain3, tmp_path):
    result = _both(_alone(gain3, label="hello"), tmp_path, "alone")
    data = read_csv(result.csv)
    n = round(1.0 / H)
    t = np.arange(n + 1) * H
    u = np.sin(2 * math.pi * t)
    # by hand: y read after the step from t_k is k*u(t_k); x(t_k+1) = x(t_k) + h*u(t_k)
    np.testing.assert_allclose(data["g.y"][1:], 3.0 * u[:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(data["g.x"][1:], np.cumsum(H * u[:-1]), rtol=0, atol=1e-12)
    assert list(data["g.steps"]) == list(range(n + 1))
    assert list(data["g.no"][1:]) == [12 if tk >= 0.5 - 1e-9 else 0 for tk in t[:-1]]
    bi = np.array([(tk / 0.2 - math.floor(tk / 0.2 + 1e-9)) >= 0.5 - 1e-9 for tk in t])
    assert list(data["g.bi"]) == list(bi) and list(data["g.bo"][1:]) == list(~bi[:-1])
    # fmpy.simulate_fmu on the same FMU with the same inputs
    table = np.zeros(n + 1, dtype=[("time", float), ("u", float), ("ni", np.int32),
                                   ("bi", np.bool_)])
    table["time"], table["u"], table["ni"] = t, u, np.where(t >= 0.5 - 1e-9, 4, 0)
    table["bi"] = bi
    ref = fmpy.simulate_fmu(str(gain3), start_time=0.0, stop_time=1.0, step_size=H,
                            output_interval=H, input=table, start_values={"k": 3.0},
                            output=["y", "x", "no", "steps", "bo"])
    assert len(ref) == len(data)
    for name in ("y", "x", "no", "steps", "bo"):
        np.testing.assert_allclose(data[f"g.{name}"], ref[name], rtol=0, atol=1e-12)
    assert "label = hello" in result.log.read_text(encoding="utf-8")


def test_a_system_of_fmi2_and_fmi3_fmus(gain3, probe, tmp_path):
    data = {"fmus": {"p": {"path": str(probe), "parameters": {"gain": 2.0}},
                     "g": {"path": str(gain3)}},
            "connections": ["p.y -> g.u", "p.ko -> g.ni", "p.bo -> g.bi"],
            "stimuli": {"p.u": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 1.0},
                        "p.ki": {"type": "step", "time": 0.3, "after": 5},
                        "p.bi": {"type": "step", "time": 0.4, "after": 1}},
            "experiment": {"stop": 1.0, "step": H}}
    for algorithm in ("gauss-seidel", "jacobi"):
        result = _both({**data, "algorithm": algorithm}, tmp_path, f"mixed_{algorithm}")
        rows = read_csv(result.csv)
        t = rows["time"]
        ramp = np.clip(t, 0.0, 1.0)
        # Gauss-Seidel: p before g, so g steps from t_k with p.y = 2*ramp(t_k) of this step;
        # Jacobi: g gets p's outputs read at t_k (after p's previous step: one step late)
        seen = 2.0 * ramp[:-1] if algorithm == "gauss-seidel" else np.r_[0.0, 2.0 * ramp[:-2]]
        np.testing.assert_allclose(rows["g.y"][1:], 2.0 * seen, rtol=0, atol=1e-12)
        ki = np.where(t[:-1] >= 0.3 - 1e-9, 5, 0)
        got = ki if algorithm == "gauss-seidel" else np.r_[0, ki[:-1]]
        assert list(rows["g.no"][1:]) == list(6 * got)
        pbi = t[:-1] >= 0.4 - 1e-9                 # g.bo = !g.bi = !p.bo = p.bi
        seen_b = pbi if algorithm == "gauss-seidel" else np.r_[False, pbi[:-1]]
        assert list(rows["g.bo"][1:]) == list(seen_b)


def test_terminate_simulation_ends_the_run_as_a_requested_termination(gain3, tmp_path):
    result = _both(_alone(gain3, t_end=0.505), tmp_path, "term")
    assert result.status == "terminated" and result.failure is None
    ended = result.termination
    assert ended is not None and ended.instance == "g" and ended.time == pytest.approx(0.5)
    assert "terminateSimulation" in str(ended)
    data = read_csv(result.csv)
    assert data["time"][-1] == pytest.approx(0.5)


def test_a_discarded_fmi3_step_is_rolled_back_and_retried(gain3, tmp_path):
    refused = _both(_alone(gain3, discard_at=0.3, h_max=0.006), tmp_path, "refused")
    assert refused.ok and refused.retries == 70    # every step from 0.3 on, once
    rows = read_csv(refused.csv)
    # by hand: before 0.3 one Euler step of h per macro step; from 0.3 on two of h/2, the
    # stimulus sampled at each substep (docs/scenario.md, "What an FMU may do")
    x, xs, ys = 0.0, [0.0], [0.0]
    for k in range(100):
        t = k * H
        if t < 0.3 - 1e-9:
            x += H * math.sin(2 * math.pi * t)
            ys.append(3.0 * math.sin(2 * math.pi * t))
        else:
            for j in range(2):
                x += H / 2 * math.sin(2 * math.pi * (t + j * H / 2))
            ys.append(3.0 * math.sin(2 * math.pi * (t + H / 2)))
        xs.append(x)
    np.testing.assert_allclose(rows["g.x"], xs, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rows["g.y"], ys, rtol=0, atol=1e-12)
    # 30 steps, then 70 steps of two completed substeps each (the refused calls do not count)
    assert rows["g.steps"][-1] == 30 + 2 * 70


def test_what_the_master_does_not_move_of_an_fmi3_fmu_is_refused_by_name(gain3, tmp_path):
    base = _alone(gain3)
    with pytest.raises(UserError, match=r"g\.label is a String variable; String variables "
                                        r"are never recorded"):
        scenario = scenario_from_dict({**base, "output": {"record": ["g.label"]}},
                                      base_dir=tmp_path)
        run_scenario(scenario)
    # the default recording leaves out the Int64 output big (a wide integer output is
    # recorded when output.record names it; Gain3's get of it is a stub that fails) and the
    # String; a Boolean start value is set (fmi3SetBoolean)
    stimuli = {k: v for k, v in base["stimuli"].items() if k != "g.bi"}
    ok = run_scenario(scenario_from_dict(
        {**base, "stimuli": stimuli, "fmus": {"g": {"path": str(gain3), "start": {"bi": True}}},
         "output": {"dir": str(tmp_path / "bi"), "plot": False}}, base_dir=tmp_path))
    assert ok.ok and "g.big" not in ok.data.dtype.names
    assert not ok.data["g.bo"].any()        # bo = !bi with bi = true from the start


def test_trim_and_linearize_refuse_fmi3_without_states_and_clocks_without_event_mode_are_refused(
        gain3, tmp_path):
    """trim and linearize take FMI 3.0 FMUs (tests/orchestrate/control/test_control_fmi3.py)
    that have continuous states: Gain3 has none."""
    with pytest.raises(NotLinearizable, match=r"Gain3\.fmu has no continuous states"):
        interface(read_model(gain3, cosimulation=False))
    clocked = _edited(gain3, tmp_path / "Clocked.fmu", "</ModelVariables>",
                      '<Clock name="tick" valueReference="90" causality="input" '
                      'variability="discrete" intervalVariability="constant" '
                      'intervalDecimal="0.1"/></ModelVariables>')
    with pytest.raises(FmuFileError, match=r"declares clocks but no event mode"):
        read_model(clocked)


def _edited(fmu: Path, target: Path, old: str, new: str) -> Path:
    """A copy of fmu whose modelDescription.xml has old replaced by new."""
    with zipfile.ZipFile(fmu) as zin:
        files = {n: zin.read(n) for n in zin.namelist()}
    text = files["modelDescription.xml"].decode()
    assert old in text
    files["modelDescription.xml"] = text.replace(old, new, 1).encode()
    with zipfile.ZipFile(target, "w") as zout:
        for name, content in files.items():
            zout.writestr(name, content)
    return target


def test_early_return_is_declined_at_instantiation(gain3, tmp_path):
    """Gain3 refuses to be instantiated with earlyReturnAllowed (as an FMU that relies on
    early return might): declaring mightReturnEarlyFromDoStep does not make the master ask
    for it, and every step ends at t_k+1."""
    early = _edited(gain3, tmp_path / "Early.fmu", 'canGetAndSetFMUState="true"',
                    'canGetAndSetFMUState="true" mightReturnEarlyFromDoStep="true"')
    model = read_model(early)
    assert model.co_simulation is not None and model.co_simulation.might_return_early
    plain = read_csv(_both(_alone(gain3), tmp_path, "plain").csv)
    declined = read_csv(_both(_alone(early), tmp_path, "early").csv)
    np.testing.assert_array_equal(declined, plain)


# ---- event mode ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def events3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_fmi3(tmp_path_factory.mktemp("events3"), "Events3")


def _events(events3: Path, **parameters: object) -> dict:
    return {"fmus": {"e": {"path": str(events3), "parameters": parameters}},
            "stimuli": {"e.u": 1.0}, "experiment": {"stop": 1.0, "step": H}}


def test_event_mode_time_and_state_events_by_hand_and_against_fmpy(events3, tmp_path):
    by_next_time = read_csv(_both(_events(events3), tmp_path, "events").csv)
    signalled = read_csv(_both(_events(events3, signal_time=True), tmp_path, "signal").csv)
    for name in ("e.x", "e.n", "e.m", "e.level", "e.q"):
        # a time event found by nextEventTime is handled as one the step signals
        np.testing.assert_array_equal(by_next_time[name], signalled[name])
    t, x = by_next_time["time"], by_next_time["e.x"]
    # by hand: x = t (u = 1); a time event every 0.25 s; a state event at x = 0.5, 1.0
    # (level then 1.0, 1.5); one update per event iteration, two when a state event is
    # in it, one at the end of the initialisation
    np.testing.assert_allclose(x, t, rtol=0, atol=1e-12)
    n = np.floor(t / 0.25 + 1e-6).astype(int)
    m = np.floor(t / 0.5 + 1e-6).astype(int)
    assert list(by_next_time["e.n"]) == list(n) and list(by_next_time["e.m"]) == list(m)
    assert list(by_next_time["e.level"]) == list(0.5 + 0.5 * m)
    assert list(by_next_time["e.q"]) == list(1 + n + m)
    # fmpy.simulate_fmu with event mode (it samples before and after each event: the last
    # sample at each time is the one after)
    table = np.zeros(2, dtype=[("time", float), ("u", float)])
    table["time"], table["u"] = (0.0, 1.0), 1.0
    ref = fmpy.simulate_fmu(str(events3), stop_time=1.0, step_size=H, output_interval=H,
                            start_values={"signal_time": True}, use_event_mode=True,
                            input=table, output=["x", "n", "m", "level", "q"])
    last = {round(float(r["time"]), 9): r for r in ref}
    assert len(last) == len(t)
    for name in ("x", "n", "m", "level", "q"):
        expected = [last[round(float(tk), 9)][name] for tk in t]
        np.testing.assert_allclose(signalled[f"e.{name}"], expected, rtol=0, atol=1e-12)


def test_an_update_that_terminates_ends_the_run_at_the_step(events3, tmp_path):
    result = _both(_events(events3, max_m=1), tmp_path, "stop")
    assert result.status == "terminated" and result.termination is not None
    # the step that reached x = 0.5 was completed (its last successful time is 0.5), then the
    # update at that event ended the simulation: the result's last row is at 0.5, where by
    # hand x = t = 0.5 (u = 1), as for a requested termination after a completed step
    assert result.termination.time == pytest.approx(0.5)
    rows = read_csv(result.csv)
    assert rows["time"][-1] == pytest.approx(0.5) and rows["time"][-2] == pytest.approx(0.49)
    assert rows["e.x"][-1] == pytest.approx(0.5)


def test_float32_and_small_integers_travel_exactly_and_connect_only_without_loss(gain3,
                                                                                 tmp_path):
    data = {"fmus": {"g": {"path": str(gain3)}, "h": {"path": str(gain3)}},
            "connections": ["g.f32out -> h.f32in", "g.i8out -> h.ni"],
            "stimuli": {"g.f32in": {"type": "sine", "amplitude": 1.0, "frequency": 1.0},
                        "g.i8in": {"type": "ramp", "time": 0.0, "duration": 1.0,
                                   "after": 100}},
            "experiment": {"stop": 1.0, "step": H}}
    rows = read_csv(_both(data, tmp_path, "types").csv)
    t = np.arange(101) * H
    f32 = np.sin(2 * np.pi * t).astype(np.float32)          # what g gets (rounded)
    np.testing.assert_allclose(rows["g.f32in"], f32.astype(float), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(rows["g.f32out"][1:], (2 * f32[:-1]).astype(float))
    # Gauss-Seidel, g before h: h steps from t_k with g's output after g's step from t_k
    np.testing.assert_array_equal(rows["h.f32in"][:-1], (2 * f32[:-1]).astype(float))
    np.testing.assert_array_equal(rows["h.f32out"][1:], (4 * f32[:-1]).astype(float))
    i8 = np.rint(100 * t).astype(int)
    assert list(rows["g.i8in"]) == list(i8) and list(rows["g.i8out"][1:]) == list(-i8[:-1])
    assert list(rows["h.no"][1:]) == list(-3 * i8[:-1])
    assert list(rows["g.u16out"]) == list(range(101))
    # against fmpy.simulate_fmu: the same FMU fed the same (already rounded) inputs
    table = np.zeros(101, dtype=[("time", float), ("f32in", np.float32), ("i8in", np.int8),
                                 ("u", float), ("ni", np.int32), ("bi", np.bool_)])
    table["time"], table["f32in"], table["i8in"] = t, f32, i8
    ref = fmpy.simulate_fmu(str(gain3), stop_time=1.0, step_size=H, output_interval=H,
                            input=table, output=["f32out", "i8out", "u16out"])
    for name in ("f32out", "i8out", "u16out"):
        np.testing.assert_array_equal(rows[f"g.{name}"], ref[name])
    wider = {**data, "connections": ["g.y -> h.f32in"]}
    with pytest.raises(UserError, match=r"h\.f32in \(Float32\) cannot hold every value of "
                                         r"g\.y \(Float64\)"):
        run_scenario(scenario_from_dict(wider, base_dir=tmp_path))
    narrow = {**data, "connections": ["g.no -> h.i8in"]}
    with pytest.raises(UserError, match=r"h\.i8in \(Int8\) cannot hold every value of g\.no"):
        run_scenario(scenario_from_dict(narrow, base_dir=tmp_path))
    out_of_range = {**data, "fmus": {"g": {"path": str(gain3), "start": {"i8in": 200}},
                                     "h": {"path": str(gain3)}}}
    with pytest.raises(UserError, match=r"g\.i8in = 200 is outside the range .*\[-128, 127\]"):
        run_scenario(scenario_from_dict(out_of_range, base_dir=tmp_path))


def test_an_fmi3_enumeration_is_set_by_item_name_and_recorded_as_its_value(gain3, tmp_path):
    data = {"fmus": {"g": {"path": str(gain3), "parameters": {"mode": "off"}}},
            "experiment": {"stop": 0.05, "step": H}, "output": {"record": ["g.modeout"]}}
    rows = read_csv(_both(data, tmp_path, "enum").csv)
    assert list(rows["g.modeout"]) == [3] * 6                 # off = 3, as the FMU says
    plain = read_csv(_both({**data, "fmus": {"g": {"path": str(gain3)}}}, tmp_path,
                           "enum_start").csv)
    assert list(plain["g.modeout"]) == [2] * 6                # its start value, fast = 2
    wrong = {**data, "fmus": {"g": {"path": str(gain3), "parameters": {"mode": "of"}}}}
    with pytest.raises(UserError, match=r"g\.mode = 'of' is no item of the enumeration Mode "
                                         r"\(slow = 1, fast = 2, off = 3\)"):
        run_scenario(scenario_from_dict(wrong, base_dir=tmp_path))


def test_arrays_are_recorded_connected_and_set_element_by_element(gain3, tmp_path):
    data = {"fmus": {"g": {"path": str(gain3), "start": {"va[2]": 5.0}},
                     "h": {"path": str(gain3)}},
            "connections": ["g.vb -> h.va"],                 # element by element
            "stimuli": {"g.u": 1.0},
            "experiment": {"stop": 0.05, "step": H},
            "output": {"record": ["g.vb*", "g.mat*", "h.va*", "h.vb[2]"]}}
    rows = read_csv(_both(data, tmp_path, "arrays").csv)
    names = rows.dtype.names
    assert names[1:4] == ("g.vb[1]", "g.vb[2]", "g.vb[3]")
    # mat has n x 2 elements, n the structural parameter nrows = 2
    assert names[4:8] == ("g.mat[1,1]", "g.mat[1,2]", "g.mat[2,1]", "g.mat[2,2]")
    # by hand: va = 1 5 3 (start, one element set), vb = 2 va, h.va = g.vb, h.vb = 2 h.va;
    # mat[i,j] = 10 i + j + x with x' = u = 1
    assert [list(rows[f"g.vb[{i}]"]) for i in (1, 2, 3)] == [[2.0] * 6, [10.0] * 6, [6.0] * 6]
    assert [rows[f"h.va[{i}]"][0] for i in (1, 2, 3)] == [2.0, 10.0, 6.0]
    assert list(rows["h.vb[2]"]) == [20.0] * 6
    for i, j in ((1, 1), (1, 2), (2, 1), (2, 2)):
        np.testing.assert_allclose(rows[f"g.mat[{i},{j}]"], 10 * i + j + rows["time"],
                                   rtol=0, atol=1e-12)
    partly = {**data, "connections": ["g.vb[1] -> h.va[1]"]}
    with pytest.raises(UserError, match=r"h\.va is an array input set as a whole: h\.va\[2\] "
                                         r"is neither connected nor stimulated"):
        run_scenario(scenario_from_dict(partly, base_dir=tmp_path))
    sizes = {**data, "connections": ["g.mat -> h.va"]}
    with pytest.raises(UserError, match=r"mat has 4 elements and va has 3 elements"):
        run_scenario(scenario_from_dict(sizes, base_dir=tmp_path))
    whole = {**data, "output": {"record": ["g.vb"]}}
    with pytest.raises(UserError, match=r"g\.vb is an array of 3 elements; name one "
                                         r"\(vb\[1\] \.\.\. vb\[3\]\)"):
        run_scenario(scenario_from_dict(whole, base_dir=tmp_path))
    # a structural parameter is set under parameters: (in Configuration Mode: the sizes of the
    # framework's Types3: test_framework_fmus3.py), not as a start value
    structural = {**data, "fmus": {"g": {"path": str(gain3), "start": {"nrows": 3}},
                                   "h": {"path": str(gain3)}}}
    with pytest.raises(UserError, match=r"g\.nrows is a structural parameter"):
        run_scenario(scenario_from_dict(structural, base_dir=tmp_path))


def test_validate_sweep_and_ssp_take_fmi3_fmus(gain3, tmp_path):
    """The commands around `run` take a system with an FMI 3.0 FMU: an SSP package of it
    runs to the same bytes, `validate` compares it with a reference (its own earlier
    result), `sweep --workers 0` varies one of its parameters."""
    data = {**_alone(gain3), "output": {"plot": False}}
    scenario = helpers.write_scenario(tmp_path, data, "g")
    assert helpers.cli("run", str(scenario), "--out", "plain", cwd=tmp_path).returncode == 0
    proc = helpers.cli("export-ssp", str(scenario), "-o", "g.ssp", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    proc = helpers.cli("run", "g.ssp", "--no-plot", "--out", "ssp", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "ssp" / "g.csv").read_bytes() == (tmp_path / "plain" / "g.csv").read_bytes()
    (tmp_path / "ref.csv").write_bytes((tmp_path / "plain" / "g.csv").read_bytes())
    checked = helpers.write_scenario(tmp_path, {**data, "validation": {
        "reference": "ref.csv", "signals": ["g.y", "g.x", "g.no"]}}, "v")
    proc = helpers.cli("validate", str(checked), "--no-plot", "--out", "v", cwd=tmp_path)
    assert proc.returncode == 0 and "3 of 3 signals within tolerance" in proc.stdout
    sweep = tmp_path / "sw.yaml"
    sweep.write_text("base: g.yaml\ngrid:\n  g.k: [1.0, 2.0]\nmetrics:\n"
                     "  - {name: y_rms, kind: rms_error, signal: g.y, reference: g.u,"
                     " start: 0.0, end: 1.0}\noutput: {parquet: false, plot: false}\n",
                     encoding="utf-8")
    proc = helpers.cli("sweep", str(sweep), "--workers", "0", "--out", "sw", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    table = (tmp_path / "sw" / "sw.csv").read_text(encoding="utf-8").splitlines()
    rows = [line.split(",") for line in table[1:]]
    assert table[0] == "run,g.k,y_rms,status,error" and [r[3] for r in rows] == ["ok", "ok"]
    # y = k u (one step late): the error of y against u grows with k
    assert [float(r[1]) for r in rows] == [1.0, 2.0] and float(rows[1][2]) > float(rows[0][2])


def test_an_event_mode_fmu_with_a_step_multiple_in_a_system(events3, gain3, tmp_path):
    """Events3 (event mode, every 3rd macro step) feeds Gain3: both loops agree in both
    algorithms, and g.no = 3 * the time events e counted when g stepped (this also caught
    an update output written through a pointer to freed memory)."""
    data = {"fmus": {"e": {"path": str(events3), "step_multiple": 3},
                     "g": {"path": str(gain3)}},
            "connections": ["e.n -> g.ni"], "stimuli": {"e.u": 1.0},
            "experiment": {"stop": 1.0, "step": H}}
    for algorithm in ("gauss-seidel", "jacobi"):
        rows = read_csv(_both({**data, "algorithm": algorithm}, tmp_path, algorithm).csv)
        assert list(rows["g.no"][1:]) == list(3 * rows["g.ni"][:-1])
        assert rows["e.n"][-1] == 4 and list(rows["g.modeout"]) == [2] * len(rows)
        assert list(rows["g.vb[2]"]) == [4.0] * len(rows)      # va start 1 2 3, untouched


# ---- clocks ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def clocks3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_fmi3(tmp_path_factory.mktemp("clocks3"), "Clocks3")


def _clocked(clocks3: Path, step: float = H, **entry: object) -> dict:
    return {"fmus": {"c": {"path": str(clocks3), **entry}},
            "stimuli": {"c.u": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 1.0}},
            "experiment": {"stop": 0.5, "step": step}}


def test_periodic_clocks_are_activated_at_their_ticks_by_hand(clocks3, tmp_path):
    """cin (input, every 0.05 s from 0) is set active at its ticks, cout (output, every
    0.1 s from 0.03 s; the FMU ticks it at its nextEventTime) got at its ticks, in both
    loops; the clocked variables hold between ticks."""
    model = read_model(clocks3)
    assert [(c.name, c.causality, c.interval_variability, c.interval, c.shift)
            for c in model.clocks] == [("cin", "input", "constant", 0.05, 0.0),
                                       ("cout", "output", "fixed", 0.1, 0.03)]
    assert "cin" not in model.variables and "cout" not in model.variables
    assert model.variables["count"].clocks == ("cin",)
    assert model.variables["sample"].clocks == ("cout",) and model.variables["u"].clocks == ()
    listing = describe(clocks3)
    assert "clock cout: output, fixed, ticks at 0.03 + n * 0.1 s" in listing
    assert "[clocked by cin]" in listing
    data = read_csv(_both(_clocked(clocks3), tmp_path, "clocks").csv)
    k = np.rint(data["time"] / H).astype(int)
    assert list(k) == list(range(51))
    # by hand: cin ticks at k = 0, 5, 10, ... (the one at k = 0 when the initialisation
    # ends): count and sets = k // 5 + 1
    assert list(data["c.count"]) == [kk // 5 + 1 for kk in k]
    assert list(data["c.sets"]) == [kk // 5 + 1 for kk in k]
    # cout ticks at k = 3, 13, 23, ...: got once at each; sample = u at the tick as the FMU
    # got it for the step that ended there (u(t_k-1) = (k - 1) * H, zero-order hold)
    ticks = [kk for kk in range(51) if kk >= 3 and (kk - 3) % 10 == 0]
    assert list(data["c.got"]) == [sum(1 for t in ticks if t <= kk) for kk in k]
    last = [max((t for t in ticks if t <= kk), default=None) for kk in k]
    expected = [0.0 if t is None else (t - 1) * H for t in last]
    np.testing.assert_allclose(data["c.sample"], expected, rtol=0, atol=1e-12)


def _clock_loop(data: dict, tmp: Path, name: str):
    """The run of a system the clock loop runs: asked for the C loop it says why it ran in
    Python; the CSV files are the same as with --loop python."""
    c, py = _run(data, tmp, name, "c"), _run(data, tmp, name, "python")
    assert c.ok and py.ok and c.loop == py.loop == "python"
    assert c.loop_note is not None and c.loop_note.endswith(
        ": the step loop ran in Python (the clock loop)") and py.loop_note is None
    assert c.csv.read_bytes() == py.csv.read_bytes()
    return c


def test_output_clock_ticks_between_communication_points_split_the_steps(clocks3, tmp_path):
    """With a step of 0.025 s, cout (0.03 + n * 0.1 s) ticks between communication points:
    the master steps to each tick (t_k -> tau, Event Mode, tau -> t_k+1); the rows stay on
    the grid and sample holds u at the last tick (u held at t_k over the step, a ramp)."""
    step = 0.025
    result = _clock_loop(_clocked(clocks3, step=step), tmp_path, "between")
    assert "the clock cout of 'c' ticks between communication points" in result.loop_note
    data = read_csv(result.csv)
    t = data["time"]
    assert len(t) == 21 and abs(t[-1] - 0.5) < 1e-12
    ticks = [0.03 + n * 0.1 for n in range(5)]          # 0.03, 0.13, ..., 0.43 (by hand)
    assert list(data["c.got"]) == [sum(1 for tau in ticks if tau <= tk + 1e-12) for tk in t]
    # the step that ends at tau started at t_k = floor(tau / step) * step: u = t_k there
    at = [math.floor(tau / step) * step for tau in ticks]
    expected = [max((u for tau, u in zip(ticks, at, strict=True) if tau <= tk), default=0.0)
                for tk in t]
    np.testing.assert_allclose(data["c.sample"], expected, rtol=0, atol=1e-12)
    # cin (every 0.05 s, on the grid) still ticks once at each of its ticks
    assert list(data["c.count"]) == [math.floor(tk / 0.05 + 1e-9) + 1 for tk in t]


def test_an_instance_with_clocks_and_a_step_multiple_is_refused(clocks3, tmp_path):
    with pytest.raises(UserError, match=r"not with step_multiple 5"):
        _run(_clocked(clocks3, step_multiple=5), tmp_path, "multiple", "python")


@pytest.fixture(scope="module")
def clocks4(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_fmi3(tmp_path_factory.mktemp("clocks4"), "Clocks4")


def _clocks4(clocks4: Path, step: float = H, stop: float = 1.0, **extra: object) -> dict:
    return {"fmus": {"c": {"path": str(clocks4)}},
            "stimuli": {"c.ui": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 1.0}},
            "experiment": {"stop": stop, "step": step}, **extra}


def _distinct(values: np.ndarray) -> list[float]:
    out: list[float] = []
    for v in values:
        if not out or abs(v - out[-1]) > 1e-12:
            out.append(float(v))
    return out


def test_input_clock_ticks_between_communication_points_and_a_clocked_input(clocks4, tmp_path):
    """cin ticks every 0.015 s with a step of 0.01 s: the FMU counts the ticks and keeps the
    time it was at at the last one (t_in), which takes every value n * 0.015 (by hand); the
    stimulated clocked input ui is set only at cin's ticks (the FMU refuses it otherwise), to
    the ramp sampled at the tick: last = ui = t_in."""
    data = read_csv(_clock_loop(_clocks4(clocks4), tmp_path, "cin").csv)
    t = data["time"]
    ticks = [n * 0.015 for n in range(67)]               # 0 .. 0.99
    assert list(data["c.n_in"]) == [sum(1 for tau in ticks if tau <= tk + 1e-12) for tk in t]
    np.testing.assert_allclose(_distinct(data["c.t_in"]), ticks, rtol=0, atol=1e-12)
    assert list(data["c.ui_sets"]) == list(data["c.n_in"])
    last = [max(tau for tau in ticks if tau <= tk + 1e-12) for tk in t]
    np.testing.assert_allclose(data["c.last"], last, rtol=0, atol=1e-12)
    np.testing.assert_allclose(data["c.ui"], last, rtol=0, atol=1e-12)   # held since the tick
    np.testing.assert_allclose(data["c.y"], t, rtol=0, atol=1e-12)
    # rows every 0.05 s: the same rows, every fifth
    coarse = read_csv(_clock_loop({**_clocks4(clocks4), "output": {"interval": 0.05}},
                                  tmp_path, "cin_coarse").csv)
    assert coarse.tobytes() == data[::5].tobytes()


def test_a_connected_clocked_input_gets_the_source_at_the_tick(clocks4, tmp_path):
    """a.y (the time) -> b.ui, clocked by b's cin: Gauss-Seidel (a before b) has stepped a
    to the tick when b's clock ticks, so b.last = the tick time; Jacobi sets b.ui from the
    outputs at the start of the piece that ends at the tick (the previous tick or
    communication point)."""
    data = {**_clocks4(clocks4), "fmus": {"a": {"path": str(clocks4)},
                                          "b": {"path": str(clocks4)}},
            "connections": ["a.y -> b.ui"], "stimuli": {"a.ui": 0.5}}
    rows = read_csv(_clock_loop(data, tmp_path, "gs").csv)
    np.testing.assert_allclose(rows["b.last"], rows["b.t_in"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rows["a.last"][1:], 0.5, rtol=0, atol=0)
    assert list(rows["b.ui_sets"]) == list(rows["b.n_in"]) == list(rows["a.n_in"])
    jacobi = read_csv(_clock_loop({**data, "algorithm": "jacobi"}, tmp_path, "jacobi").csv)
    t = jacobi["time"]
    ticks = [n * 0.015 for n in range(67)]
    tun = [n * 0.1 for n in range(6)] + [0.5 + n * 0.05 for n in range(1, 11)]
    points = sorted({*ticks, *tun, *(k * H for k in range(101))})
    before = {tau: max(p for p in points if p < tau - 1e-9) for tau in ticks[1:]}
    expected = [0.0 if tau == 0.0 else before[tau]
                for tau in (max(x for x in ticks if x <= tk + 1e-12) for tk in t)]
    np.testing.assert_allclose(jacobi["b.last"], expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("step", [0.01, 0.02])
def test_a_tunable_interval_that_the_fmu_changes_is_followed(clocks4, tmp_path, step):
    """ctun (tunable, 0.1 s) ticks at 0, 0.1, ..., 0.5; at that tick the FMU changes its
    interval to 0.05 s (fmi3IntervalChanged): then 0.55, 0.6, ..., 1.0 (with a step of
    0.02 s the ticks at 0.55, 0.65, ... fall between communication points)."""
    result = _clock_loop(_clocks4(clocks4, step=step), tmp_path, f"tun{step}")
    assert "the clock ctun of 'c' is tunable" in result.loop_note
    data = read_csv(result.csv)
    ticks = [n * 0.1 for n in range(6)] + [0.5 + n * 0.05 for n in range(1, 11)]
    np.testing.assert_allclose(_distinct(data["c.t_tun"]), ticks, rtol=0, atol=1e-12)
    assert list(data["c.n_tun"]) == [sum(1 for tau in ticks if tau <= tk + 1e-12)
                                     for tk in data["time"]]


def test_what_the_clock_loop_cannot_do_is_refused(clocks4, gain3, tmp_path):
    """In a system the clock loop runs, a step multiple (of any instance) and an instance
    that cannot vary its step (when steps are split) are refused before the run."""
    data = {**_clocks4(clocks4), "fmus": {"c": {"path": str(clocks4)},
                                          "g": {"path": str(gain3), "step_multiple": 2}}}
    with pytest.raises(UserError, match=r"instance 'g' has step_multiple 2, but the clock cin "
                                        r"of 'c' ticks between communication points"):
        _run(data, tmp_path, "multiple", "python")
    fixed = _edited(clocks4, tmp_path / "Fixed.fmu",
                    'canHandleVariableCommunicationStepSize="true"',
                    'canHandleVariableCommunicationStepSize="false"')
    with pytest.raises(UserError, match=r"Fixed\.fmu cannot vary its communication step .*"
                                        r"every instance steps to the clock ticks"):
        _run(_clocks4(fixed), tmp_path, "fixed", "python")


def test_triggered_clocks_are_refused(clocks3, tmp_path):
    triggered = _edited(clocks3, tmp_path / "Triggered.fmu",
                        'intervalVariability="constant" intervalDecimal="0.05"',
                        'intervalVariability="triggered"')
    with pytest.raises(FmuFileError, match=r'clock cin with intervalVariability "triggered"; '
                                           r"orchestrate activates time-based periodic"):
        read_model(triggered)
    unknown = _edited(clocks3, tmp_path / "NoInterval.fmu", ' intervalDecimal="0.05"', "")
    with pytest.raises(FmuFileError, match=r"periodic clock cin without a positive "
                                           r"intervalDecimal"):
        read_model(unknown)

def test_an_interval_the_fmu_reports_otherwise_stops_the_run(clocks3, tmp_path):
    """cout is fixed: its interval is got with fmi3GetIntervalDecimal when the
    initialisation ends; Clocks3 reports 0.1 s, so a model description saying 0.2 s is no
    schedule the run can follow."""
    other = _edited(clocks3, tmp_path / "Other.fmu", 'intervalDecimal="0.1"',
                    'intervalDecimal="0.2"')
    data = {**_clocked(other), "output": {"dir": str(tmp_path / "o"), "plot": False}}
    result = run_scenario(scenario_from_dict(data, base_dir=tmp_path))
    assert not result.ok
    assert "the clock cout has the interval 0.1 s; the run's ticks follow its " \
           "intervalDecimal 0.2 s" in str(result.failure)


def test_a_stimulated_clocked_input_is_set_only_at_its_clock_s_ticks(clocks3, tmp_path):
    """u clocked by cin (every 0.05 s): set at cin's ticks only, to the ramp sampled at the
    tick; cout (0.03 + n * 0.1 s) samples it: sample = u of the last cin tick before, 0.1 n
    (by hand). Clocked by the output clock cout it is refused (the master activates input
    clocks only)."""
    clocked = _edited(clocks3, tmp_path / "ClockedInput.fmu",
                      'name="u" valueReference="5" causality="input"',
                      'name="u" valueReference="5" causality="input" clocks="1"')
    assert read_model(clocked).variables["u"].clocks == ("cin",)
    result = _clock_loop(_clocked(clocked), tmp_path, "clocked_input")
    assert "the clocked input c.u is set at its clock's ticks" in result.loop_note
    data = read_csv(result.csv)
    t = data["time"]
    np.testing.assert_allclose(data["c.u"], [math.floor(tk / 0.05 + 1e-9) * 0.05 for tk in t],
                               rtol=0, atol=1e-12)
    ticks = [0.03 + n * 0.1 for n in range(5)]
    expected = [max((n * 0.1 for n, tau in enumerate(ticks) if tau <= tk + 1e-12),
                    default=0.0) for tk in t]
    np.testing.assert_allclose(data["c.sample"], expected, rtol=0, atol=1e-12)
    assert list(data["c.sets"]) == [math.floor(tk / 0.05 + 1e-9) + 1 for tk in t]
    by_output = _edited(clocks3, tmp_path / "ByOutput.fmu",
                        'name="u" valueReference="5" causality="input"',
                        'name="u" valueReference="5" causality="input" clocks="2"')
    with pytest.raises(UserError, match=r"c\.u is an input clocked by cout: orchestrate sets "
                                        r"a clocked input at the ticks of the one input clock"):
        _run(_clocked(by_output), tmp_path, "by_output", "python")
    # unstimulated, it keeps its start value and the generated loops run it
    plain = {**_clocked(clocked), "stimuli": {}}
    assert read_csv(_both(plain, tmp_path, "unset").csv)["c.sample"][-1] == 0.0


def test_every_instance_of_the_system_steps_to_the_ticks(clocks4, probe, tmp_path):
    """Probe.fmu (FMI 2.0, no clocks) beside Clocks4: it is stepped to every tick of cin
    between communication points too (0.015, 0.045, 0.075 s before 0.1 s: three extra
    steps; its steps must start where the last one ended, which it checks), and its output
    (Gauss-Seidel: stepped before c) reaches c's clocked input at the tick."""
    data = {"fmus": {"p": {"path": str(probe)}, "c": {"path": str(clocks4)}},
            "connections": ["p.z -> c.ui"], "order": ["p", "c"],
            "stimuli": {"p.u": {"type": "ramp", "time": 0.0, "duration": 1.0, "after": 1.0}},
            "experiment": {"stop": 0.1, "step": H}}
    rows = read_csv(_clock_loop(data, tmp_path, "probe").csv)
    t = rows["time"]
    between = [0.015, 0.045, 0.075]
    k = np.rint(t / H).astype(int)
    assert list(rows["p.steps"]) == [kk + sum(1 for tau in between if tau < tk)
                                     for kk, tk in zip(k, t, strict=True)]
    # p.z = the u it got for its last step: the ramp held at t_k, so at cin's tick at tau
    # c.last = floor(tau / H) * H (the start of the macro step the tick falls in)
    ticks = [n * 0.015 for n in range(7)]
    held = [max(tau for tau in ticks if tau <= tk + 1e-12) for tk in t]
    expected = [0.0 if tau == 0.0 else (math.ceil(tau / H - 1e-9) - 1) * H for tau in held]
    np.testing.assert_allclose(rows["c.last"], expected, rtol=0, atol=1e-12)


def test_a_call_that_fails_in_a_split_step_ends_the_run(clocks4, probe, tmp_path):
    """Probe.fmu fails on purpose (Error) in the piece that starts at cin's tick at 0.045 s
    (between communication points): the run stops there, its failure names the instance,
    the call and that time; the rows before (to 0.04 s) are written."""
    data = {"fmus": {"p": {"path": str(probe), "parameters": {"fail_time": 0.045,
                                                                "fail_status": 3}},
                     "c": {"path": str(clocks4)}},
            "stimuli": {"c.ui": 1.0}, "experiment": {"stop": 0.1, "step": H}}
    for loop in ("c", "python"):
        result = _run(data, tmp_path, "fails", loop)
        assert not result.ok and result.loop == "python"
        text = str(result.failure)
        assert text.startswith("p: fmi2DoStep at t = 0.045"), text
        assert "returned Error; the FMU said: probe p: failing on purpose at t = 0.04" in text
        rows = read_csv(result.csv)
        assert rows["time"][-1] == pytest.approx(0.04)
