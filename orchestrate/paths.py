"""How paths are shown to the user."""

from __future__ import annotations

from pathlib import Path


def display_path(path: Path) -> str:
    """Relative to the current directory when the file is below it, else absolute."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
