"""Real-time pacing (orchestrate.run.pacing): the schedule, the over-run policies and the
figures, on a simulated clock, and once against the real one."""

from __future__ import annotations

import time

import pytest

from orchestrate.run.pacing import Overrun, Pacer


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0
        self.now += seconds


def _run(pacer: Pacer, clock: FakeClock, steps: int, h: float, cost) -> None:
    pacer.start(0.0)
    for k in range(1, steps + 1):
        clock.now += cost(k)          # computing step k takes this long
        pacer.wait(k * h)


@pytest.mark.parametrize("factor", [0.5, 1.0, 4.0])
def test_a_loop_faster_than_the_clock_is_held_to_it(factor):
    clock = FakeClock()
    pacer = Pacer(factor, clock=clock, sleep=clock.sleep)
    _run(pacer, clock, 100, 0.01, lambda k: 0.0005 / factor)
    stats = pacer.stats()
    assert clock.now - 100.0 == pytest.approx(1.0 / factor)
    assert stats.achieved_factor == pytest.approx(factor)
    assert (stats.overruns, stats.jitter_max, stats.points) == (0, 0.0, 100)


def test_catch_up_keeps_the_schedule_after_an_overrun():
    clock = FakeClock()
    pacer = Pacer(1.0, "catch-up", clock=clock, sleep=clock.sleep)
    # step 10 takes 35 ms instead of 1 ms: points 10, 11, 12 are late (25, 16, 7 ms)
    _run(pacer, clock, 100, 0.01, lambda k: 0.035 if k == 10 else 0.001)
    stats = pacer.stats()
    assert stats.overruns == 3
    assert stats.jitter_max == pytest.approx(0.025)
    assert clock.now - 100.0 == pytest.approx(1.0)        # back on time: ends at t = 1 s
    assert stats.achieved_factor == pytest.approx(1.0)


def test_skip_drops_the_lost_time():
    clock = FakeClock()
    pacer = Pacer(1.0, "skip", clock=clock, sleep=clock.sleep)
    _run(pacer, clock, 100, 0.01, lambda k: 0.035 if k == 10 else 0.001)
    stats = pacer.stats()
    assert stats.overruns == 1
    assert clock.now - 100.0 == pytest.approx(1.025)      # the 25 ms are not made up
    assert stats.achieved_factor == pytest.approx(1.0 / 1.025)


def test_fail_stops_at_the_first_overrun():
    clock = FakeClock()
    pacer = Pacer(2.0, "fail", clock=clock, sleep=clock.sleep)
    with pytest.raises(Overrun, match=r"t = 0\.07 s") as caught:
        _run(pacer, clock, 100, 0.01, lambda k: 0.02 if k == 7 else 0.001)
    assert caught.value.lateness == pytest.approx(0.015)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="> 0"):
        Pacer(0.0)
    with pytest.raises(ValueError, match="catch-up, skip, fail"):
        Pacer(1.0, "hurry")


def test_real_clock():
    pacer = Pacer(1.0)
    wall = time.perf_counter()
    pacer.start(0.0)
    for k in range(1, 31):
        pacer.wait(k * 0.01)
    elapsed = time.perf_counter() - wall
    stats = pacer.stats()
    assert 0.3 <= elapsed < 0.5
    assert stats.achieved_factor == pytest.approx(1.0, rel=0.2)
    assert stats.jitter_mean < 0.01
