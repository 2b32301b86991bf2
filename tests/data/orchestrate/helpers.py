"""Helpers shared by tests/orchestrate/: the test-only Probe FMU, scenario files
written into a temporary folder, and running the command line as a subprocess."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[3]
PROBE_SRC = Path(__file__).resolve().parent / "probe"
_BUILT: dict[str, Path] = {}


def build_probe(folder: Path) -> Path:
    """Compile tests/data/orchestrate/probe/probe.c into folder/Probe.fmu (once a session)."""
    if "probe" in _BUILT and _BUILT["probe"].is_file():
        return _BUILT["probe"]
    import fmpy
    from fmpy import platform, sharedLibraryExtension

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the test-only Probe FMU")
    headers = Path(fmpy.__file__).parent / "c-code"
    staging = folder / "probe_staging"
    lib = staging / "binaries" / platform / f"Probe{sharedLibraryExtension}"
    lib.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([cc, "-std=c99", "-O1", "-fPIC", "-shared", "-Wall",
                    f"-I{headers}", str(PROBE_SRC / "probe.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    shutil.copyfile(PROBE_SRC / "modelDescription.xml", staging / "modelDescription.xml")
    fmu = folder / "Probe.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        for path in sorted(staging.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(staging).as_posix())
    _BUILT["probe"] = fmu
    return fmu


def write_scenario(folder: Path, data: dict[str, Any], name: str = "scenario") -> Path:
    """Write data as folder/<name>.yaml (FMU paths as given: use absolute ones)."""
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def copy_example(name: str, folder: Path, fmus: dict[str, Path]) -> Path:
    """scenarios/<name>.yaml copied into folder with ../build/X.fmu replaced by fmus[X]."""
    text = (ROOT / "scenarios" / f"{name}.yaml").read_text(encoding="utf-8")
    for model, path in fmus.items():
        text = text.replace(f"../build/{model}.fmu", str(path))
    target = folder / f"{name}.yaml"
    target.write_text(text, encoding="utf-8")
    return target


def needs(fmus: dict[str, Path], *names: str) -> None:
    """Skip until every named FMU is part of the build."""
    missing = [n for n in names if n not in fmus]
    if missing:
        pytest.skip(f"{', '.join(m + '.fmu' for m in missing)} not part of the build yet "
                    "(the fmus fixture builds every modelDescription/*.toml)")


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """python orchestrate ARGS, run from cwd exactly as a user would (no installation)."""
    return subprocess.run([sys.executable, str(ROOT / "orchestrate"), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


FMI3_SRC = Path(__file__).resolve().parent / "fmi3"


def fmi3_stubs(source: str, function_types: str) -> str:
    """C definitions returning fmi3Error (NULL, nothing) for every function of fmpy's
    fmi3FunctionTypes.h that source does not define: fmpy's FMU3Slave binds all of them."""
    import re

    defined = set(re.findall(r"^[A-Za-z][\w \*]*?\b(fmi3\w+)\s*\(", source, re.M))
    out = ['#include "fmi3Functions.h"', ""]
    for ret, name, params in re.findall(
            r"typedef\s+([\w\* ]+?)\s*\b(fmi3\w+)TYPE\s*\(([^;]*?)\)\s*;", function_types, re.S):
        if name in defined:
            continue
        body = {"void": "", "fmi3Instance": "return NULL;",
                "const char*": "return NULL;"}.get(ret.replace(" ", ""), "return fmi3Error;")
        out.append(f"{ret} {name}({params}) {{ {body} }}")
    return "\n".join(out) + "\n"


def build_fmi3(folder: Path, model: str = "Gain3") -> Path:
    """Compile tests/data/orchestrate/fmi3/<model>.c (lower case; and stubs for the rest of
    the FMI 3.0 API) into folder/<model>.fmu, an FMI 3.0 Co-Simulation FMU (once a session):
    Gain3 (scalars, termination, Discard), Events3 (event mode) or Clocks3 (clocks)."""
    key = model.lower()
    if key in _BUILT and _BUILT[key].is_file():
        return _BUILT[key]
    import fmpy
    from fmpy import platform_tuple, sharedLibraryExtension

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the test-only FMI 3.0 FMUs")
    headers = Path(fmpy.__file__).parent / "c-code"
    staging = folder / f"{key}_staging"
    staging.mkdir(parents=True, exist_ok=True)
    source = (FMI3_SRC / f"{key}.c").read_text(encoding="utf-8")
    stubs = staging / f"{key}_stubs.c"
    stubs.write_text(fmi3_stubs(source, (headers / "fmi3FunctionTypes.h").read_text()),
                     encoding="utf-8")
    lib = staging / "binaries" / platform_tuple / f"{model}{sharedLibraryExtension}"
    lib.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([cc, "-std=c99", "-O1", "-fPIC", "-shared", "-Wall", f"-I{headers}",
                    str(FMI3_SRC / f"{key}.c"), str(stubs), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    description = FMI3_SRC / ("modelDescription.xml" if model == "Gain3" else f"{key}.xml")
    shutil.copyfile(description, staging / "modelDescription.xml")
    fmu = folder / f"{model}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        for path in sorted(staging.rglob("*")):
            if path.is_file() and path.suffix != ".c":
                zf.write(path, path.relative_to(staging).as_posix())
    _BUILT[key] = fmu
    return fmu
