"""The sweep's plots are written, in each format, with units on their axes."""

from __future__ import annotations

from pathlib import Path

import pytest

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from sim_harness.studies.envelope import case_envelopes
from sim_harness.studies.envelope_plots import plot_failure_modes, plot_max_speed, plot_success, write_sweep_plots
from sim_harness.studies.sweep import run_sweep
from test_sweep_double import fake_trial, small_plan


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    return run_sweep(small_plan(trials=6), None, jobs=1, trial_fn=fake_trial, progress=False).rows


def test_that_every_plot_is_written_in_every_format(tmp_path: Path, rows: list[dict]) -> None:
    files = write_sweep_plots(rows, tmp_path, ("png", "svg"))
    names = sorted(p.name for p in files)
    assert names == sorted(f"{n}.{f}" for n in ("success_vs_speed", "max_perch_speed", "failure_modes")
                           for f in ("png", "svg"))
    assert all(p.stat().st_size > 1000 for p in files)
    assert (tmp_path / "success_vs_speed.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_that_the_success_plot_has_a_panel_per_wall_with_a_curve_per_strategy(rows: list[dict]) -> None:
    fig = plt.figure()
    plot_success(fig, rows)
    axes = fig.axes
    assert [a.get_title() for a in axes] == ["wall α = 0°", "wall α = -30°"]
    assert all("[m/s]" in a.get_xlabel() for a in axes)
    labels = sorted(t.get_text() for t in axes[0].get_legend().get_texts())
    assert [lab.split(" (")[0] for lab in labels] == ["flip", "flip-and-flap"]
    plt.close(fig)


def test_that_the_max_speed_plot_shows_the_paper_beside_each_case(rows: list[dict]) -> None:
    fig, ax = plt.subplots()
    plot_max_speed(ax, case_envelopes(rows, n_boot=50))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "paper, experiments (Sec. V)" in labels and "[m/s]" in ax.get_ylabel()
    assert len(ax.get_xticklabels()) == 4
    # Each case's target band is drawn as its span, containing the paper's limit.
    from sim_harness.studies.envelope_plots import PAPER_MAX_SPEED_MPS, TARGET_BAND_MPS

    assert "target band around the experiments" in labels
    spans = sorted(tuple(sorted(line.get_ydata())) for line in ax.get_lines() if line.get_linewidth() == 6)
    assert spans == sorted(TARGET_BAND_MPS.values())
    for key, (lo, hi) in TARGET_BAND_MPS.items():
        assert lo < PAPER_MAX_SPEED_MPS[key] < hi
    plt.close(fig)


def _assert_each_speed_stacks_to_one(ax) -> None:
    tops: dict[float, float] = {}
    for bar in ax.patches:
        x = round(bar.get_x() + bar.get_width() / 2, 6)
        tops[x] = max(tops.get(x, 0.0), bar.get_y() + bar.get_height())
    assert tops and all(abs(t - 1.0) < 1e-9 for t in tops.values())


def test_that_failure_modes_stack_to_the_whole_of_each_speed(rows: list[dict]) -> None:
    fig = plt.figure()
    plot_failure_modes(fig, case_envelopes(rows, n_boot=10))
    ax = fig.axes[0]
    _assert_each_speed_stacks_to_one(ax)
    plt.close(fig)


@pytest.mark.parametrize("outcome", ["not_triggered", "some_future_outcome"])
def test_that_failure_modes_draw_every_outcome_even_one_without_a_listed_colour(rows: list[dict],
                                                                             outcome: str) -> None:
    relabelled = [dict(r, outcome=outcome) if r["outcome"] != "perched" else r for r in rows]
    fig = plt.figure()
    plot_failure_modes(fig, case_envelopes(relabelled, n_boot=10))
    ax = fig.axes[0]
    assert outcome in [b.get_label() for b in ax.containers]
    _assert_each_speed_stacks_to_one(ax)
    plt.close(fig)


def test_that_the_max_speed_legend_uses_the_markers_of_its_points_and_draws_not_reached(rows: list[dict]) -> None:
    from dataclasses import replace

    envs = case_envelopes(rows, n_boot=50)
    first = envs[0]
    never = replace(first.max_speed[0.9], censored="never")
    envs = [replace(first, max_speed={**first.max_speed, 0.9: never}), *envs[1:]]
    fig, ax = plt.subplots()
    plot_max_speed(ax, envs)
    entries = {t.get_text(): h.get_marker() for t, h in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)}
    assert entries["model, P(perch) = 90%"] == "o" and entries["model, P(perch) = 50%"] == "s"
    assert entries["paper, experiments (Sec. V)"] == "*"
    assert any(k.startswith("x no speed: not reached") for k in entries)
    assert "not reached" in [t.get_text() for t in ax.texts]
    plt.close(fig)
