"""Result files written whole or not at all: every result file (CSV, Parquet, MAT, JSON,
PNG, the report, sweep tables and trajectories, JUnit) is written to a temporary name in
its own folder (``.<stem>.tmp-XXXXXXXX<suffix>``), flushed to the disk, and renamed to its
name when complete (``os.replace``: atomic on POSIX and Windows). A reader never finds a
truncated file under a result's name; when the disk is full, the folder is not writable or
has gone, the temporary file is removed and ``OutputError`` names the file and the cause
(the command line: exit status 1, the run happened but its results could not be kept).
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from orchestrate.errors import OutputError


def _mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def failure(path: Path, exc: OSError) -> OutputError:
    """The OutputError of an OSError while writing path."""
    code = errno.errorcode.get(exc.errno or 0, "")
    cause = f"{exc.strerror or exc}" + (f" ({code})" if code else "")
    return OutputError(path, cause)


@contextlib.contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary path beside path to write to; renamed to path when the block ends
    without an exception (OutputError for an OSError; the temporary file removed)."""
    tmp: Path | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.stem}.tmp-", suffix=path.suffix,
                                    dir=path.parent)
        os.close(fd)
        tmp = Path(name)
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp, _mode())
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise failure(path, exc) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                tmp.unlink()


def write_with(path: Path, writer: Callable[[Path], object]) -> Path:
    """writer(temporary path) writes the file; then it becomes path."""
    with replacing(path) as tmp:
        writer(tmp)
    return path


def write_bytes(path: Path, data: bytes) -> Path:
    return write_with(path, lambda tmp: tmp.write_bytes(data))


def write_text(path: Path, text: str) -> Path:
    return write_with(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
