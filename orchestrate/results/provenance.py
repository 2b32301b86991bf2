"""Where a result came from: each FMU's file, model name, GUID and SHA-256, the versions of
the tools, the git commit of the scenario's repository (when it is in one) and the command
line. Plain dictionaries, written into the run's JSON and shown by the report; the command
line goes to run.log instead (it differs between runs that give the same results, e.g. in
--out, and the JSON of the same scenario run twice is byte-identical)."""

from __future__ import annotations

import hashlib
import platform
import shlex
import subprocess
import sys
from collections.abc import Iterable, Sequence
from importlib import metadata
from pathlib import Path

from orchestrate.paths import display_path

TOOLS = ("helicopter-fmu", "fmpy", "numpy", "scipy", "matplotlib", "pydantic", "pyyaml")


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def fmu_entry(instance: str, path: Path, model_name: str, guid: str,
              generation_tool: str | None = None) -> dict[str, str | None]:
    """One FMU of the system (the model description's facts are given by the caller, which
    has read it already)."""
    return {"instance": instance, "file": display_path(path), "model": model_name, "guid": guid,
            "sha256": sha256(path), "generation_tool": generation_tool}


def tool_versions(names: Iterable[str] = TOOLS) -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def git_commit(folder: Path) -> dict[str, object] | None:
    """{'commit': hash, 'dirty': bool} of the repository holding folder; None when it is in
    none (or git is not installed)."""
    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(folder), *args], capture_output=True,
                                  text=True, timeout=10, check=False)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if not commit:
        return None
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status)}


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as typed (sys.argv, the program shown as 'orchestrate' when it is this
    package's entry point)."""
    args = list(sys.argv if argv is None else argv)
    if args and Path(args[0]).name in ("__main__.py", "orchestrate"):
        args[0] = "orchestrate"
    return shlex.join(args)


COMMAND = "command: "      # how run.log states the command line


def provenance(fmus: Sequence[dict[str, str | None]],
               scenario_file: Path | None) -> dict[str, object]:
    folder = scenario_file.parent if scenario_file is not None else Path.cwd()
    return {"fmus": list(fmus), "tools": tool_versions(), "git": git_commit(folder),
            "platform": platform.platform()}


def command_in_log(lines: Sequence[str]) -> str | None:
    """The command line a run.log states."""
    for line in lines:
        _, found, command = line.partition(f"orchestrate: {COMMAND}")
        if found:
            return command
    return None
