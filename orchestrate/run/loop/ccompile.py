"""Compiling generated C into a shared library, cached by the hash of its source.

The compiler is ``$CC`` when set, else the first of ``cc``, ``gcc``, ``clang`` on PATH. The
library is built with the project's C flags (C99, -Wall -Wextra -Wpedantic -Werror, -O2;
-ffp-contract=off, so that no ``a * b + c`` becomes a fused multiply-add and the arithmetic
is exactly Python's) into the cache folder ``$ORCHESTRATE_CACHE``, else
``$XDG_CACHE_HOME/orchestrate``, else ``~/.cache/orchestrate``, as
``<name>-<sha256 of compiler, flags and source>.so`` (written under a temporary name and
renamed, so processes building the same source at once never load a half-written file).
A library found there is loaded without compiling; in a process each is loaded once. The
folder is created 0700, and a library is loaded from it only while it is owned by the user
and writable by no one else (POSIX): otherwise CompileError (the run uses the Python loop),
since whoever can write there could put code in the next run (docs/security.md).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
         *(() if sys.platform == "win32" else ("-fPIC",)), "-shared")
_LOADED: dict[Path, ctypes.CDLL] = {}


class CompileError(Exception):
    """No C compiler, or it failed; the message says which and why."""


def compiler() -> str | None:
    """The C compiler to use, or None."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc) or (cc if Path(cc).is_file() else None)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    return None


def cache_dir() -> Path:
    own = os.environ.get("ORCHESTRATE_CACHE")
    if own:
        return Path(own)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "orchestrate"


def library(source: str, name: str = "loop") -> ctypes.CDLL:
    """The shared library built from the C source (compiled once, then from the cache)."""
    cc = compiler()
    if cc is None:
        raise CompileError("no C compiler found (set CC, or install cc, gcc or clang)")
    key = hashlib.sha256("\0".join((cc, *FLAGS, sys.platform, source)).encode()).hexdigest()
    folder = cache_dir()
    path = folder / f"{name}-{key[:32]}.so"
    if path in _LOADED:
        return _LOADED[path]
    _private(folder)
    if not path.is_file():
        _build(cc, source, folder, path)
    try:
        lib = ctypes.CDLL(str(path))
    except OSError:               # a damaged file in the cache: build it again, once
        _build(cc, source, folder, path)
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise CompileError(f"cannot load {path}: {exc}") from None
    _LOADED[path] = lib
    return lib


def _private(folder: Path) -> None:
    """Create the cache folder 0700; CompileError when others could write into it."""
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        folder.mkdir(mode=0o700, exist_ok=True)
        info = folder.stat()
    except OSError as exc:
        raise CompileError(f"cannot create the cache folder {folder}: {exc}") from None
    if sys.platform != "win32" and (info.st_uid != os.getuid() or info.st_mode & 0o022):
        raise CompileError(f"the cache folder {folder} is not yours alone (owner {info.st_uid}, "
                           f"mode {info.st_mode & 0o777:o}); no compiled step loop is loaded "
                           "from it (chmod go-w it, or set ORCHESTRATE_CACHE)")


def _build(cc: str, source: str, folder: Path, path: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            c_file = Path(tmp) / f"{path.stem}.c"
            c_file.write_text(source, encoding="utf-8")
            built = Path(tmp) / path.name
            proc = subprocess.run([cc, *FLAGS, str(c_file), "-o", str(built)],
                                  capture_output=True, text=True, timeout=120)
            if proc.returncode != 0:
                detail = (proc.stderr or proc.stdout).strip().splitlines()
                raise CompileError(f"{Path(cc).name} failed on the generated step loop: "
                                   f"{detail[0] if detail else f'exit {proc.returncode}'}")
            os.replace(built, path)
    except OSError as exc:
        raise CompileError(f"cannot build in {folder}: {exc}") from None
    except subprocess.TimeoutExpired:
        raise CompileError(f"{Path(cc).name} took more than 120 s") from None
