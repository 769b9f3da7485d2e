"""The envelope estimators on binomial data whose truth is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_harness.studies import envelope
from sim_harness.studies.envelope import failure_modes, firth_logistic, max_perch_speed, point_stats


def _rows(speeds_and_outcomes: list[tuple[float, list[str]]]) -> list[dict]:
    rows = []
    for i, (v, outcomes) in enumerate(speeds_and_outcomes):
        for t, o in enumerate(outcomes):
            rows.append(dict(point_index=i, trial_index=t, model="multilink", strategy="flip-and-flap",
                             wall_alpha_deg=0.0, kp=0.1, kd=1.5, leg_stiffness_scale=1.0, impact_acc_g=None,
                             v_nominal_mps=v, v0_mps=v, outcome=o))
    return rows


def _logistic_data(v90_mps: float, slope_per_mps: float, speeds: np.ndarray, n: int, seed: int):
    """Trials at each speed with P(perched) = sigmoid(logit(0.9) - slope (v - v90))."""
    rng = np.random.default_rng(seed)
    v = np.repeat(speeds, n)
    p = 1.0 / (1.0 + np.exp(-(math.log(9.0) - slope_per_mps * (v - v90_mps))))
    return v, rng.random(v.size) < p, np.repeat(np.arange(speeds.size), n)


def test_that_a_point_rate_carries_the_wilson_interval_of_its_counts() -> None:
    rows = _rows([(3.4, ["perched"] * 15 + ["detached"] * 4 + ["bounced"])])
    (p,) = point_stats(rows)
    assert (p.n, p.perched, p.rate) == (20, 15, 0.75)
    # Wilson 95 % for 15/20 (Agresti & Coull 1998 formula, evaluated by hand): 0.5313 .. 0.8881.
    assert p.ci_lo == pytest.approx(0.5313, abs=1e-3) and p.ci_hi == pytest.approx(0.8881, abs=1e-3)
    assert p.outcomes == {"perched": 15, "detached": 4, "bounced": 1}


def test_that_the_firth_fit_recovers_a_known_logistic_curve() -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(-2, 2, 20000)
    y = rng.random(x.size) < 1.0 / (1.0 + np.exp(-(0.5 - 1.5 * x)))
    a, b = firth_logistic(x, y)
    assert a[0] == pytest.approx(0.5, abs=0.05) and b[0] == pytest.approx(-1.5, abs=0.06)


def test_that_separated_data_give_a_finite_limit_between_the_last_success_and_the_first_failure() -> None:
    v = np.repeat([1.0, 1.5, 2.0, 2.5, 3.0], 10)
    y = v <= 2.0
    m = max_perch_speed(v, y, np.repeat(np.arange(5), 10), target=0.9, n_boot=100)
    assert m.censored == "" and 2.0 < m.estimate_mps < 2.5
    # 10/10 at 2 m/s shows only P >= 0.74 there, so the interval may reach below the bracket.
    assert 1.0 < m.ci_lo_mps <= 2.0 < m.estimate_mps < 2.5 <= m.ci_hi_mps


def test_that_the_estimate_lands_near_the_true_90_percent_speed() -> None:
    v, y, s = _logistic_data(2.8, 6.0, np.arange(1.0, 4.01, 0.25), 40, seed=3)
    m = max_perch_speed(v, y, s, target=0.9, n_boot=300)
    assert abs(m.estimate_mps - 2.8) < 0.15
    assert m.ci_lo_mps < 2.8 < m.ci_hi_mps


def test_that_the_bootstrap_interval_covers_the_truth_most_of_the_time() -> None:
    covered = 0
    reps = 40
    for seed in range(reps):
        v, y, s = _logistic_data(2.5, 5.0, np.arange(1.0, 4.01, 0.5), 20, seed=100 + seed)
        m = max_perch_speed(v, y, s, target=0.9, n_boot=200, seed=seed)
        covered += m.ci_lo_mps <= 2.5 <= m.ci_hi_mps
    assert covered >= 0.8 * reps  # nominal 95 %; percentile bootstraps run a little short on small N


def test_that_limits_beyond_the_tested_speeds_are_reported_as_censored() -> None:
    v = np.repeat([1.0, 2.0], 10)
    strata = np.repeat([0, 1], 10)
    all_ok = max_perch_speed(v, np.ones(20, bool), strata, n_boot=50)
    none_ok = max_perch_speed(v, np.zeros(20, bool), strata, n_boot=50)
    assert (all_ok.censored, all_ok.estimate_mps) == ("above", 2.0)
    assert (none_ok.censored, none_ok.estimate_mps) == ("below", 1.0)


def test_that_the_empirical_limit_stops_at_the_first_speed_below_target() -> None:
    m = max_perch_speed([1.0, 2.0, 3.0], [True, True, False], [0, 1, 2], target=0.9, n_boot=0,
                        point_rates=[(1.0, 1.0), (2.0, 0.95), (2.5, 0.5), (3.0, 0.95)])
    assert m.empirical_mps == 2.0


def test_that_failure_mode_fractions_add_up_to_one_at_every_speed() -> None:
    rows = _rows([(1.0, ["perched"] * 4), (2.0, ["perched", "detached", "detached", "bounced"]),
                  (3.0, ["bounced", "over_rotated"])])
    speeds, fractions = failure_modes(point_stats(rows))
    assert speeds == [1.0, 2.0, 3.0]
    assert fractions["detached"] == [0.0, 0.5, 0.0]
    assert np.allclose(np.sum(list(fractions.values()), axis=0), 1.0)


def test_that_each_case_gets_its_own_envelope() -> None:
    rows = _rows([(1.0, ["perched"] * 5), (2.0, ["perched"] * 5), (3.0, ["detached"] * 5)])
    flip = _rows([(1.0, ["perched"] * 5), (2.0, ["detached"] * 5), (3.0, ["detached"] * 5)])
    for r in flip:
        r.update(strategy="flip", point_index=r["point_index"] + 3)
    cases = {c.case[1]: c for c in envelope.case_envelopes(rows + flip, n_boot=50)}
    assert cases["flip-and-flap"].max_speed[0.9].estimate_mps > cases["flip"].max_speed[0.9].estimate_mps
    assert [p.v_nominal_mps for p in cases["flip"].points] == [1.0, 2.0, 3.0]


def _scattered_rows(speeds_and_outcomes: list[tuple[float, list[str]]], seed: int = 0) -> list[dict]:
    """As _rows, with each trial's actual impact speed scattered around the grid speed (as a sweep does)."""
    rng = np.random.default_rng(seed)
    rows = _rows(speeds_and_outcomes)
    for r in rows:
        r["v0_mps"] = r["v_nominal_mps"] + float(rng.normal(0.0, 0.1))
    return rows


def _limits(rows: list[dict]) -> dict[str, envelope.MaxSpeed]:
    (case,) = envelope.case_envelopes(rows, targets=(0.9, 0.5), n_boot=50)
    return {"v90": case.max_speed[0.9], "v50": case.max_speed[0.5]}


def test_that_all_perched_at_every_speed_is_censored_above_the_fastest_for_v90_and_v50() -> None:
    # 6/6 perched at 1.75 and 2 m/s once read "v90 < 1.75" beside "v50 >= 2.00".
    lims = _limits(_scattered_rows([(1.75, ["perched"] * 3), (2.0, ["perched"] * 3)]))
    for m in lims.values():
        assert (m.censored, m.estimate_mps) == ("above", 2.0)
        # A censored limit has no interval: "<1.00 (1.00-1.19)" read as a measurement.
        assert math.isnan(m.ci_lo_mps) and math.isnan(m.ci_hi_mps)


def test_that_none_perched_is_censored_below_the_slowest_tested_speed() -> None:
    # 3/3 over_rotated at 3 m/s once read "v90 2.88 (2.85-2.98)", uncensored.
    for data in ([(3.0, ["over_rotated"] * 3)], [(1.0, ["detached"] * 2)],
                 [(1.0, ["detached"] * 4), (2.0, ["bounced"] * 4)]):
        for m in _limits(_scattered_rows(data)).values():
            assert (m.censored, m.estimate_mps) == ("below", data[0][0])


def test_that_a_single_speed_with_mixed_outcomes_gives_no_fit_only_the_point_rate() -> None:
    rows = _scattered_rows([(2.0, ["perched", "perched", "detached", "perched"])])
    for m in _limits(rows).values():
        assert m.censored == "nofit" and math.isnan(m.estimate_mps) and m.method.startswith("no fit")
        assert m.as_dict()["estimate_mps"] is None
    (p,) = point_stats(rows)
    assert p.rate == 0.75


def test_that_a_single_speed_all_perched_is_censored_above_it() -> None:
    for m in _limits(_scattered_rows([(0.25, ["perched"] * 3)])).values():
        assert (m.censored, m.estimate_mps) == ("above", 0.25)


@pytest.mark.parametrize("seed", range(12))
def test_that_v90_is_never_above_v50(seed: int) -> None:
    rng = np.random.default_rng(seed)
    speeds = [1.0, 1.5, 2.0, 2.5]
    rates = rng.uniform(0, 1, len(speeds))  # any shape, rising or falling with speed
    data = [(v, ["perched" if rng.random() < r else "detached" for _ in range(6)]) for v, r in zip(speeds, rates)]
    lims = _limits(_scattered_rows(data, seed))
    v90, v50 = lims["v90"], lims["v50"]
    rates_seen = [outcomes.count("perched") / len(outcomes) for _, outcomes in data]
    # A censored limit still has a place among the speeds: under the slowest, at or past the
    # fastest (or no fall at all), or none (no tested speed reaches the target); each is checked.
    place = {"below": -math.inf, "above": math.inf, "nolimit": math.inf}
    where90 = v90.estimate_mps if v90.censored == "" else place.get(v90.censored)
    where50 = v50.estimate_mps if v50.censored == "" else place.get(v50.censored)
    if v90.censored == "never":
        # the best point is not the slowest; its rate is under the target, or the fit's fall crosses
        # the target before the slowest speed (a window's top: going slower leaves it)
        assert v90.peak_mps != speeds[0]
        assert max(rates_seen) < 0.9 or v90.peak_mps != speeds[-1]
    if v90.censored == "below":
        assert v90.peak_mps == speeds[0] and rates_seen[0] < 0.9
    if v50.censored == "never":
        assert max(rates_seen) < 0.5 and v90.censored in ("never", "below")
    if where90 is not None and where50 is not None:
        assert where90 <= where50


def _counts(speeds: list[float], perched: list[int], n: int) -> list[dict]:
    return _rows([(v, ["perched"] * k + ["detached"] * (n - k)) for v, k in zip(speeds, perched)])


def test_that_a_window_shaped_curve_gives_the_falling_crossing_not_the_slow_edge() -> None:
    # -30 deg flip-and-flap, 0/3 1/3 3/3 at 1.5 2/3 1/3 0/3 (1.0-3.5 m/s) once printed
    # "v90 <0.50, v50 0.72 (0.50-1.51)": the falling 50 % crossing is near 2.2.
    lims = _limits(_counts([1.0, 1.5, 2.0, 2.5, 3.0, 3.5], [0, 1, 3, 2, 1, 0], 3))
    v90, v50 = lims["v90"], lims["v50"]
    assert v50.censored == "" and 2.0 <= v50.estimate_mps <= 3.0 and v50.peak_mps == 1.5 + 0.5
    assert v90.censored == "" and 2.0 <= v90.estimate_mps <= v50.estimate_mps
    assert v50.low_mps is not None and 1.0 < v50.low_mps < 2.0  # the slow edge, reported apart


def test_that_a_rising_then_falling_curve_of_twelve_trials_is_fitted_past_its_best_point() -> None:
    # 5, 9, 11, 12/12 then 7, 5, 0/12 once printed "v90 <1.00".
    m = _limits(_counts([1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0], [5, 9, 11, 12, 7, 5, 0], 12))["v90"]
    assert m.censored == "" and 2.5 <= m.estimate_mps < 3.0
    assert m.empirical_mps == 2.5  # the cross-check starts from the best point, not the slowest
    assert m.ci_lo_mps <= m.estimate_mps <= m.ci_hi_mps


def test_that_rising_data_are_not_read_as_a_falling_limit() -> None:
    # 0/5, 2/5, 5/5 at 1, 2, 3 m/s: perched at the fastest, failed at the slowest.
    for m in _limits(_counts([1.0, 2.0, 3.0], [0, 2, 5], 5)).values():
        assert (m.censored, m.estimate_mps, m.peak_mps) == ("above", 3.0, 3.0)
        assert m.low_mps is not None and 1.0 < m.low_mps < 3.0
    lims = _limits(_counts([1.0, 2.0, 3.0], [0, 1, 3], 5))  # rising, never at 90 %
    assert lims["v90"].censored == "never" and math.isnan(lims["v90"].estimate_mps)


def test_that_a_window_of_one_perching_speed_is_bracketed_around_it() -> None:
    # 0/4, 4/4, 0/4 at 1, 2, 3 m/s once printed "<1.00".
    for m in _limits(_counts([1.0, 2.0, 3.0], [0, 4, 0], 4)).values():
        assert m.censored == "" and 2.0 <= m.estimate_mps <= 3.0
        assert m.ci_lo_mps <= 2.0 and m.ci_hi_mps >= 3.0


def test_that_a_peak_under_target_at_the_slowest_speed_is_below_it() -> None:
    m = _limits(_counts([1.0, 2.0, 3.0], [2, 1, 0], 3))["v90"]
    assert (m.censored, m.estimate_mps) == ("below", 1.0)


def test_that_a_rate_that_does_not_fall_past_the_best_point_has_no_falling_limit() -> None:
    # The fastest of tied best points is the peak, so only a later rise can flatten the fit.
    m = max_perch_speed([1.0] * 2 + [2.0] * 10 + [3.0] * 10, [True] * 2 + [False] * 8 + [True] * 2 +
                        [True] * 9 + [False], [0] * 2 + [1] * 10 + [2] * 10, target=0.5, n_boot=0)
    assert m.peak_mps == 1.0 and m.censored == "nolimit" and math.isnan(m.estimate_mps)


@pytest.mark.parametrize("n", [5, 10])
def test_that_separated_data_give_an_interval_at_least_as_wide_as_the_separation_bracket(n: int) -> None:
    # 5/5 at 2 m/s, 0/5 at 3 m/s once printed "v90 2.04 (2.04-2.04)": stratified resampling of
    # all-or-nothing points has nothing to resample.
    for m in _limits(_counts([2.0, 3.0], [n, 0], n)).values():
        assert m.censored == ""
        assert m.ci_lo_mps <= 2.0 and m.ci_hi_mps >= 3.0


@pytest.mark.parametrize("n", [1, 3])
def test_that_too_few_trials_to_place_v90_above_the_slowest_speed_read_below_it_not_a_clamp(n: int) -> None:
    # n/n at 2 m/s then 0/n once read "v90 2.00 (2.00-2.00)", a clamp to the best point; 3/3
    # shows only P >= 0.37 there, and the fit crosses 90 % before 2 m/s.
    lims = _limits(_counts([2.0, 3.0], [n, 0], n))
    assert (lims["v90"].censored, lims["v90"].estimate_mps) == ("below", 2.0)
    assert lims["v50"].censored == "" and lims["v50"].ci_lo_mps <= 2.0 and lims["v50"].ci_hi_mps >= 3.0


def test_that_the_interval_holds_its_estimate_on_skewed_and_sparse_data() -> None:
    # The percentile interval alone can miss the estimate; its union with the basic interval
    # cannot, so no widening to the estimate is needed (or present).
    rng = np.random.default_rng(7)
    speeds = np.arange(1.0, 4.01, 0.5)
    checked = 0
    for _ in range(300):
        n = int(rng.integers(2, 12))
        v = np.repeat(speeds, n)
        p = 1.0 / (1.0 + np.exp(-(rng.uniform(0, 4) - rng.uniform(0.5, 15) * (v - rng.uniform(1.5, 3.5)))))
        m = max_perch_speed(v, rng.random(v.size) < p, np.repeat(np.arange(7), n), n_boot=60,
                            seed=int(rng.integers(1000)))
        if m.censored == "":
            checked += 1
            assert m.ci_lo_mps <= m.estimate_mps <= m.ci_hi_mps
    assert checked >= 150


def test_that_no_speed_shown_at_the_target_is_said_beside_the_sweep_table() -> None:
    import io

    from host_tools.cli.sweep import print_table

    # 9/10 at the best point shows only P >= 0.61; 30/30 shows 0.905.
    shown, unshown = _counts([1.0, 2.0, 3.0], [30, 30, 0], 30), _counts([1.0, 2.0, 3.0], [9, 9, 0], 10)
    for rows, k, n in ((shown, 30, 30), (unshown, 9, 10)):
        (case,) = envelope.case_envelopes(rows, n_boot=20)
        assert case.max_speed[0.9].peak_lower_bound == pytest.approx(envelope.lower_bound(k, n))
        buf = io.StringIO()
        print_table({"envelope": [case.as_dict()]}, buf)
        assert ("no tested speed shows 90 %" in buf.getvalue()) == (k < 29)
    assert envelope.lower_bound(29, 29) >= 0.9 > envelope.lower_bound(28, 28)
