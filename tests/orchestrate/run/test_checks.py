"""orchestrate.run.checks: declared ranges, finiteness, Enumeration items, capability flags and
the result size, checked before anything is instantiated (the rules of docs/scenario.md)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import read_model
from orchestrate.run.checks import (
    Use,
    available_memory,
    check_capabilities,
    check_result_size,
    check_value,
    declared_variables,
)
from tests.data.orchestrate import helpers

HERE = Location(Path("s.yaml"), 3, 7)


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def test_declared_ranges_from_the_model_description(test_fmus: dict[str, Path]) -> None:
    d = declared_variables(read_model(test_fmus["Warner"]))
    # Warner.toml: u_max in [0, 10], level (Integer) in [0, 3], u unbounded
    assert (d["u_max"].type, d["u_max"].min, d["u_max"].max) == ("Real", 0.0, 10.0)
    assert (d["level"].type, d["level"].min, d["level"].max) == ("Integer", 0.0, 3.0)
    assert d["u"].min is None and d["u"].max is None


@pytest.mark.parametrize(("name", "value", "words"), [
    ("u_max", 10.5, "outside the range the FMU declares, [0.0, 10.0]"),
    ("u_max", -1e-9, "[0.0, 10.0]"),
    ("level", 4, "[0, 3]"),
    ("u_max", math.nan, "not a finite number"),
    ("u", math.inf, "not a finite number"),
    ("u", -math.inf, "not a finite number"),
])
def test_values_outside_the_declared_range_are_refused(test_fmus: dict[str, Path], name: str,
                                                       value: float, words: str) -> None:
    d = declared_variables(read_model(test_fmus["Warner"]))[name]
    with pytest.raises(UserError) as info:
        check_value(d, value, f"w.{name}", HERE)
    assert words in info.value.message
    assert info.value.where == HERE and info.value.fix


@pytest.mark.parametrize(("name", "value"), [("u_max", 0.0), ("u_max", 10.0), ("level", 3),
                                             ("u", -1e300), ("warn_at_init", True)])
def test_values_in_range_pass_unchanged(test_fmus: dict[str, Path], name: str,
                                        value: float) -> None:
    d = declared_variables(read_model(test_fmus["Warner"]))[name]
    assert check_value(d, value, f"w.{name}", HERE) == value


def test_enumeration_items_by_name_or_value(probe_fmu: Path) -> None:
    d = declared_variables(read_model(probe_fmu))["mode"]     # slow = 1, fast = 2, off = 3
    assert d.type == "Enumeration" and d.items == (("slow", 1), ("fast", 2), ("off", 3))
    assert check_value(d, "fast", "p.mode", HERE) == 2
    assert check_value(d, 3, "p.mode", HERE) == 3
    with pytest.raises(UserError) as info:
        check_value(d, "fats", "p.mode", HERE)
    assert "no item of the enumeration Mode (slow = 1, fast = 2, off = 3)" in info.value.message
    assert "did you mean 'fast'?" in str(info.value.fix)
    with pytest.raises(UserError) as info:
        check_value(d, 0, "p.mode", HERE)
    assert "no value of the enumeration Mode" in info.value.message


def _use(fmus: dict[str, Path], name: str, instance: str, multiple: int = 1) -> Use:
    return Use(instance, read_model(fmus[name]), multiple, HERE)


def test_needs_execution_tool_is_refused(test_fmus: dict[str, Path]) -> None:
    with pytest.raises(UserError) as info:
        check_capabilities([_use(test_fmus, "NeedsTool", "n")], 100, 0.01)
    assert "needsExecutionTool" in info.value.message and "standalone" in str(info.value.fix)


def test_fixed_step_fmu_with_a_shortened_last_step_is_refused(
        test_fmus: dict[str, Path]) -> None:
    check_capabilities([_use(test_fmus, "FixedStep", "f", 4)], 100, 0.01)   # 100 = 25 x 4
    with pytest.raises(UserError) as info:
        check_capabilities([_use(test_fmus, "FixedStep", "f", 3)], 100, 0.01)
    assert "cannot vary its communication step" in info.value.message
    assert "shortened to 0.01 s" in info.value.message
    check_capabilities([_use(test_fmus, "Discarder", "d", 3)], 100, 0.01)   # it can vary


def test_once_per_process_twice_is_refused(test_fmus: dict[str, Path]) -> None:
    check_capabilities([_use(test_fmus, "OncePerProcess", "a")], 10, 0.1)
    with pytest.raises(UserError) as info:
        check_capabilities([_use(test_fmus, "OncePerProcess", "a"),
                            _use(test_fmus, "OncePerProcess", "b")], 10, 0.1)
    assert "instances 'a', 'b' use OncePerProcess.fmu" in info.value.message


def test_result_size_refused_with_size_and_fix() -> None:
    # experiment.stop = 1e9 with a 10 ms step: 1e11 rows
    with pytest.raises(UserError) as info:
        check_result_size(10**11 + 1, 12, 0.01, 1, HERE)
    assert "100000000001 rows x 12 columns" in info.value.message
    assert "TiB in memory" in info.value.message
    assert "output.interval" in str(info.value.fix)
    check_result_size(6001, 12, 0.01, 1, HERE)            # the closed loop fits anywhere
    assert available_memory() > 1 << 20


def test_result_size_fix_suggests_an_interval_that_fits() -> None:
    budget = 20_000 * 10 * 96                 # 20000 rows of 10 columns
    with pytest.raises(UserError) as info:
        check_result_size(100_001, 10, 0.01, 1, HERE, budget=budget)
    interval = float(str(info.value.fix).split("output.interval: ")[1].split()[0])
    # 100000 steps / 6 -> 16668 rows would fit; the fix rounds up to 0.1 s (10 steps)
    assert interval == 0.1
    every = round(interval / 0.01)
    check_result_size(-(-100_000 // every) + 1, 10, 0.01, every, HERE, budget=budget)
    with pytest.raises(UserError):        # 5 steps: 20001 rows do not fit
        check_result_size(-(-100_000 // 5) + 1, 10, 0.01, 5, HERE, budget=budget)
