"""helirig.identify's campaign: its record (JSON lines, resumed by rig and truth), the noise
test that decides whether a fit needs further starts, and the short version with the fit (CI):
one of the campaign's rigs taken from its logged experiment to a redesigned LQG.
Expectations: the rig's truth (known here), chi-square statistics of Gaussian noise, the
controllers' targets."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from helirig.identify.record import RigResult, append_record, read_record, summary
from helirig.identify.rig import campaign_rigs


def _result(i: int, ok: bool) -> RigResult:
    rig = campaign_rigs(count=3)[i]
    figs = {"phi disturbance [mrad]": 3.0 if ok else 12.0, "theta min [rad]": -0.98}
    return RigResult(rig, rig.plant.corrected, dict(rig.truth()),
                     {False: 1000.0, True: math.inf}, figs, {"phi disturbance [mrad]": 17.0},
                     noise_cost=1004.0, multistart=i == 1, seconds=12.5)


def test_the_record_reads_back_what_was_appended_and_only_for_the_same_draws(
        tmp_path: Path) -> None:
    record = tmp_path / "rigs.jsonl"
    written = [_result(0, True), _result(4, False)]
    for r in written:
        append_record(record, r)
    back = read_record(record, campaign_rigs(count=3))
    assert [r.rig.name for r in back] == ["printed-0", "corrected-1"]
    for a, b in zip(written, back, strict=True):
        assert (a.rig, a.reading, a.estimates, a.costs, a.multistart, a.seconds) == \
               (b.rig, b.reading, b.estimates, b.costs, b.multistart, b.seconds)
        assert a.identified == b.identified and a.printed == b.printed
    # other draws (another count gives the same first rigs: the same draws; another seed not)
    assert read_record(record, campaign_rigs(count=3, seed=13)) == []
    table = summary(back)
    assert any(line.startswith("| printed | 1 |") for line in table)


def test_the_noise_level_accepts_pure_noise_and_refuses_a_model_error() -> None:
    """Half the sum of squares of N standard normal residuals is at the noise's level in
    every one of 2000 draws (6 standard deviations); 15 % more spread (a misfit of 0.57 sigma
    RMS) is not, for the campaign's N = 2008."""
    from helirig.identify.campaign import at_noise_level

    rng = np.random.default_rng(3)
    n = 2008
    costs = 0.5 * np.sum(rng.standard_normal((2000, n)) ** 2, axis=1)
    assert all(at_noise_level(float(c), n) for c in costs)
    misfit = 0.5 * np.sum((1.15 * rng.standard_normal((200, n))) ** 2, axis=1)
    assert not any(at_noise_level(float(c), n) for c in misfit)


def test_a_campaign_rig_is_identified_and_its_redesigned_lqg_meets_every_target(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    """The campaign's short version with the fit (CI): printed-0 (l_w 0.0803 m, C1 +10 %,
    T1 -16 %, T2 -14 %: the rig whose fit from Table 1 once stalled), its printed-model LQG's
    run logged, three windows of it fitted in both readings: the printed reading kept at the
    noise's level, every estimate within 1 % of the truth but T2 (within 5 %: the least
    determined), and the LQG redesigned on it meets every target on the rig."""
    from helirig.identify.campaign import SHORT_WINDOWS, at_noise_level, one_rig

    rig = campaign_rigs(count=1)[0]
    result = one_rig(rig, fmus["Helicopter"].parent, SHORT_WINDOWS)
    assert result.error == "" and result.reading is False, result
    assert at_noise_level(result.costs[False], round(2 * result.noise_cost))
    assert result.costs[True] > result.costs[False]
    for name, value in rig.truth().items():
        bound = 0.05 if name == "T2" else 0.01
        assert abs(result.estimates[name] / value - 1.0) < bound, (name, result.estimates)
    assert result.identified_ok, result.identified
