"""Turning an SSP package's data into a scenario (as libcosim's ssp_loader turns the
parser's data into an execution): the scenario schema validates it, and messages name
<package>/SystemStructure.ssd and its lines."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from orchestrate.errors import Location
from orchestrate.scenario.schema import Scenario, validate
from orchestrate.scenario.source import Source
from orchestrate.scenario.ssp.reader import read_package


@dataclass
class PackageSource(Source):
    """Where a scenario read from an SSP package came from: file is the package, messages
    name <package>/SystemStructure.ssd and its lines, and the extracted files live as long
    as this object (that is, as long as the scenario)."""

    shown: Path | None = None
    keep: object = field(default=None, repr=False, compare=False)

    def where(self, path: Sequence[str | int], key: bool = False) -> Location:
        loc = super().where(path, key)
        return Location(self.shown, loc.line)       # lines of the SSD; no columns



def load_ssp(path: str | Path) -> Scenario:
    """Read an SSP package as a scenario. The package is extracted into a temporary folder
    that lives as long as the returned scenario; results default to results/<package
    stem>/."""
    package = read_package(path)
    file = package.file
    src = PackageSource(file=file, base_dir=file.resolve().parent, name=file.stem,
                        shown=package.shown, keep=package.folder)
    for key, pos in package.lines.items():
        src.values[key] = pos
        src.keys[key] = pos
    return validate(package.data, src)
