"""fmpy.simulate_fmu (fmi_type "CoSimulation") on the framework's FMI 3.0 test FMUs, beside
orchestrate on the same FMUs: where they agree (the same values and rows) and where fmpy
differs or cannot run (docs/fmi3.md, "fmpy's simulate_fmu on the same test FMUs"). Each
test asserts what fmpy does, so that a new fmpy that behaves otherwise shows here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from orchestrate import run_scenario, scenario_from_dict
from orchestrate.run.recorder import read_csv


def _ignore(*args: object) -> None:
    """fmpy.simulate_fmu's logger (its default goes through fmpy's shared logger proxy)."""


def _simulate(fmu: Path, **kwargs: Any) -> np.ndarray:
    return fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", logger=_ignore, **kwargs)


def _orchestrate(data: dict[str, Any], tmp: Path, name: str) -> Any:
    output = {**data.get("output", {}), "dir": str(tmp / name), "plot": False}
    return run_scenario(scenario_from_dict({**data, "output": output}, base_dir=tmp),
                        loop="python")


def _last_per_time(rows: np.ndarray) -> np.ndarray:
    """fmpy's result with only the last row of each time (in event mode it writes one row
    before and one after the Event Mode at an event)."""
    times = rows["time"]
    keep = np.r_[np.diff(times) > 1e-12, True]
    return rows[keep]


# ---- Types3 -----------------------------------------------------------------------------

START = {"f32_in": 0.1, "i8_in": 127, "u32_in": 4294967294, "i64_in": -9223372036854775808,
         "u64_in": 18446744073709551614, "bool_in": True, "enum_in": 2}
OUTPUTS = ("f32_out", "f64_out", "i8_out", "u8_out", "i16_out", "u16_out", "i32_out",
           "u32_out", "i64_out", "u64_out", "bool_out", "enum_out", "label_length",
           "blob_size", "blob_sum", "y_n_sum")


def test_fmpy_agrees_on_types3_scalars_string_binary_and_arrays(fw3, tmp_path):
    """The same start values and parameters (fmpy takes a Binary as a hex string, an
    Enumeration as its value): every output the same, the wide integers exactly; fmpy
    records an array as one column of shape (3,) or (3, 2), orchestrate one column per
    element (y_fixed[1], mat[2,1])."""
    parameters = {"label": "abcd", "gain": 3.0}
    ref = _simulate(fw3["Types3"], stop_time=0.2, output_interval=0.1,
                    start_values={**START, **parameters, "blob": "0102ff10",
                                  "u_fixed": [1.5, -2.0, 4.0]})
    ours = _orchestrate({"fmus": {"t": {"path": str(fw3["Types3"]),
                                        "parameters": {**parameters,
                                                       "blob": {"hex": "0102ff10"}},
                                        "start": {**START, "u_fixed": [1.5, -2.0, 4.0]}}},
                         "experiment": {"stop": 0.2, "step": 0.1},
                         "output": {"record": ["t.*"]}}, tmp_path, "types")
    data = ours.data
    assert len(ref) == len(data) == 3
    for name in OUTPUTS:
        assert [int(v) if ref.dtype[name].kind in "iub" else float(v) for v in ref[name]] \
            == [int(v) if ref.dtype[name].kind in "iub" else float(v)
                for v in data[f"t.{name}"]], name
    assert int(ref["u64_out"][-1]) == 18446744073709551615 == int(data["t.u64_out"][-1])
    assert ref.dtype["y_fixed"].shape == (3,) and ref.dtype["mat"].shape == (3, 2)
    assert ref["y_fixed"][-1].tolist() == [data[f"t.y_fixed[{i}]"][-1] for i in (1, 2, 3)]
    assert ref["mat"][-1].tolist() == [[data[f"t.mat[{i},{j}]"][-1] for j in (1, 2)]
                                       for i in (1, 2, 3)]


def test_fmpy_fails_on_a_structural_parameter_orchestrate_sizes_the_arrays(fw3, tmp_path):
    """n = 5: fmpy sets it in the instantiated state (the FMU takes it) but sizes its gets
    from the model description's n = 3, which the FMU refuses (fmi3GetFloat64 returns
    Error); orchestrate sets it in Configuration Mode and records 5 elements of y_n."""
    with pytest.raises(FMICallException, match=r"fmi3GetFloat64 failed with status 3"):
        _simulate(fw3["Types3"], stop_time=0.2, output_interval=0.1, start_values={"n": 5})
    ours = _orchestrate({"fmus": {"t": {"path": str(fw3["Types3"]), "parameters": {"n": 5}}},
                         "experiment": {"stop": 0.2, "step": 0.1}}, tmp_path, "n5")
    assert ours.ok and "t.y_n[5]" in ours.data.dtype.names
    assert ours.data["t.y_n_sum"][-1] == 5 * 2.0       # u_n[4], u_n[5] start at 1.0 as well


# ---- Bounce3 ----------------------------------------------------------------------------

BOUNCE = ("x", "resets", "t_reset", "ticks", "t_tick")


def _bounce_orchestrate(fw3: dict[str, Path], tmp: Path, name: str,
                        **parameters: float) -> np.ndarray:
    result = _orchestrate({"fmus": {"b": {"path": str(fw3["Bounce3"]),
                                          "parameters": {"threshold": 0.33, **parameters}}},
                           "experiment": {"stop": 2.0, "step": 0.1}}, tmp, name)
    assert result.status == "terminated"
    return read_csv(result.csv)


def test_fmpy_without_event_mode_agrees_on_bounce3(fw3, tmp_path):
    """Without event mode the FMU handles every event inside its steps and its step to t_end
    returns terminateSimulation, which fmpy honours: the rows 0 ... 0.9 of orchestrate's run
    in event mode, the same counts and event times (x up to rounding: fmpy passes other
    step sizes)."""
    ours = _bounce_orchestrate(fw3, tmp_path, "bounce")
    ref = _simulate(fw3["Bounce3"], stop_time=2.0, output_interval=0.1, use_event_mode=False,
                    start_values={"threshold": 0.33}, output=list(BOUNCE))
    np.testing.assert_allclose(ref["time"], ours["time"], rtol=0, atol=1e-12)
    for name in BOUNCE:
        np.testing.assert_allclose(ref[name], ours[f"b.{name}"], rtol=0, atol=1e-12,
                                   err_msg=name)


def test_fmpy_in_event_mode_writes_two_rows_per_event_and_ignores_a_termination(fw3,
                                                                                tmp_path):
    """use_event_mode=True: fmpy writes a row before and one after each Event Mode (at 0.3,
    0.5, 0.8, 0.9, where the steps ask for it); the last of each time is orchestrate's row.
    The terminateSimulation that fmi3UpdateDiscreteStates returns at t_end = 0.9 is
    ignored: fmpy steps on, the FMU refuses that step (terminateSimulation from fmi3DoStep)
    and fmpy stops at 1.0 with a last row of held values; orchestrate ends at 0.9."""
    ours = _bounce_orchestrate(fw3, tmp_path, "bounce")
    ref = _simulate(fw3["Bounce3"], stop_time=2.0, output_interval=0.1, use_event_mode=True,
                    start_values={"threshold": 0.33}, output=list(BOUNCE))
    times = np.round(ref["time"], 9)
    twice = sorted({t for t in times if np.count_nonzero(times == t) == 2})
    assert twice == [0.3, 0.5, 0.8, 0.9]
    assert ours["time"][-1] == pytest.approx(0.9) and ref["time"][-1] == pytest.approx(1.0)
    last = _last_per_time(ref)
    assert last[-1].tolist()[1:] == last[-2].tolist()[1:]      # 1.0: nothing moved
    last = last[:-1]
    np.testing.assert_allclose(last["time"], ours["time"], rtol=0, atol=1e-12)
    for name in BOUNCE:
        np.testing.assert_allclose(last[name], ours[f"b.{name}"], rtol=0, atol=1e-12,
                                   err_msg=name)
    at = int(np.flatnonzero(times == 0.5)[0])               # the tick at 0.5: before, after
    assert (ref["ticks"][at], ref["ticks"][at + 1]) == (1, 2)


@pytest.mark.parametrize("use_event_mode", [False, True])
def test_fmpy_treats_a_discard_as_an_error(fw3, tmp_path, use_event_mode):
    """t_discard = 0.65, h_max = 0.06: the step 0.6 -> 0.7 returns fmi3Discard; fmpy raises
    (no result), orchestrate rolls back and retries it in halves (test_framework_fmus3.py:
    test_bounce3_discard_is_rolled_back_and_retried)."""
    with pytest.raises(FMICallException, match=r"fmi3DoStep failed with status 2 \(discard\)"):
        _simulate(fw3["Bounce3"], stop_time=2.0, output_interval=0.1,
                  use_event_mode=use_event_mode,
                  start_values={"threshold": 0.33, "t_discard": 0.65, "h_max": 0.06})
    ours = _bounce_orchestrate(fw3, tmp_path, "discard", t_discard=0.65, h_max=0.06)
    assert ours["time"][-1] == pytest.approx(0.9)


# ---- Sampler3 ---------------------------------------------------------------------------

@pytest.mark.parametrize("use_event_mode", [False, True])
def test_fmpy_has_no_clocks_on_sampler3(fw3, tmp_path, use_event_mode):
    """fmpy never activates the input clock (in_ticks, in_sum, y_c stay 0) nor reads the
    output clock (z_c, which the FMU sets to in_ticks at its ticks, stays 0); out_ticks,
    which the FMU counts in its steps, is orchestrate's. orchestrate: in_ticks 11 (0 ...
    1.0), z_c = 4, 6, 9, 11 after the ticks at 0.25, 0.5, 0.75, 1.0 (seen at 0.3, 0.5, 0.8,
    1.0). In event mode fmpy writes two rows at those four times."""
    ref = _simulate(fw3["Sampler3"], stop_time=1.0, output_interval=0.1,
                    use_event_mode=use_event_mode)
    ours = _orchestrate({"fmus": {"s": {"path": str(fw3["Sampler3"])}},
                         "experiment": {"stop": 1.0, "step": 0.1}}, tmp_path,
                        f"sampler_{use_event_mode}").data
    for name in ("in_ticks", "in_sum", "y_c", "z_c"):
        assert not ref[name].any(), name
    assert list(ours["s.in_ticks"]) == list(range(1, 12))
    assert list(ours["s.z_c"]) == [0, 0, 0, 4, 4, 6, 6, 6, 9, 9, 11]
    last = _last_per_time(ref)
    assert len(ref) == len(last) + (4 if use_event_mode else 0)
    np.testing.assert_allclose(last["time"], ours["time"], rtol=0, atol=1e-12)
    assert list(last["out_ticks"]) == list(ours["s.out_ticks"]) == \
        [0, 0, 0, 1, 1, 2, 2, 2, 3, 3, 4]
