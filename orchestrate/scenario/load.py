"""Reading a scenario from a file: a YAML scenario (orchestrate.scenario.schema's schema, read with
positions by orchestrate.scenario.source) or an SSP package (orchestrate.scenario.ssp.loader)."""

from __future__ import annotations

from pathlib import Path

from orchestrate.errors import UserError
from orchestrate.paths import display_path
from orchestrate.scenario.schema import Scenario, validate
from orchestrate.scenario.source import parse_yaml, read_input_file


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file: YAML, or an .ssp package."""
    file = Path(path)
    if file.suffix.lower() == ".ssp":
        from orchestrate.scenario.ssp.loader import load_ssp  # lxml: only for packages

        return load_ssp(file)
    data, src = parse_yaml(read_input_file(file, "scenario"), file)
    if isinstance(data, dict) and "fmus" not in data and "base" in data:
        raise UserError(f"{file.name} is a sweep file (it names a base scenario and the "
                        "values to vary), not a scenario", src.where(("base",), key=True),
                        f"run it with: orchestrate sweep {display_path(file)}")
    return validate(data, src)
