"""Plots by meaning (orchestrate.results.layout, orchestrate.results.panel_plot): the panels of the
closed loop's signals, stated panels, and step responses marked where a stimulus steps."""

from __future__ import annotations

import io
import math

import matplotlib.image
import numpy as np
import pytest

from orchestrate.results.layout import (
    default_panels,
    family,
    stated_panels,
    step_marks,
    steps_of,
)
from orchestrate.results.panel_plot import plot_panels
from orchestrate.run.signals import PanelSpec, Signal, Wiring, check_panels

# the closed loop of scenarios/closed_loop.yaml: variables, units and causalities as in
# modelDescription/*.toml, connections and stimuli as in the scenario
HELI = [("phi", "rad"), ("dphi", "rad/s"), ("theta", "rad"), ("dtheta", "rad/s"),
        ("omega1", "rad/s"), ("omega2", "rad/s"), ("F1", "N"), ("F2", "N")]
SIGNALS = ([Signal(f"heli.{v}", u) for v, u in HELI]
           + [Signal("heli.u1", "V", "input"), Signal("heli.u2", "V", "input"),
              Signal("sensor.phi", "rad", "input"), Signal("sensor.theta", "rad", "input"),
              Signal("sensor.phi_meas", "rad"), Signal("sensor.theta_meas", "rad"),
              Signal("ctrl.theta_ref", "rad", "input"), Signal("ctrl.phi_ref", "rad", "input"),
              Signal("ctrl.theta_meas", "rad", "input"), Signal("ctrl.phi_meas", "rad", "input"),
              Signal("ctrl.u1", "V"), Signal("ctrl.u2", "V")])
WIRING = Wiring([("heli.phi", "sensor.phi"), ("heli.theta", "sensor.theta"),
                 ("sensor.phi_meas", "ctrl.phi_meas"), ("sensor.theta_meas", "ctrl.theta_meas"),
                 ("ctrl.u1", "heli.u1"), ("ctrl.u2", "heli.u2")],
                ["ctrl.theta_ref", "ctrl.phi_ref"])


def _members(panel):
    return [t.terms[0] for t in panel.traces]


def test_family_is_the_name_up_to_the_first_underscore_without_trailing_digits():
    assert [family(v) for v in ("u1", "theta_meas", "theta_ref", "omega2", "E_kin", "E", "x")] \
        == ["u", "theta", "theta", "omega", "E", "E", "x"]


def test_a_connected_pair_is_drawn_once_from_its_source():
    panels = default_panels(SIGNALS, WIRING)
    drawn = [name for p in panels for name in _members(p)]
    destinations = {dst for _, dst in WIRING.connections}
    assert len(drawn) == len(set(drawn))
    assert not destinations & set(drawn)
    assert set(drawn) == {s.name for s in SIGNALS} - destinations
    labels = {t.terms[0]: t.label for p in panels for t in p.traces}
    assert labels["ctrl.u1"] == "ctrl.u1 \u2192 heli.u1"


def test_the_default_panels_group_each_axis_along_the_loop():
    panels = {tuple(_members(p)): p for p in default_panels(SIGNALS, WIRING)}
    assert ("heli.theta", "sensor.theta_meas", "ctrl.theta_ref") in panels
    assert ("heli.phi", "sensor.phi_meas", "ctrl.phi_ref") in panels
    assert ("heli.omega1", "heli.omega2") in panels      # the rotor speeds, not the rates
    assert ("ctrl.u1", "ctrl.u2") in panels              # the voltages
    assert ("heli.dphi", "heli.dtheta") in panels        # lone signals: by instance and unit
    assert panels[("ctrl.u1", "ctrl.u2")].unit == "V"
    assert all(t.held for t in panels[("heli.theta", "sensor.theta_meas",
                                       "ctrl.theta_ref")].traces[2:])


def test_stated_panels_resolve_destinations_and_differences():
    specs = [PanelSpec("voltages", ("heli.u1", "ctrl.u2"), (-12.0, 12.0), (0.0, 10.0)),
             PanelSpec("tracking", ("ctrl.theta_ref - heli.theta",))]
    recorded = [s for s in SIGNALS if s.name not in ("heli.u1", "heli.u2")]
    voltages, tracking = stated_panels(specs, recorded, WIRING)
    assert _members(voltages) == ["ctrl.u1", "ctrl.u2"]
    assert voltages.ylim == (-12.0, 12.0) and voltages.limits == (0.0, 10.0)
    assert tracking.traces[0].terms == ("ctrl.theta_ref", "heli.theta")
    assert tracking.unit == "rad"
    bad = [PanelSpec("x", ("heli.theta", "heli.thetta - ctrl.u1", "nope.x"))]
    assert check_panels(bad, SIGNALS, WIRING) == [(0, 1, "heli.thetta"), (0, 2, "nope.x")]
    with pytest.raises(KeyError):
        stated_panels(bad, SIGNALS, WIRING)


def test_steps_of_finds_the_changes_of_a_piecewise_constant_signal_only():
    t = np.linspace(0.0, 10.0, 1001)
    square = np.where((t >= 2.0) & (t < 6.0), -0.5, 0.0)
    assert steps_of(t, square) == [(2.0, 0.0, -0.5), (6.0, -0.5, 0.0)]
    assert steps_of(t, np.sin(t)) == []
    assert steps_of(t, np.random.default_rng(1).normal(size=t.size)) == []


def _first_order_run(tau: float):
    """heli.theta follows a step of ctrl.theta_ref at 2 s as a first-order lag."""
    t = np.arange(0.0, 20.0 + 1e-9, 0.001)
    ref = np.where(t >= 2.0, 1.0, 0.0)
    y = np.where(t >= 2.0, 1.0 - np.exp(-(t - 2.0) / tau), 0.0)
    data = np.zeros(t.size, dtype=[(n, np.float64) for n in
                                   ("time", "ctrl.theta_ref", "sensor.theta_meas", "heli.theta")])
    data["time"], data["ctrl.theta_ref"], data["heli.theta"] = t, ref, y
    data["sensor.theta_meas"] = y
    return data


def test_a_step_is_marked_with_the_response_of_the_true_signal():
    tau = 0.5
    data = _first_order_run(tau)
    signals = [Signal("ctrl.theta_ref", "rad", "input"), Signal("sensor.theta_meas", "rad"),
               Signal("heli.theta", "rad"), Signal("sensor.theta", "rad", "input")]
    wiring = Wiring([("heli.theta", "sensor.theta"), ("sensor.theta_meas", "ctrl.theta_meas")],
                    ["ctrl.theta_ref"])
    # the measurement is listed first: the mark still takes the true angle
    panels = stated_panels([PanelSpec("theta", ("ctrl.theta_ref", "sensor.theta_meas",
                                                "heli.theta"))], signals, wiring)
    (mark,) = step_marks(panels, signals, wiring, data)
    assert (mark.stimulus, mark.response, mark.panel) == ("ctrl.theta_ref", "heli.theta", 0)
    # a first-order lag: 10-90 % rise tau*ln 9, 2 % settling tau*ln 50, no overshoot
    assert mark.result.rise_time == pytest.approx(tau * math.log(9.0), abs=2e-3)
    assert mark.result.settling_time == pytest.approx(tau * math.log(50.0), abs=2e-3)
    assert mark.result.overshoot == 0.0


def test_the_plot_has_one_axis_per_panel_and_is_reproducible():
    data = _first_order_run(0.5)
    signals = [Signal("ctrl.theta_ref", "rad", "input"), Signal("sensor.theta_meas", "rad"),
               Signal("heli.theta", "rad")]
    wiring = Wiring([], ["ctrl.theta_ref"])
    specs = [PanelSpec("theta", ("ctrl.theta_ref", "heli.theta")),
             PanelSpec("error", ("ctrl.theta_ref - heli.theta",), (-1.0, 1.0), (0.0,))]
    panels = stated_panels(specs, signals, wiring)
    marks = step_marks(panels, signals, wiring, data)
    images = []
    for _ in range(2):
        out = io.BytesIO()
        plot_panels(data, panels, out, "first order", marks)
        images.append(out.getvalue())
    assert images[0] == images[1]
    pixels = matplotlib.image.imread(io.BytesIO(images[0]), format="png")
    assert pixels.shape[:2] == (round(100 * (1.0 + 2.3 * len(panels))), 1100)
