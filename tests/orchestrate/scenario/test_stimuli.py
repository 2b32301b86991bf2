"""Stimulus formulas (docs/scenario.md), sampled at communication points t_k = k * step."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from orchestrate.scenario.stimuli import (
    ConstantStimulus,
    RampStimulus,
    SineStimulus,
    SquareStimulus,
    StepStimulus,
    TableError,
    TableStimulus,
    evaluate,
    load_table,
)

T = np.arange(6001) * 0.01      # 0 .. 60 s as the master computes the communication points


def test_constant() -> None:
    assert np.all(evaluate(ConstantStimulus(type="constant", value=2.5), T) == 2.5)


def test_step_switches_at_its_time_despite_rounding() -> None:
    y = evaluate(StepStimulus(type="step", time=15.0, before=1.0, after=2.0), T)
    assert y[1499] == 1.0 and y[1500] == 2.0 and np.all(y[1500:] == 2.0)
    # start 0.7, step 0.1: t_1 = 0.7 + 1 * 0.1 = 0.7999999999999999 is the point "0.8"
    t = 0.7 + np.arange(3) * 0.1
    assert t[1] < 0.8
    assert evaluate(StepStimulus(type="step", time=0.8, after=1.0), t).tolist() == [0, 1, 1]
    # first on [0.6, 0.7), second on [0.7, 0.8), ...: (0.7 - 0.6) / 0.2 = 0.4999999999999999
    sq = SquareStimulus(type="square", period=0.2, first=0.0, second=1.0, time=0.6)
    assert evaluate(sq, t).tolist() == [1, 0, 1]


def test_square_wave_of_the_closed_loop() -> None:
    """0 on [0, 15), -0.5 on [15, 30), 0 on [30, 45), ..."""
    y = evaluate(SquareStimulus(type="square", period=30.0, first=0.0, second=-0.5), T)
    for lo, hi, value in ((0, 1500, 0.0), (1500, 3000, -0.5), (3000, 4500, 0.0),
                          (4500, 6000, -0.5)):
        assert np.all(y[lo:hi] == value), (lo, hi)
    assert y[6000] == 0.0


def test_square_duty_and_start() -> None:
    spec = SquareStimulus(type="square", period=1.0, first=1.0, second=0.0, duty=0.25, time=2.0)
    t = np.array([0.0, 1.99, 2.0, 2.24, 2.25, 2.99, 3.0])
    assert evaluate(spec, t).tolist() == [1, 1, 1, 1, 0, 0, 1]


def test_ramp() -> None:
    spec = RampStimulus(type="ramp", time=1.0, duration=2.0, before=-1.0, after=3.0)
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert evaluate(spec, t).tolist() == [-1.0, -1.0, 1.0, 3.0, 3.0]


def test_sine() -> None:
    spec = SineStimulus(type="sine", amplitude=2.0, frequency=0.5, phase=0.1, offset=1.0,
                        time=1.0)
    t = np.array([0.5, 1.0, 1.5])
    y = evaluate(spec, t)
    assert y[0] == 1.0
    assert y[1] == pytest.approx(1.0 + 2.0 * math.sin(0.1))
    assert y[2] == pytest.approx(1.0 + 2.0 * math.sin(math.pi * 0.5 + 0.1))


def table(tmp_path: Path, text: str, interpolation: str = "linear",
          column: str | None = None) -> tuple[TableStimulus, object]:
    (tmp_path / "t.csv").write_text(text, encoding="utf-8")
    spec = TableStimulus(type="table", file="t.csv", interpolation=interpolation,  # type: ignore[arg-type]
                         column=column)
    return spec, load_table(tmp_path / "t.csv", column, None)


def test_table_linear_and_hold_with_a_jump(tmp_path: Path) -> None:
    text = '"time","u"\n# a comment\n0,0\n1,10\n1,20\n2,20\n'
    t = np.array([-1.0, 0.0, 0.5, 1.0 - 1e-12, 1.0, 1.5, 2.0, 9.0])
    spec, tab = table(tmp_path, text)
    assert evaluate(spec, t, tab).tolist() == pytest.approx([0, 0, 5, 20, 20, 20, 20, 20])
    spec, tab = table(tmp_path, text, "hold")
    assert evaluate(spec, t, tab).tolist() == [0, 0, 0, 20, 20, 20, 20, 20]
    spec, tab = table(tmp_path, "time,a,b\n0,1,2\n1,3,4\n", column="b")
    assert evaluate(spec, np.array([0.5]), tab).tolist() == [3.0]


@pytest.mark.parametrize(("text", "words"), [
    ("time\n0\n", "0 value columns"),
    ("time,a,b\n0,1,2\n", "2 value columns"),
    ("time,u\n1,0\n0,1\n", "is before the previous row"),
    ("time,u\n0,x\n", "expected numbers"),
    ("time,u\n", "at least one data row"),
])
def test_table_errors(tmp_path: Path, text: str, words: str) -> None:
    (tmp_path / "t.csv").write_text(text, encoding="utf-8")
    with pytest.raises(TableError, match=words):
        load_table(tmp_path / "t.csv", None, None)
