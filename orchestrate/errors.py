"""The user's mistakes as the orchestrator reports them, and the "did you mean" hint of the
messages.

* :class:`UserError`: something in the user's input is wrong (scenario file, FMU path,
  command-line argument). It carries the file, the place in it and the fix; the command line
  prints it as one message and exits with status 2, without a traceback.

* :class:`OutputError`: the run happened, but a result file could not be kept (the disk
  is full, the folder is not writable or has gone): names the file and the cause; the
  command line exits with status 1.

The other kind of failure, an FMU that answers a call with Discard, Error or Fatal during a
run, is :class:`orchestrate.fmi.names.FmuFailure` (it speaks of FMI statuses): the run stops,
the results recorded so far are kept, the command line exits with status 1.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Location:
    """A place in a file: 1-based line and column when known."""

    file: Path | None = None
    line: int | None = None
    col: int | None = None

    def __str__(self) -> str:
        parts = [str(self.file) if self.file is not None else "<scenario>"]
        if self.line is not None:
            parts.append(str(self.line))
            if self.col is not None:
                parts.append(str(self.col))
        return ":".join(parts)


class UserError(Exception):
    """A mistake in the user's input: one message naming the file, the place and the fix."""

    def __init__(self, message: str, where: Location | None = None, fix: str | None = None):
        super().__init__(message)
        self.message = message
        self.where = where
        self.fix = fix

    @property
    def file(self) -> Path | None:
        return self.where.file if self.where is not None else None

    @property
    def line(self) -> int | None:
        return self.where.line if self.where is not None else None

    @property
    def col(self) -> int | None:
        return self.where.col if self.where is not None else None

    def __str__(self) -> str:
        head = f"{self.where}: {self.message}" if self.where is not None else self.message
        return head if not self.fix else f"{head}\n  fix: {self.fix}"


class OutputError(Exception):
    """A result file could not be written: the file and the cause (e.g. "No space left on
    device (ENOSPC)"). No partial file is left under its name (orchestrate.results.atomic)."""

    def __init__(self, path: Path, cause: str):
        super().__init__(f"{path}: {cause}")
        self.path = path
        self.cause = cause

    def __str__(self) -> str:
        return f"cannot keep the result file {self.path}: {self.cause}"


def close_matches(word: str, choices: Sequence[str]) -> str:
    """"did you mean 'x'?"-style hint for a misspelt name, or ''."""
    found = difflib.get_close_matches(word, list(choices), n=3, cutoff=0.6)
    if not found:
        return ""
    return "did you mean " + " or ".join(repr(f) for f in found) + "?"
