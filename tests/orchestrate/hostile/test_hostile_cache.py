"""The compiled-loop cache (docs/security.md): created 0700, and no library is loaded from a
folder others can write to (the run uses the Python loop and says why)."""

from __future__ import annotations

import stat
from pathlib import Path

import pytest

from orchestrate import Instances, System, build_system, scenario_from_dict, simulate
from orchestrate.run.loop import ccompile


def _system(fmu: Path) -> System:
    return build_system(scenario_from_dict({
        "fmus": {"w": {"path": str(fmu)}}, "stimuli": {"w.u": 0.5},
        "experiment": {"stop": 0.05, "step": 0.01}}))


def test_the_cache_is_private(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                              test_fmus: dict[str, Path]) -> None:
    if ccompile.compiler() is None:
        pytest.skip("no C compiler")
    cache = tmp_path / "cache"
    monkeypatch.setenv("ORCHESTRATE_CACHE", str(cache))
    monkeypatch.setattr(ccompile, "_LOADED", {})
    system = _system(test_fmus["Warner"])
    with Instances(system) as live:
        first = simulate(system, live)
    assert first.loop == "c" and first.loop_note is None
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    cache.chmod(0o777)                    # now anyone could replace the library
    monkeypatch.setattr(ccompile, "_LOADED", {})
    with Instances(system) as live:
        second = simulate(system, live)
    assert second.loop == "python"
    assert second.loop_note == (f"the cache folder {cache} is not yours alone (owner 0, mode "
                                "777); no compiled step loop is loaded from it (chmod go-w "
                                "it, or set ORCHESTRATE_CACHE): the step loop ran in Python")
    assert second.data.tobytes() == first.data.tobytes()
