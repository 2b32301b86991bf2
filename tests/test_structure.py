"""The Python code's structure: arrows one way. The import graph of orchestrate/ and helirig/
(every import, function-local ones included) has no cycle; no module outside
orchestrate/__main__.py edits sys.path; the command line builds its parser without loading
the library; and orchestrate's stages import only the stages before them (the order
docs/scenario.md gives: errors < fmi < scenario < run < results < validation < control,
sweep, estimate < cli)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("orchestrate", "helirig")


def _modules() -> dict[str, Path]:
    mods: dict[str, Path] = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = path
    return mods


def _type_only(tree: ast.Module) -> set[ast.AST]:
    """The nodes inside `if TYPE_CHECKING:` blocks (imports for annotations, never run)."""
    inside: set[ast.AST] = set()
    for node in ast.walk(tree):
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
                and node.test.id == "TYPE_CHECKING"):
            for child in node.body:
                inside.update(ast.walk(child))
    return inside


def _imports(name: str, path: Path, mods: dict[str, Path], *,
             run_time_only: bool = False) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    skipped = _type_only(tree) if run_time_only else set()
    for node in ast.walk(tree):
        if node in skipped:
            continue
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join([*parts, base]) if base else ".".join(parts)
            targets = [base, *(f"{base}.{alias.name}" for alias in node.names)]
        for target in targets:
            while target and target not in mods:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as [a, b, ..., a], or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycle(package: str) -> None:
    mods = _modules()
    assert "orchestrate.scenario.ssp.reader" in mods and "helirig" in mods
    graph = {name: _imports(name, path, mods) for name, path in mods.items()}
    # the graph sees the edges that matter: the command line reaches the library lazily
    assert "orchestrate.results.files" in graph["orchestrate.cli.run"]
    inside = {n: {m for m in e if m.split(".")[0] == package} for n, e in graph.items()
              if n.split(".")[0] == package}
    cycle = _cycle(inside)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_sys_path_edits_outside_main() -> None:
    allowed = {ROOT / "orchestrate" / "__main__.py"}
    offenders = []
    for path in _modules().values():
        if path in allowed:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Attribute) and node.attr == "path"
                    and isinstance(node.value, ast.Name) and node.value.id == "sys"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, "sys.path used in " + ", ".join(offenders)


def test_the_parser_is_built_without_the_library() -> None:
    code = ("import sys, orchestrate.cli as cli\n"
            "cli.parser().parse_args(['run', 'x.yaml'])\n"
            "print(' '.join(sorted(m for m in sys.modules if m.startswith('orchestrate'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.split()
    # errors (UserError, exit 2) is all the CLI needs
    library = [m for m in out if not m.startswith("orchestrate.cli")
               and m not in ("orchestrate", "orchestrate.errors")]
    assert library == []
    assert "orchestrate.cli.sweep" in out


def test_orchestrate_does_not_import_the_project_namespace() -> None:
    mods = _modules()
    reaching = {name: sorted(m for m in _imports(name, path, mods) if m.startswith("helirig"))
                for name, path in mods.items() if name.startswith("orchestrate")}
    assert {n: r for n, r in reaching.items() if r} == {}


# ---- orchestrate's stages ------------------------------------------------------------------

# rank of each part of orchestrate: a module may import modules of its own rank or below
# (within a rank the cycle test keeps the arrows one way); the package's __init__ (the lazy
# public API) and __main__ stand above everything
STAGES = {
    "orchestrate.errors": 0, "orchestrate.paths": 0,
    "orchestrate.fmi": 1,
    "orchestrate.scenario": 2,
    "orchestrate.run": 3,
    "orchestrate.results": 4,
    "orchestrate.validation": 5,
    "orchestrate.control": 6, "orchestrate.sweep": 6, "orchestrate.estimate": 6,
    "orchestrate.cli": 7, "orchestrate.__main__": 8, "orchestrate": 8,
}


def _stage(module: str) -> tuple[str, int]:
    """The stage a module belongs to: the longest STAGES prefix of its dotted name."""
    probe = module
    while probe and probe not in STAGES:
        probe = probe.rpartition(".")[0]
    assert probe, f"{module} belongs to no stage: add its folder to STAGES"
    return probe, STAGES[probe]


def _stage_violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for name, targets in sorted(graph.items()):
        if not name.startswith("orchestrate"):
            continue
        stage, rank = _stage(name)
        for target in sorted(targets):
            if not target.startswith("orchestrate") or target == "orchestrate":
                continue
            other, other_rank = _stage(target)
            if other_rank > rank:
                out.append(f"{name} ({stage}) imports {target} ({other})")
    return out


def test_the_stage_check_finds_an_upward_import() -> None:
    graph = {"orchestrate.run.system": {"orchestrate.results.layout"},
             "orchestrate.results.layout": {"orchestrate.run.signals"},
             "orchestrate.run.signals": set()}
    assert _stage_violations(graph) == [
        "orchestrate.run.system (orchestrate.run) imports orchestrate.results.layout "
        "(orchestrate.results)"]


def test_every_module_of_orchestrate_has_a_stage_and_imports_no_later_one() -> None:
    mods = _modules()
    graph = {name: _imports(name, path, mods, run_time_only=True)
             for name, path in mods.items() if name.startswith("orchestrate")}
    # the graph sees the edges that matter: a stage reaches the ones before it
    assert "orchestrate.run.system" in graph["orchestrate.results.files"]
    assert "orchestrate.fmi.fmu_io" in graph["orchestrate.run.system"]
    assert _stage_violations(graph) == []


# ---- the FMI seam --------------------------------------------------------------------------

VERSIONED = ("fmi1", "fmi2", "fmi3", "FMU1", "FMU2", "FMU3")
VERSIONED_MODULES = ("fmpy.fmi1", "fmpy.fmi2", "fmpy.fmi3")


def _docstrings(tree: ast.AST) -> set[int]:
    """id() of every docstring node (module, class, function)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                out.add(id(body[0].value))
    return out


def _versioned_names(source: str) -> list[str]:
    """What a module outside orchestrate/fmi/ must not do: import a version module of fmpy,
    name an identifier of an FMI version (fmi2DoStep, FMU2Slave, ...), or spell an FMI
    version's function name in a string (messages take the C names from the version module:
    ``Instance.call_name``, ``RawCall.name``, ``FmuFailure.function``). Docstrings may name
    them."""
    tree = ast.parse(source)
    docs = _docstrings(tree)
    found: list[str] = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
            found += [f"{node.lineno}: import {n}" for n in names
                      if n.startswith(VERSIONED_MODULES)]
            names = [a.asname or "" for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if (node.module or "").startswith(VERSIONED_MODULES):
                found.append(f"{node.lineno}: from {node.module} import ...")
            names = [a.name for a in node.names] + [a.asname or "" for a in node.names]
        elif isinstance(node, ast.Name):
            names = [node.id]
        elif isinstance(node, ast.Attribute):
            names = [node.attr]
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names = [node.name]
        elif isinstance(node, ast.arg):
            names = [node.arg]
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and id(node) not in docs):
            found += [f"{getattr(node, 'lineno', '?')}: string {node.value[:40]!r}"
                      for word in VERSIONED if word in node.value][:1]
        found += [f"{node.lineno}: {n}" for n in names if n.startswith(VERSIONED)]  # type: ignore[attr-defined]
    return found


def test_the_seam_check_finds_versioned_names() -> None:
    source = ("from fmpy.fmi2 import FMU2Slave\nimport fmpy.fmi3 as f\n"
              "x = lib.fmi2DoStep\nif name == 'fmi2DoStep': pass\n"
              "def f():\n    '''fmi2Reset in a docstring is fine'''\n    return fmi3Status\n")
    found = _versioned_names(source)
    assert [f.split(":")[0] for f in found] == ["1", "1", "2", "3", "4", "7"], found
    assert _versioned_names("import fmpy\nfrom fmpy.util import validate_signal\n"
                            "x = slave.call_name('DoStep')\n") == []


def test_only_orchestrate_fmi_knows_an_fmi_version() -> None:
    """Nothing outside orchestrate/fmi/ imports fmpy.fmi1/2/3 or names an FMI version's
    functions or types; the C loop writer takes the C names and types from the version
    module (Instance.version)."""
    offenders = {}
    for name, path in _modules().items():
        if not name.startswith("orchestrate") or name.startswith("orchestrate.fmi"):
            continue
        found = _versioned_names(path.read_text(encoding="utf-8"))
        if found:
            offenders[str(path.relative_to(ROOT))] = found
    assert offenders == {}
