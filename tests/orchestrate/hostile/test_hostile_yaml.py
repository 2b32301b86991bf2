"""Hostile YAML (issue 22): an alias bomb of a few hundred bytes, 50,000 nested flow
sequences, aliases that contain themselves, an oversized file; in scenario and sweep files
alike (and the estimation files, which use the same loader): exit 2 with the place, no
traceback, within a second."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from orchestrate.errors import UserError
from orchestrate.scenario import source
from orchestrate.scenario.source import MAX_BYTES, MAX_DEPTH, MAX_NODES, parse_yaml
from tests.orchestrate.hostile.corpus import alias_bomb, deep_flow, first_line, run_cli


@pytest.mark.parametrize("command", ["run", "sweep", "validate"])
def test_alias_bomb(tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb())
    assert path.stat().st_size < 1000           # 10 ** 9 values when expanded
    run_cli(capsys, command, str(tmp_path / "missing.yaml"))   # the command's imports
    started = time.perf_counter()
    status, _, err = run_cli(capsys, command, str(path))
    assert time.perf_counter() - started < 1.0
    assert status == 2 and "Traceback" not in err
    # where the expansion passes the bound, counted independently: the nodes written before
    # (keys; a0's list and values; each finished line's list) and the aliases' sizes
    sizes = [11]
    for _ in range(1, 9):
        sizes.append(1 + 10 * sizes[-1])
    total, place = 12, None
    for i in range(1, 9):
        total += 1                                   # the key a<i>
        for j in range(10):
            total += sizes[i - 1]
            if total > MAX_NODES and place is None:
                place = (i + 1, len(f"a{i}: &a{i} [") + 1 + j * len(f"*a{i - 1}, "))
        total += 1                                   # the list of line a<i>
    assert place is not None
    line, col = place
    assert first_line(err) == (f"error: {path}:{line}:{col}: the YAML expands to more than "
                               f"{MAX_NODES:,} values (aliases expanded)")


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_deep_nesting(tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text(deep_flow(50_000))
    run_cli(capsys, command, str(tmp_path / "missing.yaml"))   # the command's imports
    started = time.perf_counter()
    status, _, err = run_cli(capsys, command, str(path))
    assert time.perf_counter() - started < 1.0
    assert status == 2 and "Traceback" not in err
    assert first_line(err) == (f"error: {path}:1:{MAX_DEPTH + 1}: the YAML nests deeper "
                               f"than {MAX_DEPTH} levels")


def test_nesting_through_aliases_is_counted(tmp_path: Path) -> None:
    deep = "[" * 30 + "1" + "]" * 30
    text = f"a: &a {deep}\nb: [[[[[[[[[[[[[[[[[[[[[[[[*a]]]]]]]]]]]]]]]]]]]]]]]]\n"
    with pytest.raises(UserError, match=r"nests deeper than 50 levels here \(aliases "
                       r"expanded\)") as caught:
        parse_yaml(text, tmp_path / "s.yaml")
    assert (caught.value.line, caught.value.col) == (2, 28)


def test_an_alias_inside_its_own_anchor(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="a YAML alias refers to the mapping or list it is in"):
        parse_yaml("a: &a [1, *a]\n", tmp_path / "s.yaml")


def test_aliases_within_the_bound_are_expanded(tmp_path: Path) -> None:
    text = "base: &p {kp: 1.0, ki: [0.5, 0.25]}\nruns: [*p, *p, *p]\n"
    data, src = parse_yaml(text, tmp_path / "s.yaml")
    assert data == {"base": {"kp": 1.0, "ki": [0.5, 0.25]},
                    "runs": [{"kp": 1.0, "ki": [0.5, 0.25]}] * 3}
    assert src.values[("runs", 2, "ki", 1)] == (1, 30)   # where the anchored value is written


def test_file_size(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * MAX_BYTES + "\n")
    status, _, err = run_cli(capsys, "run", str(path))
    assert status == 2
    assert first_line(err) == (f"error: {path}: the scenario file is {MAX_BYTES + 3:,} bytes; "
                               f"input files are limited to {MAX_BYTES:,} bytes")


def test_the_limits_are_those_the_docs_state() -> None:
    docs = (Path(__file__).resolve().parents[3] / "docs" / "scenario.md").read_text()
    limits = docs[docs.index("### Limits"):]
    assert f"{MAX_BYTES // 1024} KiB" in limits and f"{MAX_DEPTH} levels" in limits
    assert f"{MAX_NODES:,} values" in limits
    assert source.LIMITS_DOC == "see 'Limits' in docs/scenario.md"


def test_brackets_in_strings_and_comments_are_no_nesting(tmp_path: Path) -> None:
    text = (f'a: "{"[" * 300}"\nc: \'{"{" * 300} it\'\'s\'\n# {"[" * 300}\n'
            "d: don't [1]\nb: [[1]]\n")
    data, _ = parse_yaml(text, tmp_path / "s.yaml")
    assert data == {"a": "[" * 300, "c": "{" * 300 + " it's", "d": "don't [1]", "b": [[1]]}
    with pytest.raises(UserError, match="nests deeper than 50 levels") as caught:
        parse_yaml("x: 1\ny: " + "{a: " * 300 + "1" + "}" * 300, tmp_path / "s.yaml")
    assert (caught.value.line, caught.value.col) == (2, 4 + 50 * 4)
