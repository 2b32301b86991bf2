"""The build of one FMU: interface -> generated C -> compile per platform -> pack."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

from helirig import ROOT
from helirig.fmubuild.c_variables import c_header, c_source
from helirig.fmubuild.compiler import (
    LINUX64,
    WIN64,
    BuildError,
    Target,
    compile_library,
    find_compiler,
    fmi_headers,
)
from helirig.fmubuild.interface import InterfaceError, ModelInterface, load_interface
from helirig.fmubuild.model_description import Dependencies, model_description_xml
from helirig.fmubuild.model_description3 import build_description_xml, model_description3_xml
from helirig.fmubuild.package import pack

INTERFACE_DIR = ROOT / "modelDescription"
FMI3_SUBDIR = "fmi3"   # the FMI 3.0 FMUs go to <out>/fmi3/
SOURCE_DIR = ROOT / "fmu_src"
FRAMEWORK = "framework"


@dataclass(frozen=True)
class BuildResult:
    fmu: Path
    platforms: tuple[str, ...]
    skipped: tuple[str, ...]   # one line per platform that was not built, with the reason


def available_models() -> list[str]:
    return sorted(p.stem for p in INTERFACE_DIR.glob("*.toml"))


def _components(iface: ModelInterface, source_dir: Path) -> list[Path]:
    """Source folders of the FMU: the framework, shared components, the model's own folder."""
    paths = [source_dir / f for f in (FRAMEWORK, *iface.folders)]
    for path in paths:
        if not path.is_dir():
            raise BuildError(f"{iface.source}: [build] names {path.name!r}, but {path} is missing")
    return paths


def load_dependencies(iface: ModelInterface,
                      source_dir: Path = SOURCE_DIR) -> tuple[Dependencies | None, str]:
    """The generated <ModelStructure> dependency lists of an FMU with states (from its own
    source folder) and the file's name for messages; (None, "") for an FMU without."""
    if iface.dependencies is None:
        return None, ""
    path = _components(iface, source_dir)[-1] / iface.dependencies
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InterfaceError(f"{iface.source}: [model_exchange] dependencies: {path} is "
                             f"missing; run python build_fmu.py to generate it") from None
    except json.JSONDecodeError as exc:
        raise InterfaceError(f"{path}:{exc.lineno}:{exc.colno}: {exc.msg}; regenerate it "
                             f"(python build_fmu.py)") from None
    return {k: doc.get(k, {}) for k in ("continuous", "initial")}, str(path)


FMI3_LAYER = "fmi3_"   # the framework's files of the FMI 3.0 layer (fmi3_*.c, fmi3_*.h)


def stage_sources(iface: ModelInterface, sources: Path,
                  source_dir: Path = SOURCE_DIR, fmi_version: int = 2) -> list[str]:
    """Copy the FMU's C sources flat into sources/ with the generated variable files (for
    FMI 2.0 without the framework's FMI 3.0 layer); return the names of the .c files (the
    modelDescription's <SourceFiles>, FMI 3.0's buildDescription.xml)."""
    sources.mkdir(parents=True, exist_ok=True)
    seen: dict[str, Path] = {}
    for folder in _components(iface, source_dir):
        for path in sorted(folder.glob("*.[ch]")):
            if fmi_version == 2 and path.name.startswith(FMI3_LAYER):
                continue
            if path.name in seen:
                raise BuildError(f"{path} and {seen[path.name]} have the same name; the source "
                                 f"FMU keeps its files in one folder, so rename one")
            seen[path.name] = path
            shutil.copyfile(path, sources / path.name)
    (sources / "fmu_variables.h").write_text(c_header(iface, fmi_version), encoding="utf-8")
    (sources / "fmu_variables.c").write_text(c_source(iface, fmi_version), encoding="utf-8")
    return sorted(p.name for p in sources.glob("*.c"))


def build_fmu(name: str, out_dir: Path, targets: tuple[Target, ...] = (LINUX64, WIN64),
              required: tuple[Target, ...] = (LINUX64,), *,
              interface_dir: Path = INTERFACE_DIR, source_dir: Path = SOURCE_DIR,
              fmi_version: int = 2) -> BuildResult:
    """Build out_dir/<name>.fmu (FMI 2.0) or out_dir/fmi3/<name>.fmu (fmi_version=3) with a
    binary for every target whose compiler is present (from the project's interface tables
    and sources, or from copies elsewhere)."""
    iface = load_interface(interface_dir / f"{name}.toml")
    if iface.fmi_version == 3 and fmi_version != 3:
        raise BuildError(f"{iface.source}: an FMI 3.0-only table ([model] fmi_version = 3) "
                         f"builds as FMI 3.0 only")
    staging = out_dir / ".staging" / (name if fmi_version == 2 else f"{name}.fmi3")
    if staging.exists():
        shutil.rmtree(staging)
    source_files = stage_sources(iface, staging / "sources", source_dir, fmi_version)
    dependencies, where = load_dependencies(iface, source_dir)
    if fmi_version == 2:
        description = model_description_xml(iface, source_files, dependencies, where)
    else:
        description = model_description3_xml(iface, dependencies, where)
        (staging / "sources" / "buildDescription.xml").write_bytes(
            build_description_xml(iface, source_files))
    (staging / "modelDescription.xml").write_bytes(description)
    headers = fmi_headers()
    built: list[str] = []
    skipped: list[str] = []
    for target in targets:
        compiler = find_compiler(target)
        if compiler is None:
            if target in required:
                raise BuildError(f"no C compiler for {target.platform} found (looked for "
                                 f"{', '.join(target.compiler_names)} and $CC); install one, "
                                 f"e.g. apt-get install gcc")
            skipped.append(f"{target.folder(fmi_version)}: {target.compiler_names[0]} not "
                           f"found (Debian: apt-get install gcc-mingw-w64-x86-64)")
            continue
        library = staging / "binaries" / target.folder(fmi_version) / f"{name}{target.suffix}"
        compile_library(compiler, target, staging / "sources", source_files,
                        [Path("."), headers], library)
        built.append(target.folder(fmi_version))
    fmu = (out_dir if fmi_version == 2 else out_dir / FMI3_SUBDIR) / f"{name}.fmu"
    pack(staging, fmu)
    shutil.rmtree(staging)
    return BuildResult(fmu=fmu, platforms=tuple(built), skipped=tuple(skipped))


# The framework's FMI 3.0 test FMUs (FMI 3.0-only tables, [model] fmi_version = 3): every
# FMI 3.0 type, arrays, event mode, early return, clocks, termination, discards. Not product
# FMUs: python build_fmu.py builds them only with --test-fmus DIR.
TEST_FMUS3_DIR = ROOT / "tests" / "fmus" / "fmi3"


def fmi3_test_fmu_names() -> list[str]:
    return sorted(p.stem for p in TEST_FMUS3_DIR.glob("*.toml"))


def build_test_fmus3(out: Path, names: list[str] | None = None,
                     targets: tuple[Target, ...] = (LINUX64,)) -> dict[str, Path]:
    """Build the FMI 3.0 test FMUs into out/fmi3/ (each from the framework and its folder
    under tests/fmus/fmi3/): name -> .fmu path."""
    sources = out / ".test_sources"
    if sources.exists():
        shutil.rmtree(sources)
    shutil.copytree(SOURCE_DIR / FRAMEWORK, sources / FRAMEWORK)
    built: dict[str, Path] = {}
    for name in names or fmi3_test_fmu_names():
        for folder in load_interface(TEST_FMUS3_DIR / f"{name}.toml").folders:
            shutil.copytree(TEST_FMUS3_DIR / folder, sources / folder, dirs_exist_ok=True)
        built[name] = build_fmu(name, out, targets=targets, interface_dir=TEST_FMUS3_DIR,
                                source_dir=sources, fmi_version=3).fmu
    shutil.rmtree(sources)
    return built
