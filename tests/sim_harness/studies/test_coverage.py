"""The envelope interval covers what it claims, on a thousand data sets of each known truth."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim_harness.studies.coverage import SHAPES, coverage, lowest_passing, table_line

DATA_SETS = 1000
# Coverage at or under 0.90 is rejected at the 1 % level from 922 of 1000 covered: the nominal
# 95 % interval passes with room, an 80 % one (the mutant that quadruples alpha) cannot.
PASS = lowest_passing(DATA_SETS, 0.90)
LOGISTIC = [s for s in SHAPES if not s.scatter]
DOC = Path(__file__).resolve().parents[3] / "docs" / "statistics.md"


@pytest.mark.parametrize("shape", LOGISTIC, ids=[s.name for s in LOGISTIC])
def test_that_the_95_percent_interval_covers_more_than_90_percent_at_20_trials(shape) -> None:  # type: ignore[no-untyped-def]
    c = coverage(shape, 20, data_sets=DATA_SETS)
    assert c[0.9].covered >= PASS and c[0.5].covered >= PASS, (c[0.9], c[0.5])
    # The figures the statistics page quotes are these.
    assert table_line(c[0.9], c[0.5]) in DOC.read_text()


def test_that_the_coverage_bound_rejects_an_80_percent_interval() -> None:
    c = coverage(SHAPES[0], 20, data_sets=DATA_SETS, confidence=0.8)
    assert c[0.9].covered < PASS and c[0.5].covered < PASS


def test_that_a_sharp_edge_with_speed_scatter_is_covered_by_the_actual_speed_gap() -> None:
    # The audit's 0.10: outcomes mix at a grid speed, and a smooth fit missed the step.
    edge = next(s for s in SHAPES if s.scatter)
    c = coverage(edge, 10, data_sets=200, n_boot=50)
    assert c[0.9].covered >= lowest_passing(200, 0.90) and c[0.9].median_width_mps < 0.6
