"""orchestrate trim and linearize on the FMI 3.0 Helicopter.fmu (build/fmi3/): the same
operating point and the same A, B, C, D as the FMI 2.0 FMU built from the same model code,
through Model Exchange and through Co-Simulation with directional derivatives; the modes
against the model page's closed forms (test_control.py's)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from support import example_scenario

from orchestrate.control.evaluator import ANALYTIC, CO_SIMULATION, MODEL_EXCHANGE
from orchestrate.control.target import target
from orchestrate.scenario.schema import scenario_from_dict
from tests.orchestrate.control.test_control import P, hover_pole, hover_speeds

ROOT = Path(__file__).resolve().parents[3]
HOVER = ["--fix", "theta=0", "--fix", "phi=0", "--fix", "dphi=0", "--fix", "dtheta=0",
         "--free", "u1", "--free", "u2", "--free", "omega1", "--free", "omega2"]
TOL = 1e-12


def _variant3(fmu: Path, out: Path, *, me: bool = True, cs: bool = True,
              directional: bool = True) -> Path:
    """A copy of the FMI 3.0 FMU whose modelDescription.xml declares fewer capabilities (same
    binary): without <ModelExchange>, without <CoSimulation>, or without
    providesDirectionalDerivatives."""
    with zipfile.ZipFile(fmu) as src:
        entries = {i.filename: src.read(i.filename) for i in src.infolist()}
    xml = entries["modelDescription.xml"].decode("utf-8")
    for keep, tag in ((me, "ModelExchange"), (cs, "CoSimulation")):
        if not keep:
            xml, n = re.subn(rf"\s*<{tag} [^>]*?(/>|>.*?</{tag}>)", "", xml, flags=re.DOTALL)
            assert n == 1, tag
    if not directional:
        assert 'providesDirectionalDerivatives="true"' in xml
        xml = xml.replace('providesDirectionalDerivatives="true"',
                          'providesDirectionalDerivatives="false"')
    entries["modelDescription.xml"] = xml.encode("utf-8")
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, content in entries.items():
            dst.writestr(name, content)
    return out


def _scenario(tmp: Path, fmu: Path, corrected: bool, name: str) -> Path:
    """scenarios/open_loop.yaml with heli at fmu (an absolute path), written to tmp."""
    data: dict[str, Any] = example_scenario("open_loop", {"Helicopter": fmu})
    data["fmus"]["heli"].setdefault("parameters", {})["corrected"] = corrected
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def _cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "orchestrate", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)


def _trim(tmp: Path, fmu: Path, corrected: bool, name: str) -> tuple[dict[str, Any], str]:
    path = _scenario(tmp, fmu, corrected, name)
    out = tmp / f"{name}_hover.json"
    proc = _cli("trim", path, "--instance", "heli", *HOVER, "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(out.read_text(encoding="utf-8")), proc.stdout


def _close(a: dict[str, float], b: dict[str, float]) -> float:
    assert list(a) == list(b)
    return max((abs(a[k] - b[k]) / max(1.0, abs(b[k])) for k in a), default=0.0)


@pytest.mark.parametrize("corrected", [False, True])
def test_trim_hover_fmi3_is_the_fmi2_point(fmus, fmus3, tmp_path, corrected):
    """The issue-11 trim on the 3.0 FMU (Model Exchange) gives the 2.0 FMU's point, and
    that is the model page's hover (hover_speeds, u = k omega)."""
    two, out2 = _trim(tmp_path, fmus["Helicopter"], corrected, "fmi2")
    three, out3 = _trim(tmp_path, fmus3["Helicopter"], corrected, "fmi3")
    assert "Model Exchange; Jacobian from directional derivatives" in out3.splitlines()[0]
    assert out3.splitlines()[:-1] == out2.splitlines()[:-1]   # all but "wrote ..."
    for table in ("states", "inputs", "outputs"):
        assert _close(three[table], two[table]) <= TOL, table
    assert three["residual"] <= 1e-9 and abs(three["residual"] - two["residual"]) <= TOL
    assert three["iterations"] == two["iterations"]
    w1, w2 = hover_speeds(corrected)
    assert three["states"]["omega1"] == pytest.approx(w1, rel=1e-10)
    assert three["states"]["omega2"] == pytest.approx(w2, rel=1e-10)
    assert three["inputs"]["u1"] == pytest.approx(P["k1"] * w1, rel=1e-10)
    assert three["inputs"]["u2"] == pytest.approx(P["k2"] * w2, rel=1e-10)


def _fmu3(kind: str, fmus3: dict[str, Path], tmp: Path) -> Path:
    fmu = fmus3["Helicopter"]
    if kind == "cs":     # Co-Simulation with directional derivatives only
        return _variant3(fmu, tmp / "cs" / "Helicopter.fmu", me=False)
    if kind == "me-only":
        return _variant3(fmu, tmp / "me" / "Helicopter.fmu", cs=False)
    return fmu


@pytest.mark.parametrize("kind, interface", [("me", MODEL_EXCHANGE), ("cs", CO_SIMULATION),
                                             ("me-only", MODEL_EXCHANGE)])
def test_linearize_fmi3_is_the_fmi2_model(fmus, fmus3, tmp_path, kind, interface):
    """linearize at the 2.0 FMU's hover gives the 2.0 FMU's A, B, C, D through the 3.0 FMU's
    Model Exchange, its Co-Simulation with directional derivatives (a copy without
    <ModelExchange>) and a copy with Model Exchange only; the eigenvalues are the model
    page's (the elevation +-sqrt(m g h / (J_L + h^2 m)), the rotor lags -1/T1, -1/T2, the
    azimuth a double integrator)."""
    hover, _ = _trim(tmp_path, fmus["Helicopter"], False, "fmi2")
    at = tmp_path / "fmi2_hover.json"
    fmu3 = _fmu3(kind, fmus3, tmp_path)
    tgt = target(_scenario(tmp_path, fmu3, False, "fmi3"), "heli")
    assert (tgt.iface.kind, tgt.iface.method) == (interface, ANALYTIC)
    lins = {}
    for name, fmu in (("fmi2", fmus["Helicopter"]), ("fmi3", fmu3)):
        proc = _cli("linearize", _scenario(tmp_path, fmu, False, name), "--instance", "heli",
                    "--at", at, "--out", tmp_path / f"{name}_lin.json")
        assert proc.returncode == 0, proc.stdout + proc.stderr
        lins[name] = json.loads((tmp_path / f"{name}_lin.json").read_text(encoding="utf-8"))
    assert re.search(r"3\.34853\s+3\.34853\s+-1\s+theta .*unstable", proc.stdout)
    assert re.search(r"0 \(x2\)\s+0\s+-\s+phi .*double integrator", proc.stdout)
    two, three = lins["fmi2"], lins["fmi3"]
    assert three["method"] == "directional derivatives"
    for key in ("states", "inputs", "outputs"):
        assert three[key] == two[key], key
    for key in "ABCD":
        a3, a2 = np.array(three[key]), np.array(two[key])
        assert a3.shape == a2.shape and a3.size
        assert np.abs(a3 - a2).max() <= TOL * max(1.0, np.abs(a2).max()), key
    assert _close(three["operating_point"]["states"], hover["states"]) == 0.0
    poles = np.sort_complex(np.linalg.eigvals(np.array(three["A"])))
    expected = np.sort_complex(np.array([-hover_pole(), -1 / P["T2"], -1 / P["T1"], 0.0, 0.0,
                                         hover_pole()], dtype=complex))
    np.testing.assert_allclose(poles, expected, rtol=1e-9, atol=1e-7)  # 0, 0: a Jordan block
    assert round(hover_pole(), 5) == 3.34853


def test_fmi3_co_simulation_trim_is_the_model_exchange_point(fmus3, tmp_path):
    """The trim through the 3.0 FMU's Co-Simulation (re-initialised at every point) reaches
    the point its Model Exchange reaches."""
    me, _ = _trim(tmp_path, fmus3["Helicopter"], False, "me")
    cs, out = _trim(tmp_path, _fmu3("cs", fmus3, tmp_path), False, "cs")
    assert "Co-Simulation; Jacobian from directional derivatives" in out.splitlines()[0]
    for table in ("states", "inputs", "outputs"):
        assert _close(cs[table], me[table]) <= TOL, table


def test_fmi3_co_simulation_only_without_directional_derivatives_is_refused(fmus3, tmp_path):
    fmu = _variant3(fmus3["Helicopter"], tmp_path / "v" / "Helicopter.fmu", me=False,
                    directional=False)
    for command, extra in (("linearize", []), ("trim", HOVER)):
        proc = _cli(command, _scenario(tmp_path, fmu, False, "v"), "--instance", "heli",
                    *extra)
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert re.search(r"v\.yaml:\d+:\d+: instance heli: Helicopter\.fmu has no Model "
                         r"Exchange interface and its Co-Simulation interface provides no "
                         r"directional derivatives", proc.stderr), proc.stderr
        assert 'fix: export the FMU with Model Exchange, or with ' \
               'providesDirectionalDerivatives="true"' in proc.stderr
        assert "Traceback" not in proc.stderr
    data = scenario_from_dict(yaml.safe_load((tmp_path / "v.yaml").read_text("utf-8")))
    with pytest.raises(Exception, match="provides no directional derivatives"):
        target(data, "heli")


def test_estimate_refuses_an_fmi3_model_exchange_fmu_by_name(fmus3, tmp_path):
    """Accepted by trim and linearize, an FMI 3.0 FMU is still refused by estimate, whose
    sensitivities need compiled access to the instance (FMI 2.0 only), with exit 2 and the
    scenario's place; before this it was refused through trim's check."""
    scenario = _scenario(tmp_path, fmus3["Helicopter"], False, "fmi3")
    spec = yaml.safe_load((ROOT / "scenarios" / "estimation" / "swing.yaml")
                          .read_text(encoding="utf-8"))
    spec["scenario"] = str(scenario)
    for experiment in spec["experiments"]:
        experiment["data"] = str(ROOT / "scenarios" / "estimation" / experiment["data"])
    path = tmp_path / "swing3.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    proc = _cli("estimate", path, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert re.search(r"fmi3\.yaml:\d+:\d+: heli: Helicopter\.fmu is an FMI 3\.0 FMU; "
                     r"estimation by sensitivities integrates FMI 2\.0 Model Exchange FMUs "
                     r"only \(yet\)", proc.stderr), proc.stderr
    assert "Traceback" not in proc.stderr
