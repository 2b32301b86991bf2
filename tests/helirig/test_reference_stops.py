"""The reference model's end stops (helirig.reference.stops.simulate_with_stops) against the
semantics of docs/model.md ("End stops"), conservation laws and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helirig.reference.model import (
    Params,
    azimuth_momentum,
    kinetic_energy,
    lumped,
    simulate,
    total_energy,
)
from helirig.reference.stops import Stops, simulate_with_stops

BOTH = pytest.mark.parametrize("p", [Params(), Params(corrected=True)],
                               ids=["printed", "corrected"])
T = np.linspace(0.0, 10.0, 1001)


def _off(t: float) -> tuple[float, float]:
    return 0.0, 0.0


@BOTH
def test_stops_never_reached_change_nothing(p):
    """A small swing about the hanging equilibrium never reaches stops placed outside it."""
    x0 = [0.0, 0.2, -2.0, 0.5, 100.0, -80.0]
    run = simulate_with_stops(p, Stops(theta_min=-3.0, theta_max=0.0), x0, T,
                              lambda t: (1.0, -1.0))
    free = simulate(p, x0, T, lambda t: (1.0, -1.0))
    assert run.impacts[-1] == 0 and not np.any(run.on_stop)
    np.testing.assert_allclose(run.x, free, rtol=0, atol=1e-12)


@BOTH
@pytest.mark.parametrize("e", [0.0, 0.3, 0.8])
def test_impacts_keep_e_squared_of_the_kinetic_energy_and_energy_is_kept_between(p, e):
    """Rotors off, dphi = 0: T + V is conserved in flight; each impact leaves the arm at the
    stop with its kinetic energy times e^2; after |dtheta| < 1e-3 it rests for good."""
    run = simulate_with_stops(p, Stops(restitution=e), [0.0, 0.0, 0.5, -1.0, 0.0, 0.0], T,
                              _off)
    assert len(run.impact_log) == run.impacts[-1] >= 1
    for (_, _, after), (_, next_before, _) in zip(run.impact_log, run.impact_log[1:],
                                                      strict=False):
        assert total_energy(p, next_before) == pytest.approx(total_energy(p, after), rel=1e-9)
    for _, before, after in run.impact_log:
        assert after[2] in (-0.98, 0.9) and before[2] == pytest.approx(after[2], abs=1e-12)
        if abs(e * before[3]) >= 1e-3:
            assert after[3] == -e * before[3]
            assert kinetic_energy(p, after) == pytest.approx(e * e * kinetic_energy(p, before),
                                                             rel=1e-12)
        else:
            assert after[3] == 0.0
    # it ends resting on the lower stop (gravity pulls into it there)
    assert run.on_stop[-1] == -1 and run.x[-1, 2] == -0.98 and run.x[-1, 3] == 0.0
    if e > 0:
        # the bounces die out geometrically: n impacts until e^n |v0| < 1e-3
        v0 = abs(run.impact_log[0][1][3])
        assert len(run.impact_log) == math.ceil(math.log(1e-3 / v0) / math.log(e))


@BOTH
def test_resting_holds_theta_and_the_azimuth_keeps_its_momentum(p):
    """Resting on the lower stop with the axle turning (no torque): theta and dtheta stay,
    p_phi = D11(theta_min) dphi is conserved and phi grows linearly."""
    run = simulate_with_stops(p, Stops(), [0.0, 0.4, -0.98, 0.0, 0.0, 0.0], T, _off)
    assert np.all(run.on_stop == -1) and run.impacts[-1] == 0
    assert np.all(run.x[:, 2] == -0.98) and np.all(run.x[:, 3] == 0.0)
    momentum = [azimuth_momentum(p, x) for x in run.x]
    np.testing.assert_allclose(momentum, momentum[0], rtol=1e-12)
    np.testing.assert_allclose(run.x[:, 0], 0.4 * T, rtol=1e-12, atol=1e-12)


@BOTH
def test_take_off_when_the_thrust_lifts_the_weight(p):
    """Resting on the lower stop, D1 = 0 (dphi stays 0), u2 = 0, u1 = 5 V from rest: (12)
    at theta_min gives the take-off speed w1^2 = m g (l_c cos - h sin) / (l1 C1), reached at
    t = -T1 ln(1 - w1 k1 / u1) by (16)."""
    q = p.replace(D1=0.0)
    m, _, l_c = lumped(q)
    theta = -0.98
    w1 = math.sqrt(m * q.g * (l_c * math.cos(theta) - q.h * math.sin(theta)) / (q.l1 * q.C1))
    t_off = -q.T1 * math.log(1.0 - w1 * q.k1 / 5.0)
    t = np.array([0.0, t_off - 1e-9, t_off + 1e-9, t_off + 0.1])
    run = simulate_with_stops(q, Stops(), [0.0, 0.0, theta, 0.0, 0.0, 0.0], t,
                              lambda tt: (5.0, 0.0))
    assert list(run.on_stop) == [-1, -1, 0, 0]
    assert run.x[2, 2] == theta and run.x[3, 2] > theta and run.x[3, 3] > 0


def test_inconsistent_stops_are_refused():
    with pytest.raises(ValueError, match="outside the stops"):
        simulate_with_stops(Params(), Stops(), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], T, _off)
    with pytest.raises(ValueError, match="theta_min must be below theta_max"):
        simulate_with_stops(Params(), Stops(theta_min=1.0, theta_max=0.0),
                            [0.0] * 6, T, _off)
