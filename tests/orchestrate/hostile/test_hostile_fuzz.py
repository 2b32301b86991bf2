"""Fuzzing (issue 22): hypothesis-generated YAML (random nesting, anchors and aliases, tags,
types, keys near the schema's) into the scenario, sweep and estimation loaders and the YAML
loader they share (scenario/source.py), and random byte and member mutations of an
FMU and of an SSP package into `run`. Every case ends in a UserError (exit 2), a run (exit 0,
or 1 when the FMU stops it), never another exception, within a time bound per case.

Derandomised (the same cases on every run, so that CI is not flaky) and bounded: the
example counts below, a deadline per case. The library inside the FMU is not mutated: an FMU
is code (docs/security.md), and a flipped instruction may crash the process that runs it;
mutations of the archive's bytes reach it only through the ZIP's CRC check."""

from __future__ import annotations

import contextlib
import shutil
import tempfile
import time
import zipfile
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrate.cli import main
from orchestrate.errors import UserError
from orchestrate.estimate.spec import load_estimation
from orchestrate.scenario.load import load_scenario
from orchestrate.scenario.source import parse_yaml
from orchestrate.sweep.checks import load_sweep
from tests.orchestrate.hostile.corpus import LIBRARY

YAML_CASES = 120       # per loader
FMU_CASES = 40
SSP_CASES = 25
PER_CASE = 5.0         # seconds: the bound every case must end within

FUZZ = settings(max_examples=YAML_CASES, deadline=timedelta(seconds=PER_CASE),
                derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])

SCHEMA_KEYS = ["fmus", "path", "parameters", "start", "connections", "stimuli",
               "experiment", "stop", "step", "algorithm", "output", "format", "plot",
               "validation", "reference", "instance", "tolerance", "base", "grid",
               "samples", "count", "seed", "metrics", "name", "kind", "signal",
               "step_multiple", "interval", "record", "description"]
NEAR_KEYS = ["fmu", "Fmus", "stimulus", "experment", "stpe", "parameter", "connection",
             "algoritm", "outputs", "sample", "metric"]


def _scalar() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(["1", "-0.5", "1e-10", ".inf", "-.inf", ".nan", "0x1f", "0o17",
                         "true", "false", "yes", "~", "null", "''", '"q"', "gauss-seidel",
                         "jacobi", "w.u", "w.y -> w.u", "!!binary aGk=", "!!python/name:os",
                         "!!float x", "1_000", "2001-12-14", "99999999999999999999999",
                         "{", "]", ":", "- x", "'unterminated", "*undefined", "&", "|",
                         "\t", "%YAML 1.1", "? complex"]),
        st.text(alphabet="ab x.-:#'\"\\é\u2028\x00", max_size=8).map(repr),
        st.floats(allow_nan=True).map(repr))


def _key() -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(SCHEMA_KEYS + NEAR_KEYS),
                     st.text(alphabet="abcwuy.", min_size=1, max_size=6))


@st.composite
def yaml_text(draw: st.DrawFn) -> str:
    """Flow-style YAML with anchors, aliases (to earlier anchors, to none), tags, nesting."""
    anchors: list[str] = []

    def node(depth: int) -> str:
        kind = draw(st.integers(0, 9 if depth < 5 else 2))
        if kind <= 2:
            text = draw(_scalar())
        elif kind == 3 and anchors:
            return "*" + draw(st.sampled_from([*anchors, "nope"]))
        elif kind <= 6:
            n = draw(st.integers(0, 3))
            text = "{" + ", ".join(f"{draw(_key())}: {node(depth + 1)}" for _ in range(n)) + "}"
        else:
            n = draw(st.integers(0, 4))
            text = "[" + ", ".join(node(depth + 1) for _ in range(n)) + "]"
        if draw(st.integers(0, 5)) == 0:
            name = f"a{len(anchors)}"
            anchors.append(name)
            text = f"&{name} {text}"
        return text

    top = {k: node(1) for k in draw(st.lists(_key(), min_size=0, max_size=6, unique=True))}
    text = "".join(f"{k}: {v}\n" for k, v in top.items())
    if anchors and draw(st.booleans()):   # a bomb of a few levels over the anchors
        width = draw(st.integers(2, 12))
        text += "bomb: [" + ", ".join([f"*{anchors[-1]}"] * width) + "]\n"
    return text


def _loads(kind: str, text: str, folder: Path) -> None:
    path = folder / f"f_{kind}.yaml"
    path.write_text(text, encoding="utf-8")
    started = time.perf_counter()
    try:
        if kind == "scenario":
            load_scenario(path)
        elif kind == "sweep":
            load_sweep(path)
        elif kind == "estimation":
            load_estimation(path)
        else:
            parse_yaml(text, path)
    except UserError as exc:   # one message: the place, what, the fix
        assert exc.message and len(str(exc).splitlines()) <= 2, str(exc)
    assert time.perf_counter() - started < PER_CASE


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory, test_fmus: dict[str, Path]) -> Path:
    """A folder with a valid scenario s.yaml (the base of the fuzzed sweeps)."""
    out = tmp_path_factory.mktemp("fuzz")
    shutil.copy(test_fmus["Warner"], out / "Warner.fmu")
    (out / "s.yaml").write_text(yaml.safe_dump({
        "fmus": {"w": {"path": "Warner.fmu"}}, "stimuli": {"w.u": 0.5},
        "experiment": {"stop": 0.05, "step": 0.01}}))
    return out


@pytest.mark.parametrize("kind", ["scenario", "sweep", "estimation", "yaml"])
def test_fuzzed_yaml_documents(folder: Path, kind: str) -> None:
    @FUZZ
    @given(yaml_text())
    def case(text: str) -> None:
        _loads(kind, text, folder)

    case()


def _base_scenario() -> dict[str, Any]:
    return {"fmus": {"w": {"path": "Warner.fmu", "parameters": {"u_max": 2.0}}},
            "stimuli": {"w.u": 0.5},
            "experiment": {"start": 0.0, "stop": 0.05, "step": 0.01},
            "algorithm": "jacobi", "output": {"format": "csv"}}


_values = st.one_of(st.none(), st.booleans(), st.integers(-2**40, 2**40),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.text(max_size=8), st.lists(st.integers(), max_size=3),
                    st.dictionaries(st.sampled_from(SCHEMA_KEYS), st.integers(), max_size=2))


@st.composite
def near_scenarios(draw: st.DrawFn) -> dict[str, Any]:
    """The base scenario with values replaced and keys renamed near the schema's."""
    data = _base_scenario()
    for _ in range(draw(st.integers(1, 4))):
        node: Any = data
        while isinstance(node, dict) and node and draw(st.booleans()):
            key = draw(st.sampled_from(sorted(node)))
            if not isinstance(node[key], dict):
                break
            node = node[key]
        if not isinstance(node, dict) or not node:
            continue
        key = draw(st.sampled_from(sorted(node)))
        action = draw(st.integers(0, 2))
        if action == 0:
            node[key] = draw(_values)
        elif action == 1:
            node[draw(st.sampled_from(NEAR_KEYS + SCHEMA_KEYS))] = node.pop(key)
        else:
            del node[key]
    return data


def test_fuzzed_scenarios_near_the_schema(folder: Path) -> None:
    @FUZZ
    @given(near_scenarios())
    def case(data: dict[str, Any]) -> None:
        _loads("scenario", yaml.safe_dump(data), folder)

    case()


# ---- FMUs and SSP packages into `run` ----------------------------------------------------


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist()}


@st.composite
def mutated_archive(draw: st.DrawFn, good: dict[str, bytes], keep: str | None) -> bytes:
    """A ZIP archive made from members good, mutated: members dropped, renamed, duplicated,
    truncated, their bytes flipped (all but keep: the library), added; then perhaps the
    archive's own bytes flipped or cut."""
    members = list(good.items())
    for _ in range(draw(st.integers(0, 3))):
        i = draw(st.integers(0, len(members) - 1)) if members else 0
        action = draw(st.integers(0, 6))
        if not members:
            action = 5
        name, data = members[i] if members else ("", b"")
        if action == 0:
            members.pop(i)
        elif action == 1:
            members[i] = (draw(st.sampled_from(["../x", "/abs", "a\\b", name + "/", "",
                                                "resources/x", name.upper()])), data)
        elif action == 2:
            members.append((name, data))
        elif action == 3 and name != keep:
            members[i] = (name, data[:draw(st.integers(0, max(0, len(data) - 1)))])
        elif action == 4 and name != keep and data:
            buf = bytearray(data)
            for _ in range(draw(st.integers(1, 8))):
                buf[draw(st.integers(0, len(buf) - 1))] = draw(st.integers(0, 255))
            members[i] = (name, bytes(buf))
        elif action == 5:
            members.append((draw(st.sampled_from(["resources/r.txt", "documentation/d.html",
                                                  "SystemStructure.ssd", "binaries/x"])),
                            draw(st.binary(max_size=64))))
    with tempfile.TemporaryFile() as handle:
        with zipfile.ZipFile(handle, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, data in members:
                if name:
                    with contextlib.suppress(ValueError, OSError):
                        zf.writestr(name, data)
        handle.seek(0)
        raw = bytearray(handle.read())
    for _ in range(draw(st.integers(0, 3))):
        if draw(st.booleans()) and raw:
            raw[draw(st.integers(0, len(raw) - 1))] = draw(st.integers(0, 255))
        elif raw:
            del raw[draw(st.integers(0, len(raw) - 1)):][:draw(st.integers(0, 64))]
    return bytes(raw)


def _run_case(folder: Path, target: str, capsys: pytest.CaptureFixture[str]) -> int:
    started = time.perf_counter()
    status = main(["run", target, "--out", str(folder / "out"), "--no-plot", "--loop",
                   "python"])
    _, err = capsys.readouterr()
    assert status in (0, 1, 2), (status, err)
    assert "Traceback" not in err
    if status == 2:
        assert err.startswith("error: ") and len(err.strip().splitlines()) <= 2, err
    assert time.perf_counter() - started < PER_CASE
    return status


def test_fuzzed_fmus_into_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                              test_fmus: dict[str, Path]) -> None:
    good = _members(test_fmus["Warner"])
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({
        "fmus": {"w": {"path": "m.fmu"}}, "stimuli": {"w.u": 0.5},
        "experiment": {"stop": 0.05, "step": 0.01}}))

    statuses: list[int] = []

    @settings(FUZZ, max_examples=FMU_CASES)
    @given(mutated_archive(good, LIBRARY))
    def case(raw: bytes) -> None:
        (tmp_path / "m.fmu").write_bytes(raw)
        statuses.append(_run_case(tmp_path, str(tmp_path / "s.yaml"), capsys))

    case()
    assert {0, 2} <= set(statuses), statuses   # runs and refusals both reached
    assert len(statuses) == FMU_CASES


@pytest.fixture(scope="module")
def package(folder: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ssp") / "s.ssp"
    assert main(["export-ssp", str(folder / "s.yaml"), "-o", str(out)]) == 0
    return out


def test_fuzzed_ssp_packages_into_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      package: Path) -> None:
    good = _members(package)
    fmu = next(n for n in good if n.endswith(".fmu"))

    statuses: list[int] = []

    @settings(FUZZ, max_examples=SSP_CASES)
    @given(mutated_archive(good, fmu))
    def case(raw: bytes) -> None:
        (tmp_path / "p.ssp").write_bytes(raw)
        statuses.append(_run_case(tmp_path, str(tmp_path / "p.ssp"), capsys))

    case()
    assert {0, 2} <= set(statuses), statuses
    assert len(statuses) == SSP_CASES


def test_the_generators_reach_the_cases_they_are_for() -> None:
    """The YAML generator makes aliases, anchors and bombs; it is no vacuous fuzz."""
    seen: list[str] = []

    @settings(FUZZ, max_examples=60)
    @given(yaml_text())
    def collect(text: str) -> None:
        seen.append(text)

    collect()
    joined = "".join(seen)
    assert "*a" in joined and "&a" in joined and "bomb:" in joined and "!!" in joined
