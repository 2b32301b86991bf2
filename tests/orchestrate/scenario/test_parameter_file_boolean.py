"""parameters_from with a Boolean parameter (the reading helirig.identify chose): true/false
for a Boolean parameter, refused for a Real one. Expectation: the hover voltages of both
readings (the model page: u1 = 2.79 V printed, 2.66 V corrected)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from orchestrate.control.target import target
from orchestrate.control.trim import trim
from orchestrate.errors import UserError
from orchestrate.scenario.load import load_scenario


def _scenario(tmp_path: Path, fmu: Path, table: dict[str, object]) -> Path:
    (tmp_path / "parameters.yaml").write_text(yaml.safe_dump({"parameters": table}))
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({
        "fmus": {"heli": {"path": str(fmu), "parameters_from": "parameters.yaml"}},
        "experiment": {"start": 0.0, "stop": 0.1, "step": 0.01}}))
    return path


@pytest.mark.parametrize(("corrected", "u1"), [(False, 2.79), (True, 2.66)])
def test_the_reading_from_a_parameter_file_is_applied(tmp_path: Path, helicopter_fmu: Path,
                                                      corrected: bool, u1: float) -> None:
    path = _scenario(tmp_path, helicopter_fmu, {"corrected": corrected})
    point = trim(target(load_scenario(path), "heli"),
                 {"theta": 0.0, "phi": 0.0, "dphi": 0.0, "dtheta": 0.0},
                 ["u1", "u2", "omega1", "omega2"]).point
    assert point.inputs["u1"] == pytest.approx(u1, abs=0.005)


def test_a_boolean_for_a_real_parameter_is_refused(tmp_path: Path,
                                                   helicopter_fmu: Path) -> None:
    path = _scenario(tmp_path, helicopter_fmu, {"l_w": True})
    with pytest.raises(UserError, match="not a finite number for a Real parameter"):
        target(load_scenario(path), "heli")
