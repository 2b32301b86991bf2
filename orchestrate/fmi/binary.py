"""Is an extracted FMU's library one fmpy can load? Checked before fmpy loads it, so that a
user sees which FMU, which library and why, not a traceback from inside fmpy:

* the file ``binaries/<platform>/<modelIdentifier><ext>`` exists;
* its header is a shared library of this platform: ELF (Linux), PE (Windows) or Mach-O
  (macOS), of this machine's architecture and word size (read from the header, without
  loading it: an x86-64 library on an AArch64 machine, or a Windows DLL placed in
  ``binaries/linux64``, is named as such);
* it loads (the dynamic loader's reason otherwise, e.g. a missing dependency);
* it exports every FMI function fmpy binds when it loads an FMU of that kind (named when
  missing; the version module, orchestrate.fmi.v2 or v3, says which). The library is
  unloaded again after the check; fmpy loads it afresh.
"""

from __future__ import annotations

import _ctypes
import ctypes
import platform
import struct
import sys
from pathlib import Path

import fmpy

from orchestrate.errors import Location, UserError

ELF_MACHINES = {3: "i386", 8: "MIPS", 20: "PowerPC", 21: "PowerPC64", 40: "ARM",
                62: "x86-64", 183: "AArch64", 243: "RISC-V"}
PE_MACHINES = {0x14C: "i386", 0x8664: "x86-64", 0xAA64: "ARM64", 0x1C4: "ARM"}
_HOST_ELF = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183, "i386": 3,
             "i686": 3, "armv7l": 40, "riscv64": 243, "ppc64le": 21}
_HOST_PE = {"x86_64": 0x8664, "amd64": 0x8664, "arm64": 0xAA64, "aarch64": 0xAA64,
            "x86": 0x14C, "i386": 0x14C, "i686": 0x14C}
_MACHO = {b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe", b"\xca\xfe\xba\xbe", b"\xfe\xed\xfa\xcf"}


class BinaryError(UserError):
    """The FMU's library cannot be used here: names the FMU, the library and the reason."""


def _kind(header: bytes) -> str:
    if header[:4] == b"\x7fELF":
        return "ELF"
    if header[:2] == b"MZ":
        return "PE"
    if header[:4] in _MACHO:
        return "Mach-O"
    return "unknown"


_EXPECTED = {"linux": ("ELF", "a Linux shared library (ELF)"),
             "win": ("PE", "a Windows DLL (PE)"),
             "darwin": ("Mach-O", "a macOS library (Mach-O)")}
_NAMES = {"ELF": "a Linux/ELF shared library", "PE": "a Windows DLL (PE)",
          "Mach-O": "a macOS library (Mach-O)", "unknown": "not a shared library"}


def header_problem(header: bytes, fmi_platform: str, machine: str) -> str | None:
    """Why a library with this header cannot be loaded on fmi_platform (FMI 2.0: linux64,
    win64, darwin64, ...; FMI 3.0: x86_64-linux, x86_64-windows, ...) on this machine
    (platform.machine()), or None."""
    family = next((v for k, v in _EXPECTED.items() if k in fmi_platform), None)
    kind = _kind(header)
    if family is None:
        return None
    if kind != family[0]:
        described = _NAMES[kind]
        if kind == "unknown":
            described += f" (it starts with {header[:4]!r})"
        return f"is {described}, not {family[1]}"
    bits = 32 if fmi_platform.endswith("32") or fmi_platform.startswith(("x86-", "i686-")) \
        else 64
    if kind == "ELF":
        if len(header) < 20:
            return "is a truncated ELF file"
        word = {1: 32, 2: 64}.get(header[4])
        order = "<" if header[5] == 1 else ">"
        (e_type, e_machine) = struct.unpack(order + "HH", header[16:20])
        arch = ELF_MACHINES.get(e_machine, f"machine {e_machine}")
        host = _HOST_ELF.get(machine.lower())
        if word != bits:
            return f"is a {word}-bit ELF library ({arch}); {fmi_platform} needs {bits}-bit"
        if host is not None and e_machine != host and bits == 64:
            return (f"is built for {arch}; this machine is "
                    f"{ELF_MACHINES.get(host, machine)}")
        if e_type != 3:
            return f"is an ELF file of type {e_type}, not a shared library (type 3)"
    if kind == "PE" and len(header) >= 64:
        offset = struct.unpack("<I", header[60:64])[0]
        if header[offset:offset + 4] == b"PE\x00\x00":
            pe_machine = struct.unpack("<H", header[offset + 4:offset + 6])[0]
            host_pe = _HOST_PE.get(machine.lower())
            if host_pe is not None and bits == 64 and pe_machine != host_pe:
                return (f"is built for {PE_MACHINES.get(pe_machine, hex(pe_machine))}; this "
                        f"machine is {PE_MACHINES.get(host_pe, machine)}")
    return None


def _unload(dll: ctypes.CDLL) -> None:
    handle = dll._handle
    if sys.platform.startswith("win"):  # pragma: no cover - Windows
        _ctypes.FreeLibrary(handle)  # type: ignore[attr-defined]
    else:
        _ctypes.dlclose(handle)  # type: ignore[attr-defined]


def check_library(fmu: Path, folder: Path, model_identifier: str, fmi_platform: str,
                  functions: list[str], api: str, cosimulation: bool) -> None:
    """BinaryError unless the library of the FMU extracted into folder (in
    binaries/<fmi_platform>/) exists, is built for this platform and machine, loads, and
    exports every one of functions (those of the api, e.g. "FMI 2.0", that fmpy binds)."""
    shown = f"binaries/{fmi_platform}/{model_identifier}{fmpy.sharedLibraryExtension}"
    library = folder / shown
    where = Location(fmu)
    rebuild = f"rebuild the FMU with a binary for {fmi_platform} ({platform.machine()})"
    if not library.is_file():
        present = sorted(p.name for p in library.parent.iterdir()) if library.parent.is_dir() \
            else []
        raise BinaryError(f"FMU {fmu.name}: no library {shown} (modelIdentifier "
                          f"{model_identifier!r}; the folder holds: "
                          f"{', '.join(present) or 'nothing'})", where,
                          "the library must be named after the modelIdentifier; " + rebuild)
    with library.open("rb") as handle:
        header = handle.read(4096)
    problem = header_problem(header, fmi_platform, platform.machine())
    if problem is not None:
        raise BinaryError(f"FMU {fmu.name}: the library {shown} {problem}", where, rebuild)
    try:
        dll = ctypes.CDLL(str(library))
    except OSError as exc:
        raise BinaryError(f"FMU {fmu.name}: the library {shown} does not load: {exc}",
                          where, rebuild + " (and the libraries it needs installed)") from None
    try:
        missing = [name for name in functions if not hasattr(dll, name)]
    finally:
        _unload(dll)
    if missing:
        raise BinaryError(f"FMU {fmu.name}: the library {shown} does not export "
                          f"{len(missing)} {api} function{'s' if len(missing) > 1 else ''}: "
                          f"{', '.join(missing)}", where,
                          f"export the FMU with the whole {api} "
                          f"{'co-simulation' if cosimulation else 'Model Exchange'} API "
                          "(every function of its header, even those that only return an "
                          "error)")
