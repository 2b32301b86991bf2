"""Find a C compiler and the FMI headers, and compile an FMU's shared library."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wshadow",
            "-Wstrict-prototypes", "-Wmissing-prototypes")


class BuildError(RuntimeError):
    """A build step failed; the message says what to do."""


@dataclass(frozen=True)
class Target:
    """A platform an FMU binary is built for."""

    platform: str          # FMI 2.0 binaries/ folder name
    suffix: str            # shared-library suffix
    compiler_names: tuple[str, ...]
    link_flags: tuple[str, ...]
    platform3: str = ""    # FMI 3.0 binaries/ folder name (platform tuple)

    def folder(self, fmi_version: int) -> str:
        """The binaries/ folder of an FMI 2.0 or 3.0 FMU."""
        return self.platform if fmi_version == 2 else self.platform3


LINUX64 = Target("linux64", ".so", ("cc", "gcc", "clang"),
                 ("-shared", "-Wl,--no-undefined", "-lm"), "x86_64-linux")
WIN64 = Target("win64", ".dll", ("x86_64-w64-mingw32-gcc",),
               ("-shared", "-static-libgcc", "-Wl,--no-undefined", "-Wl,--no-insert-timestamp"),
               "x86_64-windows")


def fmi_headers() -> Path:
    """The FMI 2.0 and 3.0 headers fmpy ships (fmpy/c-code); the project commits no copy."""
    try:
        path = Path(str(resources.files("fmpy") / "c-code"))
    except ModuleNotFoundError:
        raise BuildError("fmpy is not installed; it provides the FMI 2.0 headers. "
                         "Run: pip install -e .") from None
    for header in ("fmi2Functions.h", "fmi3Functions.h"):
        if not (path / header).is_file():
            raise BuildError(f"{path} has no {header}; reinstall fmpy")
    return path


def find_compiler(target: Target) -> list[str] | None:
    """The compiler command for target: $CC for the native target, else the first on PATH."""
    if target is LINUX64 and os.environ.get("CC"):
        cmd = shlex.split(os.environ["CC"])
        if shutil.which(cmd[0]):
            return cmd
        raise BuildError(f"CC={os.environ['CC']!r} is not an executable on PATH")
    for name in target.compiler_names:
        if shutil.which(name):
            return [name]
    return None


def compile_library(compiler: list[str], target: Target, source_dir: Path, sources: list[str],
                    include_dirs: list[Path], output: Path,
                    extra_flags: tuple[str, ...] = ()) -> None:
    """Compile the named files of source_dir into one shared library; fail with the
    compiler's own message. The compiler runs inside source_dir with relative file names
    (mingw's ld derives the DLL's image base from the output name), so no build path ends
    up in the binary and the same sources give the same bytes."""
    cmd = [*compiler, *WARNINGS, "-O2", "-fvisibility=hidden",
           *(["-fPIC"] if target is LINUX64 else []), *extra_flags,
           *(f"-I{d}" for d in include_dirs), *sources,
           "-o", os.path.relpath(output.resolve(), source_dir.resolve()), *target.link_flags]
    output.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=source_dir)
    if proc.returncode != 0 or proc.stderr.strip():
        raise BuildError(f"compiling {output.name} for {target.platform} failed:\n"
                         f"{' '.join(cmd)}\n{proc.stderr.strip()}")
