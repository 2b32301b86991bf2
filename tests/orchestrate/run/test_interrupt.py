"""Ctrl-C during a run: the run stops where it is, keeps every row completed before, and
the command line exits with 130 after writing them. The interrupt is raised where a real
Ctrl-C lands between two chunks of the step loop (while the next chunk's stimuli are
evaluated), in the Python loop and in the compiled one (tests/orchestrate/run/test_cloop.py
also sends a real SIGINT)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from orchestrate import Instances, build_system, scenario_from_dict, simulate
from orchestrate.__main__ import main
from orchestrate.run.loop.cloop import CHUNK_FIRST
from orchestrate.run.loop.step_loop import CHUNK
from orchestrate.run.recorder import read_csv
from orchestrate.run.staging import Stimuli
from tests.data.orchestrate import helpers


def _scenario(heli: Path, interval: float) -> dict[str, object]:
    return {"fmus": {"heli": {"path": str(heli)}},
            "stimuli": {"heli.u1": {"type": "sine", "amplitude": 2.0, "frequency": 0.5},
                        "heli.u2": 1.0},
            "experiment": {"stop": 2.5, "step": 0.001}, "output": {"interval": interval}}


FIRST = {"python": CHUNK, "c": CHUNK_FIRST}   # the first chunk of each loop


def _ctrl_c_before_second_chunk(monkeypatch: pytest.MonkeyPatch, loop: str = "c") -> None:
    """The stimuli of the second chunk are sampled by Stimuli.columns (Python loop) or
    Stimuli.block (compiled loop)."""
    name = "columns" if loop == "python" else "block"
    sample = getattr(Stimuli, name)

    def interrupted(self: Stimuli, *args: Any) -> Any:
        if args[-2] == FIRST[loop]:     # k0: (k0, k1) or (kind, k0, k1)
            raise KeyboardInterrupt
        return sample(self, *args)

    monkeypatch.setattr(Stimuli, name, interrupted)


@pytest.mark.parametrize("loop", ["python", "c"])
@pytest.mark.parametrize("interval", [0.001, 0.003])
def test_interrupt_keeps_the_rows_before(helicopter_fmu: Path, interval: float, loop: str,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    system = build_system(scenario_from_dict(_scenario(helicopter_fmu, interval)))
    with Instances(system) as live:
        whole = simulate(system, live, loop=loop)
        _ctrl_c_before_second_chunk(monkeypatch, loop)
        cut = simulate(system, live, loop=loop)
    first = FIRST[loop]
    assert whole.loop == cut.loop == loop
    assert whole.ok and cut.interrupted and not cut.ok and cut.failure is None
    assert cut.steps == first and cut.simulated_time == pytest.approx(first * 0.001)
    every = round(interval / 0.001)
    n = -(-first // every)                  # the points t_k, k < first, that are output points
    assert len(cut.data) == n
    assert cut.data.tobytes() == whole.data[:n].tobytes()


def test_interrupted_run_exits_130_with_the_rows_written(tmp_path: Path, helicopter_fmu: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    path = helpers.write_scenario(tmp_path, _scenario(helicopter_fmu, 0.001), "cut")
    _ctrl_c_before_second_chunk(monkeypatch)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plot",
                 "--no-progress"]) == 130
    data = read_csv(tmp_path / "out" / "cut.csv")
    assert len(data) == CHUNK_FIRST
    assert np.allclose(data["time"], 0.001 * np.arange(CHUNK_FIRST), rtol=0, atol=1e-12)
