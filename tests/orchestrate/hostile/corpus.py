"""The hostile corpus of issue 22, generated: YAML bombs, FMUs and SSP packages made from a
good FMU by replacing or adding members (zip bombs, forged sizes, libraries that are none,
of another architecture, or without the FMI functions), and running the command line in
this process (so that any exception other than a UserError reaches the test)."""

from __future__ import annotations

import shutil
import struct
import subprocess
import zipfile
from pathlib import Path
from typing import Any

import fmpy
import pytest
import yaml

from orchestrate.cli import main

LIBRARY = f"binaries/{fmpy.platform}/Warner{fmpy.sharedLibraryExtension}"


def alias_bomb(levels: int = 9, width: int = 10) -> str:
    """A few hundred bytes of YAML whose aliases expand to width ** levels values."""
    lines = ["a0: &a0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def deep_flow(n: int = 50_000) -> str:
    return "[" * n + "]" * n + "\n"


def rebuilt(good: Path, target: Path, replace: dict[str, bytes] | None = None,
            add: dict[str, bytes] | None = None, compression: int = zipfile.ZIP_DEFLATED
            ) -> Path:
    """A copy of the archive good with members replaced and added."""
    replace, add = replace or {}, add or {}
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(target, "w", compression) as out:
        for info in src.infolist():
            out.writestr(info.filename, replace.get(info.filename, src.read(info)))
        for name, data in add.items():
            out.writestr(name, data)
    return target


def forge_size(path: Path, member: str, declared: int) -> None:
    """Rewrite the uncompressed size of member in its local header and in the central
    directory (a lying archive)."""
    data = bytearray(path.read_bytes())
    name = member.encode()
    for signature, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        at = 0
        while (at := data.find(signature, at)) >= 0:
            name_at = at + (30 if signature == b"PK\x03\x04" else 46)
            if data[name_at:name_at + len(name)] == name:
                data[at + offset:at + offset + 4] = struct.pack("<I", declared)
            at += 4
    path.write_bytes(bytes(data))


def elf_header(machine: int, bits: int = 64, e_type: int = 3) -> bytes:
    """The first 64 bytes of an ELF file (little-endian) for the machine."""
    ident = b"\x7fELF" + bytes([2 if bits == 64 else 1, 1, 1]) + bytes(9)
    return ident + struct.pack("<HHI", e_type, machine, 1) + bytes(40)


def pe_header(machine: int = 0x8664) -> bytes:
    """An MZ stub pointing at a PE header for the machine (a Windows DLL's first bytes)."""
    stub = bytearray(b"MZ" + bytes(62))
    stub[60:64] = struct.pack("<I", 64)
    return bytes(stub) + b"PE\x00\x00" + struct.pack("<H", machine) + bytes(18)


def partial_library(folder: Path, functions: list[str]) -> bytes:
    """A shared library exporting only the named functions (each returns 0)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    source = folder / "partial.c"
    source.write_text("".join(f"int {f}(void) {{ return 0; }}\n" for f in functions))
    lib = folder / "partial.so"
    subprocess.run([cc, "-shared", "-fPIC", "-o", str(lib), str(source)], check=True,
                   capture_output=True)
    return lib.read_bytes()


def scenario(folder: Path, fmu: Path, name: str = "s", **extra: Any) -> Path:
    data = {"fmus": {"w": {"path": str(fmu)}}, "stimuli": {"w.u": 0.5},
            "experiment": {"stop": 0.05, "step": 0.01}, **extra}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """orchestrate ARGS in this process: (exit status, stdout, stderr)."""
    status = main(list(args))
    out, err = capsys.readouterr()
    return status, out, err


def first_line(err: str) -> str:
    return err.strip().splitlines()[0] if err.strip() else ""
