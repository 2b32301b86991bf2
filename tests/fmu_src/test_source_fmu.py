"""The source FMU: sources/ of every FMU builds with `fmpy compile` (fmpy's CMake template)
on an FMU whose binaries were removed, and the compiled binary gives bit-identical results
to the prebuilt one (build_fmu's gcc -O2 against CMake's Release -O3: on x86-64 without
-march there is no FMA contraction and no reassociation, so the same IEEE operations run).

Also shown: fmpy's CMake template links no libm, so the compiled linux64 binary has
unresolved sin/cos/sqrt symbols that a host without libm cannot resolve (Python, libcosim
and Ecos have libm loaded, so it works there); passing
``CMAKE_C_STANDARD_LIBRARIES=-lm`` to fmpy.build.build_platform_binary fixes that.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from support import controller_or_skip, load, run_doc_snippet, simulate

from helirig.fmubuild.pipeline import available_models
from helirig.interop.case import Case, InputStep, Instance, mismatches
from helirig.interop.replay import run_fmpy
from helirig.interop.rig import CONTROLLER_OUTPUTS, HELI_OUTPUTS, SENSOR_OUTPUTS, closed_loop

MODELS = available_models()


def cmake_or_skip() -> dict[str, str]:
    """Environment for fmpy compile: the venv's bin first (pip's cmake lives there)."""
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    if shutil.which("cmake", path=env["PATH"]) is None:
        pytest.skip("cmake is not on PATH (pip install cmake)")
    return env


def strip_binaries(fmu: Path, out: Path) -> Path:
    """A copy of fmu without binaries/: a source-only FMU."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if not info.filename.startswith("binaries/"):
                dst.writestr(info, src.read(info.filename))
    return out


@pytest.fixture(scope="module")
def compiled(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
             ) -> dict[str, Path]:
    """name -> source FMU compiled by `python -m fmpy.cli compile` (as a user would)."""
    env = cmake_or_skip()
    out = tmp_path_factory.mktemp("source_fmus")
    result = {}
    for name, fmu in fmus.items():
        target = strip_binaries(fmu, out / f"{name}.fmu")
        proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(target)],
                              capture_output=True, text=True, env=env, cwd=out)
        assert proc.returncode == 0, f"fmpy compile {name}.fmu failed:\n{proc.stdout}\n" \
                                     f"{proc.stderr}"
        result[name] = target
    return result


def drive(name: str) -> tuple[Callable[[float], dict[str, float]], dict[str, object]]:
    """Input signals and start values that exercise the FMU (all inputs move)."""
    if name == "Helicopter":
        return (lambda t: {"u1": 2.0 + 1.5 * math.sin(1.3 * t),
                           "u2": -2.0 + 1.5 * math.sin(0.7 * t)}), {"theta": -2.2293}
    if name == "SensorNoise":
        return (lambda t: {"phi": math.sin(t), "theta": 0.5 * math.cos(2.1 * t)}), \
            {"seed": 3, "correlation": 0.4, "quant_phi": 1e-4, "bias_theta": 0.01}
    loaded_inputs = {"theta_ref": 0.2, "phi_ref": 0.5, "theta_meas": 0.05, "phi_meas": 0.1}
    return (lambda t: {k: v * math.sin((i + 1) * 0.9 * t)
                       for i, (k, v) in enumerate(loaded_inputs.items())}), {}


@pytest.mark.parametrize("name", MODELS)
def test_source_fmu_compiles_with_fmpy(name, fmus, compiled):
    if name not in fmus:
        pytest.skip(f"{name} is not among the built FMUs")
    with zipfile.ZipFile(compiled[name]) as zf:
        binaries = [n for n in zf.namelist() if n.startswith("binaries/") and n[-1] != "/"]
    assert binaries == [f"binaries/linux64/{name}.so"]


@pytest.mark.parametrize("name", MODELS)
def test_compiled_binary_is_bit_identical_to_the_prebuilt_one(name, fmus, compiled):
    if name not in fmus:
        pytest.skip(f"{name} is not among the built FMUs")
    inputs, start = drive(name)
    runs = []
    for path in (fmus[name], compiled[name]):
        loaded = load(path)
        try:
            outputs = [v.name for v in loaded.md.modelVariables
                       if v.causality == "output" and v.type == "Real"]
            runs.append(simulate(loaded, stop=5.0, step=0.01, outputs=outputs,
                                 start_values=start, inputs=inputs))
            assert not loaded.errors()
        finally:
            loaded.close()
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("corrected", [False, True], ids=["as-printed", "corrected"])
def test_compiled_helicopter_is_bit_identical_in_both_readings(fmus, compiled, corrected):
    runs = []
    for path in (fmus["Helicopter"], compiled["Helicopter"]):
        loaded = load(path)
        try:
            runs.append(simulate(loaded, stop=5.0, step=0.01,
                                 outputs=[o.split(".")[1] for o in HELI_OUTPUTS],
                                 start_values={"theta": -2.2293, "corrected": corrected},
                                 inputs=lambda t: {"u1": 3.0 if t >= 0.5 else 1.5,
                                                   "u2": -3.0 if t >= 1.0 else 0.0}))
        finally:
            loaded.close()
    assert np.array_equal(runs[0], runs[1])


def test_closed_loop_of_compiled_fmus_is_bit_identical(fmus, compiled):
    controller_or_skip(fmus)
    outputs = ("heli.theta", "heli.phi", "heli.omega1", "heli.omega2", *SENSOR_OUTPUTS,
               *CONTROLLER_OUTPUTS)
    prebuilt = closed_loop(fmus["Helicopter"], fmus["SensorNoise"], fmus["Controller"])
    source = closed_loop(compiled["Helicopter"], compiled["SensorNoise"],
                         compiled["Controller"])
    bad = mismatches(run_fmpy(prebuilt, outputs), run_fmpy(source, outputs))
    assert not bad, "; ".join(bad)


def test_linking_libm_makes_the_compiled_binary_self_contained(fmus, tmp_path):
    """fmpy's template links no libm; CMAKE_C_STANDARD_LIBRARIES=-lm adds it."""
    env = cmake_or_skip()
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf (binutils) is not on PATH")
    from fmpy import extract
    from fmpy.build import build_platform_binary

    unzipped = Path(extract(str(fmus["Helicopter"]), unzipdir=str(tmp_path / "heli")))
    shutil.rmtree(unzipped / "binaries")
    old_path = os.environ["PATH"]
    os.environ["PATH"] = env["PATH"]
    try:
        build_platform_binary(unzipped, build_dir=None,
                              cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    finally:
        os.environ["PATH"] = old_path
    so = unzipped / "binaries" / "linux64" / "Helicopter.so"
    dynamic = subprocess.run([readelf, "-d", str(so)], capture_output=True, text=True,
                             check=True).stdout
    assert "libm.so" in dynamic


# ---- the steps of docs/interop.md ---------------------------------------------------------------


def test_docs_fmpy_steps_run_and_agree_with_the_fmpy_loop(fmus, tmp_path):
    printed = run_doc_snippet("fmpy", fmus, tmp_path)
    t_end, theta_end = map(float, printed.strip().splitlines()[-1].split())
    case = Case((Instance("heli", fmus["Helicopter"], {"theta": -2.2293}),), 10.0, 0.01,
                inputs=(InputStep(0.0, "heli.u1", 1.5), InputStep(0.5, "heli.u1", 3.0),
                        InputStep(1.0, "heli.u2", -3.0)))
    expected = run_fmpy(case, ["heli.theta"], time_grid="multiplied")
    assert t_end == 10.0
    assert abs(theta_end - expected["heli.theta"][-1]) <= 1e-9


def test_fmi3_source_fmu_compiles_with_fmpy_and_runs_like_the_prebuilt_one(
        fmus3: dict[str, Path], tmp_path: Path) -> None:
    """The FMI 3.0 Helicopter without binaries: `fmpy compile` builds
    binaries/x86_64-linux from sources/buildDescription.xml, and fmpy.simulate_fmu gives
    bit for bit the prebuilt binary's result."""
    env = cmake_or_skip()
    target = strip_binaries(fmus3["Helicopter"], tmp_path / "Helicopter.fmu")
    proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(target)],
                          capture_output=True, text=True, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with zipfile.ZipFile(target) as zf:
        binaries = [n for n in zf.namelist() if n.startswith("binaries/") and n[-1] != "/"]
    assert binaries == ["binaries/x86_64-linux/Helicopter.so"]
    from fmpy import simulate_fmu
    kw: dict[str, object] = dict(stop_time=3.0, output_interval=0.01,
                                 start_values={"theta": -2.2293, "u1": 3.0, "u2": -1.0})
    prebuilt = simulate_fmu(str(fmus3["Helicopter"]), **kw)
    compiled_run = simulate_fmu(str(target), **kw)
    assert all(np.array_equal(prebuilt[n], compiled_run[n]) for n in prebuilt.dtype.names)
