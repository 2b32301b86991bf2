"""Every user error of issue 4: one message naming the file, the place (line:col) and the
fix, exit status 2 and no traceback. A few through the command line as a subprocess, the
rest through the library (orchestrate.main, and load_scenario/build_system)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from orchestrate.__main__ import main
from orchestrate.errors import UserError
from orchestrate.run.system import build_system
from orchestrate.scenario.load import load_scenario
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def _write(tmp_path: Path, text: str, name: str = "s") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _error(path: Path) -> UserError:
    with pytest.raises(UserError) as info:
        build_system(load_scenario(path))
    return info.value


def _cli_error(path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """main() must return 2 and print exactly one 'error:' message."""
    assert main(["run", str(path), "--out", str(path.parent / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("error: ") == 1
    assert "Traceback" not in err
    return err


def heli(fmu: Path, extra: str = "") -> str:
    return f"fmus:\n  heli:\n    path: {fmu}\n{extra}"


EXP = "experiment:\n  stop: 1.0\n  step: 0.01\n"


# ---- through the command line (subprocess, from the repository root) --------------------------


def test_yaml_syntax_error_cli(tmp_path: Path) -> None:
    path = _write(tmp_path, "fmus:\n  heli: {path: x.fmu\nexperiment: {stop: 1, step: 0.1}\n")
    proc = helpers.cli("run", str(path), "--out", str(tmp_path / "o"), cwd=helpers.ROOT)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{path}:3:11: YAML syntax error" in proc.stderr
    assert "fix:" in proc.stderr


def test_missing_fmu_in_build_folder_says_build_first(tmp_path: Path) -> None:
    (tmp_path / "scen").mkdir()
    path = _write(tmp_path / "scen", heli("../build/Helicopter.fmu") + EXP)
    proc = helpers.cli("run", str(path), cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{path}:3:11:" in proc.stderr
    assert "not found; build the FMUs first: python build_fmu.py" in proc.stderr


def test_unknown_variable_cli_with_suggestion(tmp_path: Path, helicopter_fmu: Path) -> None:
    text = (heli(helicopter_fmu) + "  h2:\n    path: " + str(helicopter_fmu) + "\n"
            + "connections:\n  - heli.thta -> h2.u1\n" + EXP)
    path = _write(tmp_path, text)
    proc = helpers.cli("run", str(path), cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{path}:7:5:" in proc.stderr
    assert "no variable 'thta'" in proc.stderr and "did you mean 'theta'" in proc.stderr


def test_algebraic_loop_cli_names_the_cycle(tmp_path: Path, probe_fmu: Path) -> None:
    text = (f"fmus:\n  s1: {{path: {probe_fmu}}}\n  s2: {{path: {probe_fmu}}}\n"
            "connections:\n  - s1.y -> s2.u\n  - s2.y -> s1.u\n" + EXP)
    path = _write(tmp_path, text)
    proc = helpers.cli("run", str(path), cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{path}:5:5: algebraic loop: s1.y -> s2.u -> s2.y -> s1.u -> s1.y" in proc.stderr
    assert not (tmp_path / "results").exists()


# ---- through main() ---------------------------------------------------------------------------


def test_unknown_key_with_suggestion(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, "fmus:\n  heli:\n    paht: x.fmu\n" + EXP)
    err = _cli_error(path, capsys)
    assert f"{path}:3:5: unknown key 'paht' in fmus.heli" in err
    assert "did you mean 'path'?" in err


def test_unknown_top_level_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, heli("x.fmu") + EXP + "algorythm: jacobi\n")
    err = _cli_error(path, capsys)
    assert f"{path}:7:1: unknown key 'algorythm'" in err and "'algorithm'" in err


def test_missing_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, heli("x.fmu") + "experiment:\n  step: 0.01\n")
    err = _cli_error(path, capsys)
    assert f"{path}:5:3: missing key 'stop' in experiment" in err and "fix: add stop:" in err


@pytest.mark.parametrize(("text", "where", "words"), [
    ("experiment:\n  stop: '1'\n  step: 0.01\n", "5:9", "experiment.stop: Input should be a "
                                                         "valid number"),
    ("experiment: {stop: 1, step: 0.1}\nalgorithm: 3\n", "5:12", "algorithm"),
    ("experiment: [1, 2]\n", "4:13", "experiment: Input should be a valid dictionary"),
    ("experiment: {stop: 1, step: 0.1}\nconnections: heli.theta -> x.u\n", "5:14",
     "connections: Input should be a valid list"),
])
def test_wrong_types(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, where: str,
                     words: str) -> None:
    path = _write(tmp_path, heli("x.fmu") + text)
    err = _cli_error(path, capsys)
    assert f"{path}:{where}:" in err and words in err


def test_wrong_type_of_step_multiple(tmp_path: Path) -> None:
    path = _write(tmp_path, heli("x.fmu", "    step_multiple: 1.5\n") + EXP)
    with pytest.raises(UserError) as info:
        load_scenario(path)
    assert (info.value.line, info.value.col) == (4, 20)
    assert "valid integer" in info.value.message


@pytest.mark.parametrize("step", ["0.0", "-0.01"])
def test_non_positive_step(tmp_path: Path, capsys: pytest.CaptureFixture[str], step: str) -> None:
    path = _write(tmp_path, heli("x.fmu") + f"experiment:\n  stop: 1.0\n  step: {step}\n")
    err = _cli_error(path, capsys)
    assert f"{path}:6:9: experiment.step: Input should be greater than 0" in err


@pytest.mark.parametrize("stop", ["0.0", "-1.0"])
def test_stop_not_after_start(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                              helicopter_fmu: Path, stop: str) -> None:
    path = _write(tmp_path, heli(helicopter_fmu) + f"experiment:\n  stop: {stop}\n  step: 0.01\n")
    err = _cli_error(path, capsys)
    assert f"{path}:5:9: experiment.stop = {float(stop)!r} is not after start" in err


def test_missing_fmu_elsewhere(tmp_path: Path) -> None:
    err = _error(_write(tmp_path, heli("nowhere/Helicopter.fmu") + EXP))
    assert (err.line, err.col) == (3, 11)
    assert "not found" in err.message and "relative to the scenario's folder" in (err.fix or "")


def test_file_that_is_no_fmu(tmp_path: Path) -> None:
    (tmp_path / "fake.fmu").write_text("not a zip", encoding="utf-8")
    err = _error(_write(tmp_path, heli("fake.fmu") + EXP))
    assert (err.file, err.line, err.col) == (tmp_path / "s.yaml", 3, 11)
    assert "is not an FMU (not a ZIP archive)" in err.message


def test_zip_without_model_description(tmp_path: Path) -> None:
    with zipfile.ZipFile(tmp_path / "empty.fmu", "w") as zf:
        zf.writestr("readme.txt", "hello")
    err = _error(_write(tmp_path, heli("empty.fmu") + EXP))
    assert "no modelDescription.xml" in err.message


def test_unknown_instance_in_connection(tmp_path: Path, helicopter_fmu: Path) -> None:
    text = heli(helicopter_fmu) + "connections:\n  - heli.theta -> hel.u1\n" + EXP
    err = _error(_write(tmp_path, text))
    assert (err.line, err.col) == (5, 5)
    assert "unknown instance 'hel'" in err.message and "did you mean 'heli'?" in (err.fix or "")


def test_input_connected_twice(tmp_path: Path, helicopter_fmu: Path, probe_fmu: Path) -> None:
    text = (heli(helicopter_fmu) + f"  p1: {{path: {probe_fmu}}}\n  p2: {{path: {probe_fmu}}}\n"
            "connections:\n  - heli.theta -> p1.u\n  - heli.phi -> p2.u\n"
            "  - heli.phi -> p1.u\n" + EXP)
    err = _error(_write(tmp_path, text))
    assert (err.line, err.col) == (9, 5)
    assert "input p1.u is connected twice: line 7" in err.message and "line 9" in err.message


def test_connection_into_an_output(tmp_path: Path, helicopter_fmu: Path) -> None:
    text = (heli(helicopter_fmu) + f"  h2: {{path: {helicopter_fmu}}}\n"
            "connections:\n  - heli.theta -> h2.phi\n" + EXP)
    err = _error(_write(tmp_path, text))
    assert (err.line, err.col) == (6, 5)
    assert "goes into h2.phi, an output" in err.message
    assert "inputs of h2: u1, u2" in (err.fix or "")


def test_connection_from_an_input(tmp_path: Path, helicopter_fmu: Path) -> None:
    text = (heli(helicopter_fmu) + f"  h2: {{path: {helicopter_fmu}}}\n"
            "connections:\n  - heli.u2 -> h2.u1\n" + EXP)
    err = _error(_write(tmp_path, text))
    assert "starts at heli.u2, which is an input, not an output" in err.message


def test_unit_mismatch_names_both_units(tmp_path: Path, helicopter_fmu: Path) -> None:
    text = (heli(helicopter_fmu) + f"  h2: {{path: {helicopter_fmu}}}\n"
            "connections:\n  - heli.theta -> h2.u1\n" + EXP)
    err = _error(_write(tmp_path, text))
    assert (err.line, err.col) == (6, 5)
    assert "unit mismatch, heli.theta is in rad but h2.u1 is in V" in err.message


def test_unit_against_no_unit(tmp_path: Path, probe_fmu: Path) -> None:
    text = (f"fmus:\n  a: {{path: {probe_fmu}}}\n  b: {{path: {probe_fmu}}}\n"
            "connections:\n  - a.y -> b.w\n" + EXP)
    err = _error(_write(tmp_path, text))
    assert "a.y is in rad but b.w is in no unit" in err.message


def test_type_mismatch(tmp_path: Path, probe_fmu: Path) -> None:
    text = (f"fmus:\n  a: {{path: {probe_fmu}}}\n  b: {{path: {probe_fmu}}}\n"
            "connections:\n  - a.ko -> b.bi\n" + EXP)
    err = _error(_write(tmp_path, text))
    assert "a.ko is Integer but b.bi is Boolean" in err.message


def test_algebraic_loop_through_three_instances(tmp_path: Path, probe_fmu: Path) -> None:
    text = (f"fmus:\n  a: {{path: {probe_fmu}}}\n  b: {{path: {probe_fmu}}}\n"
            f"  c: {{path: {probe_fmu}}}\n"
            "connections:\n  - a.x -> b.u\n  - b.q -> c.w\n  - c.q -> a.w\n  - a.q -> b.w\n"
            + EXP)
    err = _error(_write(tmp_path, text))
    # a.x has no feedthrough, so the first connection is not on the loop; q declares no
    # dependencies attribute: it depends on every input
    assert err.message.startswith("algebraic loop: b.q -> c.w -> c.q -> a.w -> a.q -> b.w -> "
                                  "b.q")
    assert (err.line, err.col) == (7, 5)


def test_jacobi_also_reports_loops(tmp_path: Path, probe_fmu: Path) -> None:
    text = (f"fmus:\n  a: {{path: {probe_fmu}}}\nconnections:\n  - a.y -> a.u\n" + EXP
            + "algorithm: jacobi\n")
    assert "algebraic loop: a.y -> a.u -> a.y" in _error(_write(tmp_path, text)).message


# ---- further mistakes the schema or the system check catches -----------------------------------


def test_duplicate_key(tmp_path: Path) -> None:
    with pytest.raises(UserError) as info:
        load_scenario(_write(tmp_path, heli("x.fmu") + "  heli:\n    path: y.fmu\n" + EXP))
    assert (info.value.line, info.value.col) == (4, 3)
    assert "duplicate key 'heli' (first at line 2)" in info.value.message


def test_unknown_stimulus_type(tmp_path: Path) -> None:
    with pytest.raises(UserError) as info:
        load_scenario(_write(tmp_path, heli("x.fmu") + EXP
                             + "stimuli:\n  heli.u1: {type: stpe, time: 1, after: 2}\n"))
    assert (info.value.line, info.value.col) == (8, 19)
    assert "did you mean 'step'?" in (info.value.fix or "")


def test_unknown_key_in_stimulus(tmp_path: Path) -> None:
    with pytest.raises(UserError) as info:
        load_scenario(_write(tmp_path, heli("x.fmu") + EXP
                             + "stimuli:\n  heli.u1:\n    type: step\n    tme: 1\n"
                               "    after: 2\n"))
    assert (info.value.line, info.value.col) == (10, 5)
    assert "unknown key 'tme'" in info.value.message and "'time'" in (info.value.fix or "")


def test_empty_file(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="the scenario is empty"):
        load_scenario(_write(tmp_path, "# nothing\n"))


def test_bad_instance_name(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="instance name 'he-li' is not a plain name"):
        load_scenario(_write(tmp_path, "fmus:\n  he-li: {path: x.fmu}\n" + EXP))


def test_connection_syntax(tmp_path: Path) -> None:
    with pytest.raises(UserError) as info:
        load_scenario(_write(tmp_path, heli("x.fmu") + "connections:\n  - heli.theta to x.u\n"
                             + EXP))
    assert (info.value.line, info.value.col) == (5, 5)


def test_steps_must_fit_the_span(tmp_path: Path, helicopter_fmu: Path) -> None:
    err = _error(_write(tmp_path, heli(helicopter_fmu) + "experiment:\n  stop: 1.005\n"
                        "  step: 0.01\n"))
    assert "not a whole number of steps" in err.message and (err.line, err.col) == (5, 9)


def test_output_interval_must_be_a_multiple(tmp_path: Path, helicopter_fmu: Path) -> None:
    err = _error(_write(tmp_path, heli(helicopter_fmu) + EXP + "output:\n  interval: 0.015\n"))
    assert "not a multiple of the step" in err.message and (err.line, err.col) == (8, 13)


@pytest.mark.parametrize(("extra", "words"), [
    ("    parameters:\n      l1: true\n", "heli.l1 is a Real variable; True is not a number"),
    ("    parameters:\n      corrected: 1\n", "heli.corrected is a Boolean variable"),
    ("    parameters:\n      theta: 0.1\n", "heli.theta is not a parameter"),
    ("    parameters:\n      l11: 0.1\n", "has no variable 'l11'"),
    ("    start:\n      F1: 0.1\n", "heli.F1 has no start value to set"),
    ("    start:\n      l1: 0.1\n", "heli.l1 is a parameter"),
])
def test_parameters_and_start_values(tmp_path: Path, helicopter_fmu: Path, extra: str,
                                     words: str) -> None:
    err = _error(_write(tmp_path, heli(helicopter_fmu, extra) + EXP))
    assert words in err.message
    assert err.line == 5


@pytest.mark.parametrize(("stimuli", "words"), [
    ("  heli.theta: 1.0\n", "heli.theta is an output, not an input"),
    ("  heli.u3: 1.0\n", "has no variable 'u3'"),
    ("  hli.u1: 1.0\n", "unknown instance 'hli'"),
    ("  heli.u1: {type: table, file: nofile.csv}\n", "nofile.csv not found"),
])
def test_stimulus_targets(tmp_path: Path, helicopter_fmu: Path, stimuli: str, words: str) -> None:
    err = _error(_write(tmp_path, heli(helicopter_fmu) + EXP + "stimuli:\n" + stimuli))
    assert words in err.message
    assert err.line == 8


def test_stimulus_on_a_connected_input(tmp_path: Path, helicopter_fmu: Path,
                                       probe_fmu: Path) -> None:
    text = (heli(helicopter_fmu) + f"  p: {{path: {probe_fmu}}}\n"
            "connections:\n  - heli.theta -> p.u\n" + EXP + "stimuli:\n  p.u: 1.0\n")
    err = _error(_write(tmp_path, text))
    assert "p.u is already connected (line 6" in err.message


def test_table_column_must_exist(tmp_path: Path, helicopter_fmu: Path) -> None:
    (tmp_path / "u.csv").write_text('"time","volt"\n0,1\n1,2\n', encoding="utf-8")
    err = _error(_write(tmp_path, heli(helicopter_fmu) + EXP
                        + "stimuli:\n  heli.u1: {type: table, file: u.csv, column: vlt}\n"))
    assert "has no column 'vlt'" in err.message and "did you mean 'volt'?" in (err.fix or "")


@pytest.mark.parametrize(("order", "words"), [
    ("[heli, hel]", "order: unknown instance 'hel'"),
    ("[heli, heli]", "'heli' is listed twice"),
    ("[]", "order does not list heli"),
])
def test_order_must_list_every_instance(tmp_path: Path, helicopter_fmu: Path, order: str,
                                        words: str) -> None:
    err = _error(_write(tmp_path, heli(helicopter_fmu) + EXP + f"order: {order}\n"))
    assert words in err.message


def test_record_unknown_variable(tmp_path: Path, helicopter_fmu: Path) -> None:
    err = _error(_write(tmp_path, heli(helicopter_fmu) + EXP
                        + "output:\n  record: [heli.theta, heli.thetta]\n"))
    assert "has no variable 'thetta'" in err.message and "'theta'" in (err.fix or "")
    assert (err.line, err.col) == (8, 24)


def test_yaml_one_point_two_numbers(tmp_path: Path, helicopter_fmu: Path) -> None:
    """1e-8 is a number (PyYAML's YAML 1.1 would read a string); 'no' stays text."""
    scenario = load_scenario(_write(tmp_path, heli(helicopter_fmu)
                                    + "experiment: {stop: 1, step: 1e-2, tolerance: 1e-8}\n"
                                    + "description: no\n"))
    assert scenario.experiment.tolerance == 1e-8 and scenario.experiment.step == 0.01
    assert scenario.description == "no"


def test_results_folder_that_cannot_be_written(tmp_path: Path, helicopter_fmu: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("x")
    path = _write(tmp_path, heli(helicopter_fmu) + EXP)
    assert main(["run", str(path), "--out", str(tmp_path / "file" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "cannot write the results to" in err and "--out DIR" in err
