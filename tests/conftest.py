"""Shared fixtures: the project's FMUs, built once per test session from the sources."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from helirig.fmubuild.compiler import LINUX64
from helirig.fmubuild.pipeline import available_models, build_fmu

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session", autouse=True)
def step_loop_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Compiled step loops (orchestrate/run/loop/ccompile.py) go to a cache folder of this session,
    not the user's; subprocesses inherit it."""
    folder = tmp_path_factory.mktemp("orchestrate-cache")
    saved = os.environ.get("ORCHESTRATE_CACHE")
    os.environ["ORCHESTRATE_CACHE"] = str(folder)
    yield folder
    if saved is None:
        os.environ.pop("ORCHESTRATE_CACHE", None)
    else:
        os.environ["ORCHESTRATE_CACHE"] = saved


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Name -> path of every FMU the project defines, freshly built (linux64 + sources)."""
    out = tmp_path_factory.mktemp("fmus")
    return {name: build_fmu(name, out, targets=(LINUX64,)).fmu for name in available_models()}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Name -> path of the FMI 3.0 variant of every FMU (x86_64-linux + sources), freshly
    built from the same interface tables and model code."""
    out = tmp_path_factory.mktemp("fmus3")
    return {name: build_fmu(name, out, targets=(LINUX64,), fmi_version=3).fmu
            for name in available_models()}


@pytest.fixture(scope="session")
def helicopter_fmu(fmus: dict[str, Path]) -> Path:
    return fmus["Helicopter"]


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Name -> path of the project's test FMUs (tests/fmus/: termination, discards, warnings,
    capability flags), freshly built on the project's framework."""
    from tests.fmus.build import build_test_fmus

    return build_test_fmus(tmp_path_factory.mktemp("test_fmus"))
