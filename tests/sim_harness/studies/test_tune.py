"""The gain search against the deterministic double (its optimum is known: kp 0.1, kd 1.5)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from host_tools.errors import UsageError
from sim_harness.studies.table import read_trials
from sim_harness.studies.envelope import lower_bound
from sim_harness.studies.tune import (CONFIRM_SEED_KEY, TUNE_JSON, TUNE_TRIALS_CSV, Candidate, TunePlan, TuneSpace,
                                      _indistinguishable, summary_lines, tune, validate_tune)
import test_sweep_double as double
from test_sweep_double import NOMINAL, fake_trial


def _plan(**kw: object) -> TunePlan:
    base = dict(wall_alpha_deg=0.0, speeds_mps=(2.0, 2.5, 3.0, 3.5), trials=8, budget=900,
                confirm_trials=30, seed=5, nominal=NOMINAL, base_gains=(0.1, 1.5))
    base.update(kw)
    return TunePlan(**base)  # type: ignore[arg-type]


def test_that_the_search_finds_the_known_optimum_within_its_budget() -> None:
    res = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False)
    assert 0.05 <= res.best.kp <= 0.15 and 1.0 <= res.best.kd <= 2.2
    assert res.trials_used <= 900 and len(res.rows) == res.trials_used
    # The double perches below about 3.0 m/s at the optimum (jitter and adhesion spread it).
    assert 2.5 < res.best.v_target_mps < 3.1
    coarse_best = max((c for c in res.candidates if c.stage == 0), key=lambda c: c.v_target_mps)
    assert res.best.v_target_mps >= coarse_best.v_target_mps
    assert res.margin_mps is not None and res.margin_mps >= 0
    assert res.confirm_n == 30 and res.confirm_ci[0] <= res.confirm_perched / 30 <= res.confirm_ci[1]


def test_that_a_tune_is_reproducible_from_its_seed_whatever_the_job_count() -> None:
    a = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False)
    b = tune(_plan(), jobs=2, trial_fn=fake_trial, progress=False)
    assert a.as_dict() == b.as_dict()


def test_that_candidates_share_the_scatter_draws_at_each_speed() -> None:
    res = tune(_plan(budget=500), jobs=1, trial_fn=fake_trial, progress=False)
    draws: dict[tuple, set] = {}
    for r in res.rows:
        if r["v_nominal_mps"] in (2.0, 2.5, 3.0, 3.5) and r["point_index"] < 36:
            draws.setdefault((r["v_nominal_mps"], r["trial_index"]), set()).add(r["adhesion_N"])
    assert all(len(v) == 1 for v in draws.values())


@pytest.mark.parametrize(
    "plan, message",
    [
        (_plan(wall_alpha_deg=120.0), r"wall angle: 120.0 deg out of range \[-90, 90\]"),
        (_plan(trials=0), "must be a positive integer"),
        (_plan(budget=100), "budget: 100 trials"),
        (_plan(space=TuneSpace(kd=(2.0, 1.0))), "kd range"),
        (_plan(target=1.0), "target"),
        (_plan(speeds_mps=()), "ladder is empty"),
    ],
)
def test_that_bad_tune_input_is_refused_before_any_trial(plan: TunePlan, message: str) -> None:
    double.CALLS.clear()
    with pytest.raises(UsageError, match=message):
        tune(plan, jobs=1, trial_fn=fake_trial, progress=False)
    assert double.CALLS == []


def test_that_validation_accepts_the_default_plan_with_its_default_budget() -> None:
    validate_tune(TunePlan())


def never_perching_trial(spec):  # type: ignore[no-untyped-def]
    out = fake_trial(spec)
    return type(out)("bounced", "foot never held", {})


def test_that_a_ladder_above_the_optimum_is_extended_down_until_it_brackets_it() -> None:
    # The double's optimum perches below about 3 m/s; every candidate fails the whole 4-5 m/s ladder.
    res = tune(_plan(speeds_mps=(4.0, 4.5, 5.0), budget=2000), jobs=1, trial_fn=fake_trial, progress=False)
    assert res.ladder_mps[0] < 3.0 and res.met_target
    assert res.best.censored == "" and 2.5 < res.best.v_target_mps < 3.1
    assert any("ladder extended from 4-5 to" in n for n in res.notes)


def test_that_a_ladder_below_the_optimum_is_extended_up() -> None:
    res = tune(_plan(speeds_mps=(1.0, 1.5), budget=2000), jobs=1, trial_fn=fake_trial, progress=False)
    assert res.ladder_mps[-1] > 3.0 and res.best.censored == ""


def test_that_tune_says_plainly_when_nothing_met_the_target() -> None:
    res = tune(_plan(trials=2, budget=3000), jobs=1, trial_fn=never_perching_trial, progress=False)
    assert not res.met_target and res.confirm_n == 0 and res.margin_mps is None
    assert res.ladder_mps[0] < 0.1  # extended down to the floor
    text = "\n".join(summary_lines(res))
    assert "nothing met the target" in text and "least bad" in text and "margin" not in text


def test_that_an_interrupted_tune_keeps_its_trials_and_a_rerun_resumes(tmp_path: Path, ctrl_c: None) -> None:
    with pytest.raises(KeyboardInterrupt):
        tune(_plan(), jobs=1, trial_fn=double.interrupting_trial, progress=False, out_dir=tmp_path)
    kept = read_trials(tmp_path / TUNE_TRIALS_CSV)
    assert len(kept) == 2 * 8 + 1  # two ladder speeds and one trial of the third, in order
    double.CALLS.clear()
    resumed = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False, out_dir=tmp_path)
    assert resumed.resumed_trials == len(kept) and len(double.CALLS) == resumed.trials_used - len(kept)
    fresh = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False)
    assert resumed.as_dict() == fresh.as_dict()
    assert json.loads((tmp_path / TUNE_JSON).read_text()) == json.loads(json.dumps(fresh.as_dict()))
    assert len(read_trials(tmp_path / TUNE_TRIALS_CSV)) == fresh.trials_used


def test_that_a_tune_shows_one_progress_bar_across_its_stages(capsys: pytest.CaptureFixture[str]) -> None:
    res = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert lines and all(line.startswith("tune [") for line in lines)
    assert lines[-1].split()[2] == f"{res.trials_used}/{res.trials_used}" and "eta" in lines[0]


def window_trial(spec):  # type: ignore[no-untyped-def]
    """The double with a slow edge, as the multilink plant has: it fails below 1.8 m/s too."""
    out = fake_trial(spec)
    if spec.v0_mps < 1.8:
        return type(out)("bounced", "too slow to flip", {})
    return out


def test_that_a_perching_window_is_ranked_by_its_falling_side_and_the_ladder_stays_in_it() -> None:
    # A window once ranked by a falling fit over all speeds read "<1.00" and walked the ladder
    # down to 0.062 m/s, "nothing met the target", although candidates perched at 2 m/s.
    res = tune(_plan(speeds_mps=(1.0, 1.5, 2.0, 2.5, 3.0, 3.5), budget=1500), jobs=1,
               trial_fn=window_trial, progress=False)
    assert res.met_target and res.ladder_mps[0] == 1.0
    assert res.best.censored == "" and 2.5 < res.best.v_target_mps < 3.1
    assert 0.05 <= res.best.kp <= 0.15 and 1.0 <= res.best.kd <= 2.2


def test_that_a_window_under_target_stops_the_ladder_and_says_where_the_best_was() -> None:
    def poor(spec):  # type: ignore[no-untyped-def]
        out = window_trial(spec)
        if out.outcome == "perched" and spec.trial_index % 2:
            return type(out)("detached", "demand above adhesion", {})
        return out

    res = tune(_plan(speeds_mps=(1.0, 1.5, 2.0, 2.5, 3.0), budget=1500), jobs=1, trial_fn=poor, progress=False)
    assert not res.met_target and res.ladder_mps[0] == 1.0 and res.best.censored == "never"
    text = "\n".join(summary_lines(res))
    assert "nothing met the target" in text and "is inside the ladder" in text and "not reached (best" in text
    assert "one-sided 95 % lower bound" in text


def test_that_tied_candidates_print_a_tie_not_a_zero_margin() -> None:
    res = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False)
    tied = replace(res, margin_mps=0.0)
    text = "\n".join(summary_lines(tied))
    assert "runner-up" in text and ": tie" in text and "+0.00" not in text


def test_that_a_censored_best_prints_no_interval_beside_its_bound() -> None:
    res = tune(_plan(speeds_mps=(1.0, 1.5), budget=2000), jobs=1, trial_fn=fake_trial, progress=False)
    above = replace(res, best=replace(res.best, censored="above", v_target_mps=1.5), v_target_ci_mps=(1.5, 1.5))
    line = next(x for x in summary_lines(above) if "max perch speed" in x)
    assert ">=1.50 m/s" in line and "CI" not in line


def test_that_the_budget_error_writes_large_counts_with_thousands_separators() -> None:
    with pytest.raises(UsageError, match=r"budget: 1,000 trials, the coarse grid and confirmation need 1,400"):
        validate_tune(_plan(speeds_mps=tuple(1.0 + 0.1 * i for i in range(17)), trials=9, budget=1000,
                            confirm_trials=23))


def test_that_a_tune_without_a_limit_writes_valid_json(tmp_path: Path) -> None:
    res = tune(_plan(trials=2, budget=3000), jobs=1, trial_fn=never_perching_trial, progress=False,
               out_dir=tmp_path / "t")
    json.loads((tmp_path / "t" / TUNE_JSON).read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert res.as_dict()["confirmation"]["speed_mps"] is None


def _confirmation_fails_one_in_five(spec):  # type: ignore[no-untyped-def]
    out = fake_trial(spec)
    if spec.point.seed_key == (CONFIRM_SEED_KEY,) and spec.trial_index % 5 == 0:
        return type(out)("detached", "demand above adhesion", {})
    return out


def test_that_the_fresh_confirmation_decides_whether_the_target_is_met() -> None:
    res = tune(_plan(), jobs=1, trial_fn=_confirmation_fails_one_in_five, progress=False)
    # The search's own draws put a limit at 90 %; 24/30 on fresh draws cannot show 90 %.
    assert res.search_met and (res.confirm_perched, res.confirm_n) == (24, 30)
    assert res.confirm_lower_bound == pytest.approx(lower_bound(24, 30)) and res.confirm_lower_bound < 0.9
    assert not res.met_target
    text = "\n".join(summary_lines(res))
    assert "does not uphold the search" in text and "best, unconfirmed" in text and "the target is met" not in text


def test_that_an_upheld_confirmation_meets_the_target_at_the_low_end_of_the_interval() -> None:
    res = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False)
    assert res.met_target and res.confirm_perched == res.confirm_n == 30
    assert res.confirm_lower_bound >= 0.9  # 30/30: 0.905
    assert res.confirm_speed_mps <= res.v_target_ci_mps[0] + 1e-9 < res.best.v_target_mps
    assert "the target is met" in "\n".join(summary_lines(res))


def test_that_each_stage_draws_afresh_while_its_candidates_share_the_draws() -> None:
    res = tune(_plan(), jobs=1, trial_fn=fake_trial, progress=False)
    stages = {c.stage for c in res.candidates}
    assert len(stages) >= 2
    # The same ladder speed and trial index in two stages: different scatter draws.
    by_key: dict[tuple, set] = {}
    for r in res.rows:
        by_key.setdefault((r["v_nominal_mps"], r["trial_index"]), set()).add(r["adhesion_N"])
    assert max(len(v) for v in by_key.values()) >= len(stages)


def test_that_an_optimum_on_a_search_bound_is_flagged() -> None:
    # The double's optimum is kp 0.1: a range starting at 0.2 puts the best on its lower bound.
    res = tune(_plan(space=TuneSpace(kp=(0.2, 0.4))), jobs=1, trial_fn=fake_trial, progress=False)
    assert res.best.kp == 0.2 and res.on_bound == ("kp at its lower bound 0.2",)
    assert any("optimum on a search bound: kp at its lower bound 0.2" in n for n in res.notes)


def _cand(kp: float) -> Candidate:
    return Candidate(kp, 1.5, 1.0, None, 0, 2.0, "", 0, 0, peak_mps=1.0, peak_rate=1.0)


def _stage_rows(perched: list[bool]) -> list[dict]:
    return [dict(v_nominal_mps=1.0 + 0.5 * (i // 10), trial_index=i % 10,
                 outcome="perched" if p else "detached") for i, p in enumerate(perched)]


def test_that_only_candidates_the_paired_holm_test_separates_leave_the_indistinguishable_set() -> None:
    best, close, far, farther = _cand(0.1), _cand(0.2), _cand(0.3), _cand(0.4)
    base = [True] * 30
    rows = {best.gains(): _stage_rows(base),
            close.gains(): _stage_rows([i % 10 != 0 for i in range(30)]),  # 3 discordant: p = 0.125
            far.gains(): _stage_rows([i % 3 != 0 for i in range(30)]),  # 10 discordant: p ~ 0.001
            farther.gains(): _stage_rows([i % 2 != 0 for i in range(30)])}  # 15: p ~ 3e-5
    same = _indistinguishable([best, close, far, farther], rows)
    assert same == [best, close]
    # Holm's step-down: 5 discordant draws (p = 0.031) are separated once the three smaller
    # p-values fall (threshold 0.05 / 1; Bonferroni's 0.05 / 4 would keep it) ...
    five, five_too = _cand(0.25), _cand(0.35)
    rows[five.gains()] = rows[five_too.gains()] = _stage_rows([i % 6 != 0 for i in range(30)])
    assert five not in _indistinguishable([best, five, far, farther], rows)
    # ... but two of them alone are kept (0.031 > 0.05 / 2), where an unadjusted test drops both.
    assert _indistinguishable([best, five, five_too], rows) == [best, five, five_too]
