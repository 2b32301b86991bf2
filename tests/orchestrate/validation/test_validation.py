"""orchestrate validate: every reference scenario passes with the project's FMUs, and the
gate fails for a deliberately broken FMU (a parameter off by 1 %, a sign flipped)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from helirig.fmubuild.compiler import LINUX64
from helirig.fmubuild.pipeline import INTERFACE_DIR, SOURCE_DIR, build_fmu
from orchestrate import scenario_from_dict
from orchestrate.validation.compare import validate_scenario

ROOT = Path(__file__).resolve().parents[3]
VALIDATION = ROOT / "scenarios" / "validation"
SCENARIOS = sorted(p.stem for p in VALIDATION.glob("*.yaml"))


def _rewired(name: str, fmus: dict[str, Path], tmp: Path) -> dict[str, Any]:
    """The validation scenario with its FMUs, tables and reference as absolute paths."""
    doc = yaml.safe_load((VALIDATION / f"{name}.yaml").read_text(encoding="utf-8"))
    for entry in doc["fmus"].values():
        entry["path"] = str(fmus[Path(entry["path"]).stem])
    for stimulus in doc.get("stimuli", {}).values():
        if isinstance(stimulus, dict) and "file" in stimulus:
            stimulus["file"] = str((VALIDATION / stimulus["file"]).resolve())
    doc["validation"]["reference"] = str((VALIDATION / doc["validation"]["reference"]).resolve())
    doc["output"]["dir"] = str(tmp)
    return doc


def _validate(doc: dict[str, Any], name: str, plot: bool = False) -> Any:
    return validate_scenario(scenario_from_dict(doc, name=name), plot=plot)


@pytest.mark.parametrize("name", SCENARIOS)
def test_reference_scenario_passes(name: str, fmus: dict[str, Path], tmp_path: Path) -> None:
    result = _validate(_rewired(name, fmus, tmp_path), name)
    assert result.run.ok
    assert result.checks and result.passed, "\n" + _table(result)
    for check in result.checks:
        assert check.worst_margin < 0.5          # a margin, not a near miss


def _table(result: Any) -> str:
    from orchestrate.validation.compare import table

    return table(result.checks)


def test_parameter_off_by_one_percent_fails(fmus: dict[str, Path], tmp_path: Path) -> None:
    """A Helicopter.fmu whose thrust coefficient C1 defaults to 1 % too much."""
    interfaces = tmp_path / "modelDescription"
    shutil.copytree(INTERFACE_DIR, interfaces)
    table = interfaces / "Helicopter.toml"
    text = table.read_text(encoding="utf-8")
    assert "start = 2.50e-5" in text
    table.write_text(text.replace("start = 2.50e-5", "start = 2.525e-5"), encoding="utf-8")
    broken = build_fmu("Helicopter", tmp_path / "broken", targets=(LINUX64,),
                       interface_dir=interfaces).fmu
    doc = _rewired("helicopter_voltage_steps", {**fmus, "Helicopter": broken}, tmp_path)
    result = _validate(doc, "broken_c1")
    assert result.run.ok and not result.passed
    failed = {c.reference_column for c in result.checks if not c.passed}
    assert "theta" in failed and "omega1" not in failed      # the rotors are not affected


def test_sign_flip_in_the_generated_dynamics_fails(fmus: dict[str, Path],
                                                   tmp_path: Path) -> None:
    """R2's reaction torque on the elevation with the wrong sign."""
    sources = tmp_path / "fmu_src"
    shutil.copytree(SOURCE_DIR, sources)
    dynamics = sources / "helicopter" / "dynamics.c"
    text = dynamics.read_text(encoding="utf-8")
    assert text.count("D2*cse_7") == 1
    dynamics.write_text(text.replace("D2*cse_7", "-D2*cse_7"), encoding="utf-8")
    broken = build_fmu("Helicopter", tmp_path / "broken", targets=(LINUX64,),
                       source_dir=sources).fmu
    doc = _rewired("helicopter_sine_voltages", {**fmus, "Helicopter": broken}, tmp_path)
    result = _validate(doc, "broken_sign")
    assert not result.passed
    assert {c.reference_column for c in result.checks if not c.passed} >= {"theta", "dtheta"}


def test_cli_exit_status_table_and_plot(fmus: dict[str, Path], tmp_path: Path) -> None:
    doc = _rewired("helicopter_free_motion", fmus, tmp_path / "out")
    path = tmp_path / "free.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    ok = subprocess.run([sys.executable, "orchestrate", "validate", str(path)], cwd=ROOT,
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "heli.theta" in ok.stdout and "validation passed: 6 of 6" in ok.stdout
    assert (tmp_path / "out" / "free_validation.png").is_file()
    assert (tmp_path / "out" / "free_validation.json").is_file()
    doc["validation"]["tolerance"] = {"abs": 1e-15, "rel": 0.0}
    doc["validation"]["tolerances"] = {}
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    fail = subprocess.run([sys.executable, "orchestrate", "validate", str(path), "--no-plot"],
                          cwd=ROOT, capture_output=True, text=True)
    assert fail.returncode == 1 and "FAIL" in fail.stdout


def test_user_errors_exit_2(fmus: dict[str, Path], tmp_path: Path) -> None:
    doc = _rewired("helicopter_free_motion", fmus, tmp_path)
    cases = {
        "missing": dict(doc, validation={**doc["validation"], "reference": "nope_ref.csv"}),
        "column": dict(doc, validation={**doc["validation"], "signals": ["psi"]}),
        "none": {k: v for k, v in doc.items() if k != "validation"},
    }
    messages = {"missing": "does not exist", "column": "has no column 'psi'",
                "none": "has no 'validation' section"}
    for key, data in cases.items():
        path = tmp_path / f"{key}.yaml"
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        proc = subprocess.run([sys.executable, "orchestrate", "validate", str(path)],
                              cwd=ROOT, capture_output=True, text=True)
        assert proc.returncode == 2, proc.stderr
        assert messages[key] in proc.stderr and "Traceback" not in proc.stderr
        assert str(path) in proc.stderr
