"""FMI 3.0 values a scenario sets that travel on no bus: Binary (from {hex: ...} or text),
UInt32, Int64, UInt64 (exactly), and arrays from lists, through the test-only Values3.fmu
(tests/data/orchestrate/fmi3/values3.c) and Gain3.fmu, against hand-computed values."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from orchestrate import UserError, run_scenario, scenario_from_dict
from orchestrate.run.recorder import read_csv
from tests.data.orchestrate import helpers
from tests.orchestrate.fmi.test_v3 import H, _both, gain3

__all__ = ["gain3"]   # the fixture


def test_an_array_is_set_from_a_list_of_all_its_elements(gain3, tmp_path):
    data = {"fmus": {"g": {"path": str(gain3), "start": {"va": [4.0, -1.5, 7]}}},
            "stimuli": {"g.u": 1.0}, "experiment": {"stop": 0.02, "step": H},
            "output": {"record": ["g.va*", "g.vb*"]}}
    rows = read_csv(_both(data, tmp_path, "list").csv)
    # by hand: va as listed (an integer taken as the Float64 7.0), vb = 2 va
    assert [list(rows[f"g.va[{i}]"]) for i in (1, 2, 3)] == [[4.0] * 3, [-1.5] * 3, [7.0] * 3]
    assert [list(rows[f"g.vb[{i}]"]) for i in (1, 2, 3)] == [[8.0] * 3, [-3.0] * 3, [14.0] * 3]
    short = {**data, "fmus": {"g": {"path": str(gain3), "start": {"va": [4.0, 5.0]}}}}
    with pytest.raises(UserError, match=r"g\.va is an array of 3 elements; the list has 2 "
                                         r"values") as exc:
        run_scenario(scenario_from_dict(short, base_dir=tmp_path))
    assert "give 3 values" in str(exc.value)
    scalar = {**data, "fmus": {"g": {"path": str(gain3), "parameters": {"k": [1.0]}}}}
    with pytest.raises(UserError, match=r"g\.k is no array"):
        run_scenario(scenario_from_dict(scalar, base_dir=tmp_path))
    typed = {**data, "fmus": {"g": {"path": str(gain3), "start": {"va": [1.0, "x", 2.0]}}}}
    with pytest.raises(UserError, match=r"g\.va\[2\] is a Real variable; 'x' is not a number"):
        run_scenario(scenario_from_dict(typed, base_dir=tmp_path))


def test_the_size_of_a_list_is_reported_at_its_line_and_column(gain3, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"fmus:\n  g:\n    path: {gain3}\n    start: {{va: [1.0, 2.0]}}\n"
                    "experiment: {stop: 0.1, step: 0.01}\n", encoding="utf-8")
    result = helpers.cli("run", str(path), "--no-plot", "--out", str(tmp_path / "o"),
                         cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "s.yaml:4:13: g.va is an array of 3 elements; the list has 2 values" in (
        result.stderr + result.stdout)


@pytest.fixture(scope="module")
def values3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_fmi3(tmp_path_factory.mktemp("values3"), "Values3")


@pytest.mark.parametrize(("blob", "expected"), [
    (None, b"\x01\x02"),                         # the start value 0102
    ({"hex": "ff0010"}, b"\xff\x00\x10"),
    ({"hex": "FF 01"}, b"\xff\x01"),             # bytes.fromhex: case and spaces
    ("AB", b"AB"),                               # text: its UTF-8 bytes
    ({"hex": ""}, b""),
])
def test_a_binary_parameter_is_set_from_hex_or_text(values3, tmp_path, blob, expected):
    params = {} if blob is None else {"blob": blob}
    data = {"fmus": {"v": {"path": str(values3), "parameters": params}},
            "experiment": {"stop": 0.02, "step": H}}
    rows = read_csv(_both(data, tmp_path, "blob").csv)
    assert "v.blob" not in rows.dtype.names and "v.blen" in rows.dtype.names  # not recorded
    assert list(rows["v.blen"]) == [len(expected)] * 3
    assert list(rows["v.bsum"]) == [sum(expected)] * 3
    assert list(rows["v.bfirst"]) == [expected[0] if expected else -1] * 3


def test_what_a_binary_parameter_refuses(values3, gain3, tmp_path):
    def run(fmu: Path, params: dict) -> None:
        run_scenario(scenario_from_dict({"fmus": {"v": {"path": str(fmu),
                                                        "parameters": params}},
                                         "experiment": {"stop": 0.02, "step": H}},
                                        base_dir=tmp_path))

    with pytest.raises(UserError, match=r"v\.blob = \{hex: '0g'\} is not hex digits"):
        run(values3, {"blob": {"hex": "0g"}})
    with pytest.raises(UserError, match=r"v\.blob is a Binary variable; 3 is neither"):
        run(values3, {"blob": 3})
    with pytest.raises(UserError, match=r"v\.k is a Real variable; \{hex: \.\.\.\} sets Binary"):
        run(gain3, {"k": {"hex": "00"}})


def test_uint32_int64_uint64_parameters_are_set_exactly(values3, tmp_path):
    big = {"w32": 2**32 - 1, "w64": -(2**53) - 12346, "wu64": 2**64 - 1}
    data = {"fmus": {"v": {"path": str(values3), "parameters": big}},
            "experiment": {"stop": 0.02, "step": H}}
    rows = read_csv(_both(data, tmp_path, "wide").csv)
    # by hand: the FMU's Float64 copies (exact: w32 < 2^53; w64 = -(2^53) - 12346 is even,
    # so exactly a double) and C's % 1000003 (truncating) of the 64-bit values
    assert list(rows["v.d32"]) == [float(2**32 - 1)] * 3
    assert list(rows["v.d64"]) == [float(-(2**53) - 12346)] * 3
    assert float(-(2**53) - 12346) == -(2**53) - 12346
    assert list(rows["v.m64"]) == [-((2**53 + 12346) % 1000003)] * 3
    assert list(rows["v.mu64"]) == [(2**64 - 1) % 1000003] * 3
    start = read_csv(_both({**data, "fmus": {"v": {"path": str(values3)}}}, tmp_path,
                           "start").csv)
    assert list(start["v.d32"][:1]) == [7.0] and list(start["v.m64"][:1]) == [-7]
    for name, value, bounds in (("w32", 2**32, "[0, 4294967295]"), ("wu64", -1, "[0, "),
                                ("w64", 2**63, "[-9223372036854775808, 9223372036854775807]")):
        with pytest.raises(UserError, match=rf"v\.{name} = {value} is outside the range the "
                                            rf"FMU declares, {re.escape(bounds)}"):
            run_scenario(scenario_from_dict({**data, "fmus": {"v": {
                "path": str(values3), "parameters": {name: value}}}}, base_dir=tmp_path))
    with pytest.raises(UserError, match=r"v\.w64 is an Int64 variable; 1\.5 is not an integer"):
        run_scenario(scenario_from_dict({**data, "fmus": {"v": {
            "path": str(values3), "parameters": {"w64": 1.5}}}}, base_dir=tmp_path))


def test_export_ssp_refuses_wide_integer_connections_and_stimuli(values3, tmp_path):
    for name, text in (("conn", "connections: [g.y64 -> h.i64]\n"),
                       ("stim", "stimuli: {g.u64: 5}\n")):
        scenario = tmp_path / f"{name}.yaml"
        scenario.write_text(f"fmus:\n  g: {{path: {values3}}}\n  h: {{path: {values3}}}\n"
                            f"{text}experiment: {{stop: 0.1, step: 0.01}}\n", encoding="utf-8")
        proc = helpers.cli("export-ssp", str(scenario), "-o", f"{name}.ssp", cwd=tmp_path)
        out = proc.stderr + proc.stdout
        assert proc.returncode == 2 and "Traceback" not in out
        assert f"{name}.yaml:4:" in out and "variable: it has no SSP connector type" in out
        assert not (tmp_path / f"{name}.ssp").exists()


def test_export_ssp_refuses_binary_and_wide_integer_values(values3, tmp_path):
    for name, value in (("blob", "AB"), ("w64", 5)):
        scenario = tmp_path / f"{name}.yaml"
        scenario.write_text(f"fmus:\n  v:\n    path: {values3}\n    parameters: {{{name}: "
                            f"{value}}}\nexperiment: {{stop: 0.1, step: 0.01}}\n",
                            encoding="utf-8")
        proc = helpers.cli("export-ssp", str(scenario), "-o", f"{name}.ssp", cwd=tmp_path)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert f"v.{name} is a" in proc.stderr + proc.stdout
        assert not (tmp_path / f"{name}.ssp").exists()


def test_a_binary_parameter_overridden_as_a_sweep_does(values3, tmp_path):
    """A sweep's override is a scalar: text sets a Binary to its UTF-8 bytes."""
    from orchestrate.run.runner import simulate
    from orchestrate.run.system import Instances, build_system

    system = build_system(scenario_from_dict({"fmus": {"v": {"path": str(values3)}},
                                              "experiment": {"stop": 0.02, "step": H}},
                                             base_dir=tmp_path))
    with Instances(system) as live:
        for text in ("xyz", "A"):
            data = simulate(system, live, overrides={"v.blob": text}, loop="python").data
            assert list(data["v.blen"]) == [len(text)] * 3
            assert list(data["v.bsum"]) == [sum(text.encode())] * 3
