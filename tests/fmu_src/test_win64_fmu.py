"""One FMU for several platforms: the win64 DLL that build_fmu cross-compiles with
mingw-w64 (Debian: gcc-mingw-w64-x86-64).

What is shown (without running Windows code; nothing here executes the DLL):

* every FMU gets binaries/win64/<modelIdentifier>.dll, a PE32+ x86-64 DLL, next to the
  unchanged linux64 binary and modelDescription.xml;
* the DLL exports every function of FMI 2.0's fmi2Functions.h, common, model exchange and
  co-simulation (the list is read from the header fmpy ships), and nothing else;
* it imports only Windows system libraries (KERNEL32.dll, msvcrt.dll, api-ms-win-crt-*):
  no libgcc_s / libwinpthread / other mingw runtime DLL a user would not have;
* two builds give the same DLL bytes;
* without the cross compiler the build still succeeds for linux64 and says why win64 is
  missing.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from helirig.fmubuild import compiler
from helirig.fmubuild.compiler import LINUX64, fmi_headers
from helirig.fmubuild.pipeline import available_models, build_fmu

OBJDUMP = "x86_64-w64-mingw32-objdump"
ALLOWED_IMPORTS = re.compile(r"^(kernel32\.dll|msvcrt\.dll|api-ms-win-crt-[a-z0-9-]+\.dll)$",
                             re.IGNORECASE)
MINGW_RUNTIME = re.compile(r"^(libgcc|libwinpthread|libstdc\+\+|libssp|libquadmath)",
                           re.IGNORECASE)


def header_functions() -> dict[str, list[str]]:
    """fmi2 functions of fmi2Functions.h by section: common, model exchange, co-simulation."""
    text = (fmi_headers() / "fmi2Functions.h").read_text(encoding="utf-8")
    body = text[text.rindex("Common Functions"):]
    me = body.index("Functions for FMI2 for Model Exchange")
    cs = body.index("Functions for FMI2 for Co-Simulation")
    names = re.compile(r"FMI2_Export\s+\w+TYPE\s+(fmi2\w+)\s*;")
    return {"common": names.findall(body[:me]), "model exchange": names.findall(body[me:cs]),
            "co-simulation": names.findall(body[cs:])}


def pe_info(dll: Path) -> tuple[str, list[str], list[str]]:
    """(file format, exported names, imported DLL names) from objdump -p."""
    out = subprocess.run([OBJDUMP, "-p", str(dll)], capture_output=True, text=True,
                         check=True).stdout
    fmt = re.search(r"file format (\S+)", out)
    imports = re.findall(r"^\s*DLL Name:\s*(\S+)", out, re.MULTILINE)
    table = out[out.index("[Ordinal/Name Pointer] Table"):] if \
        "[Ordinal/Name Pointer] Table" in out else ""
    exports = re.findall(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", table, re.MULTILINE)
    return (fmt.group(1) if fmt else "?"), exports, imports


@pytest.fixture(scope="module")
def win64_fmus(tmp_path_factory: pytest.TempPathFactory, fmus: dict[str, Path]
               ) -> dict[str, Path]:
    """The project's FMUs built for linux64 and win64 (skip when mingw-w64 is missing)."""
    if shutil.which(compiler.WIN64.compiler_names[0]) is None:
        pytest.skip(f"{compiler.WIN64.compiler_names[0]} not on PATH "
                    "(Debian: apt-get install gcc-mingw-w64-x86-64)")
    if shutil.which(OBJDUMP) is None:
        pytest.skip(f"{OBJDUMP} not on PATH (Debian: binutils-mingw-w64-x86-64)")
    out = tmp_path_factory.mktemp("win64")
    built = {}
    for name in fmus:
        result = build_fmu(name, out)
        assert result.platforms == ("linux64", "win64"), result.skipped
        built[name] = result.fmu
    return built


@pytest.fixture(scope="module")
def dlls(win64_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
         ) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("dlls")
    found = {}
    for name, fmu in win64_fmus.items():
        with zipfile.ZipFile(fmu) as zf:
            member = f"binaries/win64/{name}.dll"
            assert member in zf.namelist()
            found[name] = Path(zf.extract(member, out / name))
    return found


MODELS = available_models()


def test_the_header_lists_34_cs_functions_of_44():
    functions = header_functions()
    assert len(functions["common"]) == 25
    assert len(functions["model exchange"]) == 10
    assert len(functions["co-simulation"]) == 9
    assert sum(map(len, functions.values())) == 44


@pytest.mark.parametrize("name", MODELS)
def test_dll_is_x86_64_and_exports_every_fmi2_function(name, dlls):
    if name not in dlls:
        pytest.skip(f"{name} is not among the built FMUs")
    fmt, exports, _ = pe_info(dlls[name])
    assert fmt == "pei-x86-64"
    functions = header_functions()
    required = {f for fs in functions.values() for f in fs}   # both interfaces
    missing = sorted(required - set(exports))
    assert not missing, f"{name}.dll does not export {missing}"
    stray = sorted(e for e in exports if e not in {f for fs in functions.values() for f in fs})
    assert not stray, f"{name}.dll exports more than fmi2 functions: {stray}"


@pytest.mark.parametrize("name", MODELS)
def test_dll_imports_only_windows_system_libraries(name, dlls):
    if name not in dlls:
        pytest.skip(f"{name} is not among the built FMUs")
    _, _, imports = pe_info(dlls[name])
    assert imports, "objdump found no import table"
    runtime = [i for i in imports if MINGW_RUNTIME.match(i)]
    assert not runtime, f"{name}.dll needs mingw runtime DLLs {runtime}"
    other = [i for i in imports if not ALLOWED_IMPORTS.match(i)]
    assert not other, f"{name}.dll imports {other} beyond the Windows system libraries"


@pytest.mark.parametrize("name", MODELS)
def test_win64_build_leaves_the_rest_of_the_fmu_unchanged(name, fmus, win64_fmus):
    """Same modelDescription.xml, sources and linux64 binary as the linux-only build."""
    if name not in win64_fmus:
        pytest.skip(f"{name} is not among the built FMUs")
    with zipfile.ZipFile(fmus[name]) as a, zipfile.ZipFile(win64_fmus[name]) as b:
        only_win = sorted(set(b.namelist()) - set(a.namelist()))
        assert only_win == [f"binaries/win64/{name}.dll"]
        for member in a.namelist():
            assert a.read(member) == b.read(member), member


def test_build_without_mingw_says_why_win64_is_missing(tmp_path, monkeypatch):
    real_which = shutil.which
    monkeypatch.setattr(compiler.shutil, "which",
                        lambda cmd, *a, **k: None if "mingw" in cmd else real_which(cmd, *a, **k))
    result = build_fmu("SensorNoise", tmp_path)
    assert result.platforms == (LINUX64.platform,)
    assert len(result.skipped) == 1
    assert "win64" in result.skipped[0]
    assert "gcc-mingw-w64-x86-64" in result.skipped[0]
    with zipfile.ZipFile(result.fmu) as zf:
        assert not [n for n in zf.namelist() if n.startswith("binaries/win64/")]


def test_win64_dll_is_reproducible(tmp_path, win64_fmus):
    """Two builds of the same sources give the same DLL bytes (no PE time stamp)."""
    name = "SensorNoise" if "SensorNoise" in win64_fmus else next(iter(win64_fmus))
    again = build_fmu(name, tmp_path).fmu
    member = f"binaries/win64/{name}.dll"
    with zipfile.ZipFile(win64_fmus[name]) as a, zipfile.ZipFile(again) as b:
        assert a.read(member) == b.read(member)


# ---- FMI 3.0 -------------------------------------------------------------------------------

def fmi3_header_functions() -> list[str]:
    """Every function fmi3Functions.h declares (all interfaces)."""
    text = (fmi_headers() / "fmi3Functions.h").read_text(encoding="utf-8")
    return re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+)\s*;", text)


@pytest.fixture(scope="module")
def fmi3_dlls(win64_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
              ) -> dict[str, Path]:
    """binaries/x86_64-windows/<id>.dll of the FMI 3.0 FMUs (the win64_fmus fixture has
    checked that mingw-w64 is present)."""
    out = tmp_path_factory.mktemp("fmi3-win64")
    found = {}
    for name in win64_fmus:
        result = build_fmu(name, out, fmi_version=3)
        assert result.platforms == ("x86_64-linux", "x86_64-windows"), result.skipped
        with zipfile.ZipFile(result.fmu) as zf:
            found[name] = Path(zf.extract(f"binaries/x86_64-windows/{name}.dll", out / name))
    return found


@pytest.mark.parametrize("name", MODELS)
def test_fmi3_dll_exports_every_fmi3_function_and_nothing_else(name, fmi3_dlls):
    fmt, exports, imports = pe_info(fmi3_dlls[name])
    assert fmt == "pei-x86-64"
    required = set(fmi3_header_functions())
    assert len(required) > 70
    assert sorted(exports) == sorted(required)
    assert imports and all(ALLOWED_IMPORTS.match(i) for i in imports), imports
