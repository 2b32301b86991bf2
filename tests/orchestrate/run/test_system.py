"""The connection graph: Gauss-Seidel order (Kahn, ties in listing order, cycles cut at
non-feedthrough inputs), algebraic loops, feedthrough from ModelStructure, default record."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from orchestrate import build_system, scenario_from_dict
from orchestrate.errors import Location, UserError
from orchestrate.fmi.description import read_model
from orchestrate.run.graph import Connection, VarRef, gauss_seidel_order
from tests.data.orchestrate import helpers


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return helpers.build_probe(tmp_path_factory.mktemp("probe"))


def conn(text: str, i: int = 0) -> Connection:
    src, dst = (part.strip() for part in text.split("->"))
    a, b = src.split(".")
    c, d = dst.split(".")
    return Connection(VarRef(a, b), VarRef(c, d), "Real", i, Location(None, i + 1, 5))


CLOSED_LOOP = ["heli.phi -> sensor.phi", "heli.theta -> sensor.theta",
               "sensor.phi_meas -> ctrl.phi_meas", "sensor.theta_meas -> ctrl.theta_meas",
               "ctrl.u1 -> heli.u1", "ctrl.u2 -> heli.u2"]
SENSOR_FEEDTHROUGH = {VarRef("sensor", "phi"), VarRef("sensor", "theta")}


def test_closed_loop_order_is_heli_sensor_ctrl() -> None:
    connections = [conn(c, i) for i, c in enumerate(CLOSED_LOOP)]
    order = gauss_seidel_order(["heli", "sensor", "ctrl"], connections, SENSOR_FEEDTHROUGH)
    assert order == ["heli", "sensor", "ctrl"]


def test_cycle_never_cut_at_a_feedthrough_input() -> None:
    """Listed sensor first: cutting at the sensor would feed it stale values through its
    feedthrough inputs, so the first FMU without such an input (heli) goes first."""
    connections = [conn(c, i) for i, c in enumerate(CLOSED_LOOP)]
    assert gauss_seidel_order(["sensor", "heli", "ctrl"], connections,
                              SENSOR_FEEDTHROUGH) == ["heli", "sensor", "ctrl"]
    # with ctrl listed first, ctrl has no feedthrough inputs: it may go first
    assert gauss_seidel_order(["ctrl", "sensor", "heli"], connections,
                              SENSOR_FEEDTHROUGH) == ["ctrl", "heli", "sensor"]


def test_kahn_takes_ready_instances_in_listing_order() -> None:
    connections = [conn("a.y -> c.u"), conn("b.y -> c.w"), conn("c.y -> d.u")]
    assert gauss_seidel_order(["d", "c", "b", "a"], connections, set()) == ["b", "a", "c", "d"]
    assert gauss_seidel_order(["x", "d", "c", "a", "b"], connections, set()) == [
        "x", "a", "b", "c", "d"]


def test_self_connection_does_not_block_the_order() -> None:
    assert gauss_seidel_order(["a", "b"], [conn("a.x -> a.u"), conn("b.x -> a.w")],
                              set()) == ["b", "a"]


def test_feedthrough_from_model_structure(probe_fmu: Path, helicopter_fmu: Path) -> None:
    probe = read_model(probe_fmu)
    assert probe.depends["y"] == ("u",)
    assert probe.depends["x"] == ()
    assert probe.depends["q"] == ("u", "w", "ki", "bi")     # no dependencies attribute: all
    assert probe.feedthrough_inputs() == {"u", "w", "ki", "bi"}
    heli = read_model(helicopter_fmu)
    assert heli.feedthrough_inputs() == set()


def test_real_closed_loop_system(fmus: dict[str, Path]) -> None:
    helpers.needs(fmus, "Helicopter", "SensorNoise", "Controller")
    system = build_system(scenario_from_dict({
        "fmus": {"heli": {"path": str(fmus["Helicopter"])},
                 "sensor": {"path": str(fmus["SensorNoise"])},
                 "ctrl": {"path": str(fmus["Controller"])}},
        "connections": CLOSED_LOOP,
        "experiment": {"stop": 1.0, "step": 0.01}}))
    assert system.order == ["heli", "sensor", "ctrl"]


def test_sensor_feedthrough_loop_is_reported(fmus: dict[str, Path]) -> None:
    """Two sensors feeding each other: the cycle named as in the design."""
    helpers.needs(fmus, "SensorNoise")
    with pytest.raises(UserError) as info:
        build_system(scenario_from_dict({
            "fmus": {"s1": {"path": str(fmus["SensorNoise"])},
                     "s2": {"path": str(fmus["SensorNoise"])}},
            "connections": ["s1.phi_meas -> s2.phi", "s2.phi_meas -> s1.phi"],
            "experiment": {"stop": 1.0, "step": 0.01}}))
    assert info.value.message.startswith(
        "algebraic loop: s1.phi_meas -> s2.phi -> s2.phi_meas -> s1.phi -> s1.phi_meas")


def test_no_loop_through_a_non_feedthrough_output(probe_fmu: Path) -> None:
    """a.y -> b.u -> (b.x does not depend on b.u) -> a.u: a cycle of instances but no
    algebraic loop. Both inputs are feedthrough inputs, so no instance can go first without
    cutting such an edge: the first listed one does."""
    system = build_system(scenario_from_dict({
        "fmus": {"b": {"path": str(probe_fmu)}, "a": {"path": str(probe_fmu)}},
        "connections": ["a.y -> b.u", "b.x -> a.u"],
        "experiment": {"stop": 1.0, "step": 0.01}}))
    assert system.order == ["b", "a"]


def base(probe: Path, **extra: Any) -> dict[str, Any]:
    return {"fmus": {"a": {"path": str(probe)}, "b": {"path": str(probe)}},
            "connections": ["a.y -> b.u"], "stimuli": {"a.ki": 1},
            "experiment": {"stop": 1.0, "step": 0.01}, **extra}


def test_default_record_is_every_output_and_every_input_the_master_sets(probe_fmu: Path
                                                                        ) -> None:
    system = build_system(scenario_from_dict(base(probe_fmu)))
    names = [str(r) for r in system.record]
    tail = ["ko", "bo", "steps", "t_last", "h_last"]      # in the FMU's variable order
    assert names == ["a.y", "a.x", "a.z", "a.q", "a.ki", *(f"a.{o}" for o in tail),
                     "b.u", "b.y", "b.x", "b.z", "b.q", *(f"b.{o}" for o in tail)]


def test_record_patterns_and_locals(probe_fmu: Path) -> None:
    system = build_system(scenario_from_dict(base(
        probe_fmu, output={"record": ["b.*", "a.counter", "b.y"]})))
    names = [str(r) for r in system.record]
    assert names[0] == "b.u" and names[-1] == "a.counter" and names.count("b.y") == 1
    assert "b.label" not in names   # String variables are not recorded


def test_fmus_share_one_model_description(probe_fmu: Path) -> None:
    system = build_system(scenario_from_dict(base(probe_fmu)))
    assert system.instances["a"].model is system.instances["b"].model
