"""Fixtures of the FMI 3.0 import tests: the framework's FMI 3.0 test FMUs."""

from __future__ import annotations

from pathlib import Path

import pytest

from helirig.fmubuild.pipeline import build_test_fmus3


@pytest.fixture(scope="session")
def fw3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The framework's FMI 3.0 test FMUs (tests/fmus/fmi3/): name -> .fmu, built once a
    session."""
    return build_test_fmus3(tmp_path_factory.mktemp("fw3"))
