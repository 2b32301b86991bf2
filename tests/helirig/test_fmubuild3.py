"""FMI 3.0-only interface tables ([model] fmi_version = 3, the framework's FMI 3.0 test
FMUs): what they may declare, the mistakes they are refused for, and build_fmu.py
--test-fmus."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from helirig.fmubuild.interface import InterfaceError, load_interface
from helirig.fmubuild.pipeline import TEST_FMUS3_DIR, fmi3_test_fmu_names

ROOT = Path(__file__).resolve().parents[2]

HEAD = """[model]
name = "T"
fmi_version = 3
description = "x"

[capabilities]
model_exchange = false

[default_experiment]
stop = 1.0
step = 0.1

[[variables]]
name = "n"
type = "UInt64"
causality = "structuralParameter"
variability = "fixed"
start = 2
min = 1
max = 4
description = "size"

[[variables]]
name = "c"
type = "Clock"
causality = "input"
variability = "discrete"
interval_variability = "constant"
interval = 0.5
description = "clock"
"""


def _table(tmp_path: Path, variable: str, head: str = HEAD) -> Path:
    path = tmp_path / "T.toml"
    path.write_text(head + "\n[[variables]]\n" + variable, encoding="utf-8")
    return path


def test_the_test_tables_load() -> None:
    for name in fmi3_test_fmu_names():
        iface = load_interface(TEST_FMUS3_DIR / f"{name}.toml")
        assert iface.fmi_version == 3 and not iface.model_exchange and iface.co_simulation


def test_an_array_sized_by_a_structural_parameter_stores_its_max(tmp_path: Path) -> None:
    iface = load_interface(_table(tmp_path, 'name = "a"\ntype = "Int16"\ncausality = "input"\n'
                                            'variability = "discrete"\ndimensions = ["n", 3]\n'
                                            'start = 7\ndescription = "array"\n'))
    a = iface.variable("a")
    assert a.dimensions == ("n", 3) and a.capacity == 12 and a.start == (7,)
    assert iface.variable("n").causality == "structuralParameter"


@pytest.mark.parametrize(("variable", "message"), [
    ('name = "a"\ntype = "Real"\ncausality = "input"\nvariability = "continuous"\nstart = 0.0\n',
     "`type` must be one of"),
    ('name = "a"\ntype = "Int8"\ncausality = "input"\nvariability = "discrete"\nstart = 200\n',
     "does not fit type Int8"),
    ('name = "a"\ntype = "UInt8"\ncausality = "input"\nvariability = "discrete"\nstart = 1\n'
     'max = 300\n', "`max` must be an integer in [0, 255]"),
    ('name = "a"\ntype = "Float64"\ncausality = "input"\nvariability = "continuous"\n'
     'dimensions = ["c"]\nstart = 1.0\n', "must name an earlier structuralParameter"),
    ('name = "a"\ntype = "Float64"\ncausality = "input"\nvariability = "continuous"\n'
     'dimensions = [2]\nstart = [1.0, 2.0, 3.0]\n', "`start` needs 1 or 2 values"),
    ('name = "a"\ntype = "Float64"\ncausality = "input"\nvariability = "discrete"\n'
     'clocks = ["n"]\nstart = 1.0\n', "must name an earlier Clock"),
    ('name = "a"\ntype = "Clock"\ncausality = "output"\nvariability = "discrete"\n'
     'interval_variability = "constant"\n', "interval_variability = 'triggered'"),
    ('name = "a"\ntype = "Clock"\ncausality = "input"\nvariability = "discrete"\n'
     'interval_variability = "constant"\n', "needs its `interval` > 0"),
    ('name = "a"\ntype = "Int32"\ncausality = "structuralParameter"\nvariability = "fixed"\n'
     'start = 1\nmin = 1\nmax = 2\n', "a structuralParameter is a scalar UInt64"),
    ('name = "a"\ntype = "String"\ncausality = "parameter"\nvariability = "fixed"\n'
     f'start = "{"x" * 300}"\n', "a String start is text"),
    ('name = "a"\ntype = "Binary"\ncausality = "parameter"\nvariability = "fixed"\n'
     'start = "0g"\n', "a Binary start is hex digits"),
    ('name = "a"\ntype = "Enumeration"\ncausality = "input"\nvariability = "discrete"\n'
     'start = 0\n', "an Enumeration needs `items`"),
])
def test_mistakes_are_refused_with_the_place(tmp_path: Path, variable: str,
                                             message: str) -> None:
    with pytest.raises(InterfaceError) as info:
        load_interface(_table(tmp_path, variable + 'description = "d"\n'))
    assert message in str(info.value) and "T.toml: variable 3 (a)" in str(info.value)


def test_model_exchange_false_needs_fmi_version_3(tmp_path: Path) -> None:
    head = HEAD.replace("fmi_version = 3\n", "").split("[[variables]]")[0]
    with pytest.raises(InterfaceError, match="needs fmi_version = 3"):
        load_interface(_table(tmp_path, 'name = "a"\ntype = "Real"\ncausality = "input"\n'
                                        'variability = "continuous"\nstart = 0.0\n'
                                        'description = "d"\n', head))


def test_build_fmu_test_fmus_option(tmp_path: Path) -> None:
    run = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--test-fmus",
                          str(tmp_path), "Sampler3"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "fmi3" / "Sampler3.fmu").is_file()
    assert sorted(p.name for p in (tmp_path / "fmi3").iterdir()) == ["Sampler3.fmu"]
    bad = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--test-fmus",
                          str(tmp_path), "Helicopter"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "unknown test FMU(s) Helicopter" in bad.stderr
