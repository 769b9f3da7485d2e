"""Plots: the artists are there, the axes carry units, files are PNG or SVG."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import math  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from host_tools.errors import UsageError  # noqa: E402
from host_tools.logs.flightlog import FlightLog  # noqa: E402
from host_tools.plots.flight import (  # noqa: E402
    ANGLE_VIEW_DEG, COUNT_LABEL, PHASE_COLORS, THETA_LABEL, TIME_LABEL, plot_imu, plot_motors, plot_pitch, plot_sim_over_flight,
    plot_success_vs_speed, save_figure, trial_figure,
)
from logs_fixtures import synthetic_trial  # noqa: E402


def _shifted(log: FlightLog, dt_s: float, source: str = "sim", meta: dict | None = None) -> FlightLog:
    """The same log on a clock dt_s later (another file's impact falls elsewhere)."""
    blocks = {b.name: {"t_s": b.t_s + dt_s, **b.values} for b in log.blocks}
    return FlightLog.from_blocks(blocks, meta or {}, source=source)


def _labels(ax) -> list[str]:
    """What names each trace: its legend label, or the log's name it carries (another log's traces
    in the IMU and motor panels are named once, in the figure's legend, by their line style)."""
    return [line.get_label() if line.get_gid() is None else line.get_gid() for line in ax.get_lines()]


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_that_the_pitch_plot_shades_every_phase_and_marks_key_instants():
    fig, ax = plt.subplots()
    h = plot_pitch(synthetic_trial(), ax=ax)
    assert len(h["phases"]) == 6
    x, y = h["line"].get_data()
    assert x[np.argmax(y)] == pytest.approx(1.12, abs=0.011)  # the log's own clock, as analyze prints it
    numbers = [m.get_text() for m in h["marks"] if hasattr(m, "get_text")]
    words = [m.get_label() for m in h["marks"] if not hasattr(m, "get_text") and m.get_label().startswith("(")]
    assert numbers == ["(1)", "(2)", "(3)", "(4)"]
    assert words == ["(1) approach", "(2) impact, flip starts", "(3) flap starts", "(4) perched"]
    assert "[deg]" in ax.get_ylabel() and ax.get_xlabel() == TIME_LABEL and ax.get_title()


def test_that_the_flip_apex_is_named_for_the_angle_it_marks():
    fig, ax = plt.subplots()
    h = plot_pitch(synthetic_trial(), ax=ax, angle="theta")
    apex = [m for m in h["marks"] if m.get_label().startswith("flip apex")]
    assert [m.get_label() for m in apex] == ["flip apex: theta 50 deg"]  # the paper's theta_min
    assert apex[0].get_ydata()[0] == pytest.approx(np.min(h["line"].get_ydata()), abs=0.5)


def test_that_the_theta_plot_reads_the_paper_angle():
    h = plot_pitch(synthetic_trial(), angle="theta")
    assert np.min(h["line"].get_ydata()) == pytest.approx(50.0, abs=0.5)


def test_that_imu_and_motor_panels_have_their_signals():
    fig, (a, b, c) = plt.subplots(3)
    h = plot_imu(synthetic_trial(), a, b)
    assert len(h["acc"]) == 4 and len(h["gyro"]) == 3
    m = plot_motors(synthetic_trial(), c)
    assert [line.get_label() for line in m["lines"]] == ["flipflap.flapThrust"]
    assert "[g]" in a.get_ylabel() and "[deg/s]" in b.get_ylabel()


def test_that_sim_over_flight_shifts_the_simulation_onto_the_flights_impact():
    sim = _shifted(synthetic_trial(with_app=False, rate_hz=500), -0.5)  # its impact at 0.35 s
    h = plot_sim_over_flight(synthetic_trial(), sim)
    for key in ("flight", "sim"):
        x, y = h[key]["line"].get_data()
        assert np.interp(0.84, x, y) == pytest.approx(-30.0, abs=1.0)  # just before the flight's impact
        assert x[np.argmax(y)] == pytest.approx(1.12, abs=0.011)


def test_that_the_trial_figure_plots_and_names_theta_on_the_logs_clock():
    fig = trial_figure([synthetic_trial()])
    ax = fig.axes[0]
    assert any(THETA_LABEL in lab and "flipflap.theta" in lab for lab in _labels(ax))
    assert fig.axes[3].get_xlabel().startswith(TIME_LABEL) and "impact of sim at 0.850 s" in fig.axes[3].get_xlabel()
    assert fig.axes[0].get_xlim()[0] <= 0.85 <= fig.axes[0].get_xlim()[1]


def test_that_plot_a_b_titles_both_outcomes_and_draws_both_files_in_every_panel():
    a, b = synthetic_trial(), _shifted(synthetic_trial("detached"), 3.0)
    fig = trial_figure([a, b], labels=["a.csv", "b.csv"])
    title = fig._suptitle.get_text()
    assert "a.csv: perched" in title and "b.csv: detached (the app aborted: flap_timeout)" in title
    for ax in fig.axes[:4]:
        assert any("b.csv" in lab for lab in _labels(ax)), ax.get_title()
    x, y = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("b.csv")][0].get_data()
    assert np.interp(0.84, x, y) == pytest.approx(np.interp(0.84, *synthetic_trial().signal("flipflap.theta")), abs=1)


def test_that_a_simulated_trial_over_a_flight_is_in_every_panel_and_never_cut():
    sim_log = synthetic_trial()
    blocks = {blk.name: {"t_s": blk.t_s, **blk.values} for blk in sim_log.blocks}
    blocks["motors"] = {"t_s": blocks["imu"]["t_s"], "motor.m2": 30000.0 + 0 * blocks["imu"]["t_s"]}
    sim = _shifted(FlightLog.from_blocks(blocks, source="sim"), 0.0)
    t = blocks["imu"]["t_s"]
    cut = {k: v[t < 1.35] for k, v in blocks["imu"].items()}  # the flight's log ends 0.5 s after its impact
    flight = FlightLog.from_blocks({"imu": cut}, source="cfclient")
    fig = trial_figure([flight], sim, labels=["flight.csv"], sim_label="run")
    for ax in fig.axes[:4]:
        assert any("simulation run" in lab for lab in _labels(ax)), ax.get_title()
    assert "no motor signals" not in " ".join(tx.get_text() for tx in fig.axes[3].texts)
    assert fig.axes[0].get_xlim()[1] >= sim.time_span_s()[1] - 1e-9


def test_that_no_legend_sits_beside_the_panels():
    fig = trial_figure([synthetic_trial(), synthetic_trial("detached")])
    fig.canvas.draw()
    widths = {round(ax.get_position().width, 3) for ax in fig.axes}
    assert len(widths) == 1 and widths.pop() > 0.8
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is not None:
            inner, box = leg.get_window_extent(), ax.get_window_extent()
            assert inner.x0 >= box.x0 - 1 and inner.x1 <= box.x1 + 1


def test_that_long_log_names_keep_every_panel_legend_inside_its_panel_naming_signals_only():
    # cfclient session names are long: one entry per log and panel ran past the figure's edges
    names = [f"v{v}_w0_flip-and-flap/20261224T04-30-00" for v in ("0.5", "1", "2", "3")]
    fig = trial_figure([synthetic_trial()] * 4, labels=names)
    fig.canvas.draw()
    for ax in fig.axes[1:4]:
        leg = ax.get_legend()
        inner, box = leg.get_window_extent(), ax.get_window_extent()
        assert inner.x0 >= box.x0 - 1 and inner.x1 <= box.x1 + 1, ax.get_title()
        assert not any(n in t.get_text() for t in leg.get_texts() for n in names), ax.get_title()
    figure_legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert all(n in figure_legend for n in names)


def test_that_a_tumbling_angle_is_cut_at_the_view_and_says_so():
    log = synthetic_trial()
    blocks = {b.name: {"t_s": b.t_s, **b.values} for b in log.blocks}
    ta = blocks["app"]["t_s"]
    blocks["app"]["flipflap.theta"] = np.where(ta > 1.5, 50.0 + 2000.0 * (ta - 1.5), blocks["app"]["flipflap.theta"])
    fig = trial_figure([FlightLog.from_blocks(blocks, source="sim")], full=True)
    lo, hi = fig.axes[0].get_ylim()
    assert ANGLE_VIEW_DEG[0] <= lo and hi == ANGLE_VIEW_DEG[1]
    assert any("axis cut" in tx.get_text() for tx in fig.axes[0].texts)


def test_that_success_vs_speed_draws_wilson_bars_per_bin():
    v = np.linspace(0.5, 3.5, 40)
    ok = v < 2.0
    fig, ax = plt.subplots()
    h = plot_success_vs_speed(ax, v, ok, label="flip", bins=4)
    b = h["binned"]
    assert b.n.sum() == 40 and ax.get_xlabel() == "impact speed [m/s]"
    assert "Wilson" in h["rate"].get_label()


def test_that_success_counts_never_overlap_a_marker_bar_or_tick_of_any_curve():
    v = np.linspace(0.5, 3.5, 80)
    fig, ax = plt.subplots(layout="constrained")
    hs = [plot_success_vs_speed(ax, v, v < x, label=f"c{x}", bins=4) for x in (2.0, 3.0)]
    fig.canvas.draw()
    to_px = ax.transData.transform
    points = [to_px(np.column_stack(h["rate"].lines[0].get_data())) for h in hs]
    points += [to_px(np.column_stack(h["trials"].get_data())) for h in hs]
    bars = [to_px(seg) for h in hs for coll in h["rate"].lines[2] for seg in coll.get_segments()]
    for h in hs:
        for tx in h["counts"]:
            tb = tx.get_window_extent().padded(4)
            for px, py in np.vstack(points):
                assert not tb.contains(px, py), tx.get_text()
            for (x0, y0), (x1, y1) in bars:
                assert not (tb.x0 <= x0 <= tb.x1 and min(y0, y1) <= tb.y1 and max(y0, y1) >= tb.y0), tx.get_text()
    legend = ax.get_legend()
    assert legend.get_title().get_text() == COUNT_LABEL and len(legend.get_texts()) == 2


@pytest.mark.parametrize("ext", [".png", ".svg"])
def test_that_figures_save_as_png_or_svg(tmp_path, ext):
    out = save_figure(trial_figure([synthetic_trial()]), tmp_path / f"f{ext}")
    head = out.read_bytes()[:64]
    assert head.startswith(b"\x89PNG") if ext == ".png" else b"<svg" in out.read_bytes()[:400]


def test_that_another_extension_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match=r"\.png or \.svg"):
        save_figure(plt.figure(), tmp_path / "f.jpg")


def test_that_plot_a_b_spans_every_file_to_its_end():
    # two 4.5 s simulated recordings whose impacts differ by 0.22 s: the axis reaches the later end
    a = _shifted(synthetic_trial(), 0.0)
    blocks = {b.name: {"t_s": np.concatenate([b.t_s, b.t_s[-1] + 0.001 + np.arange(0, 1.9, 0.001)]),
                       **{k: np.concatenate([v, np.full(1900, v[-1])]) for k, v in b.values.items()}}
              for b in a.blocks}
    longer = FlightLog.from_blocks(blocks, source="sim")
    b = _shifted(longer, -0.22)
    fig = trial_figure([longer, b], labels=["a", "b"])
    end_a, end_b = longer.time_span_s()[1], b.time_span_s()[1] + 0.22
    assert fig.axes[0].get_xlim()[1] >= max(end_a, end_b) - 1e-6


def test_that_the_impact_and_failure_shadings_are_told_apart():
    from matplotlib.colors import to_rgb
    for failure in ("detached", "abort"):
        assert math.dist(to_rgb(PHASE_COLORS["impact"]), to_rgb(PHASE_COLORS[failure])) > 0.2


def test_that_a_mark_beyond_the_cut_angle_axis_sits_on_its_edge_and_says_so():
    log = synthetic_trial("detached")
    blocks = {}
    for b in log.blocks:
        vals = dict(b.values)
        for k in ("flipflap.theta", "flipflap.pitch"):
            if k in vals:  # the body tumbles on after it lets go: 4000 deg/s from 1.3 s
                vals[k] = vals[k] + np.where(b.t_s > 1.3, 4000.0 * (b.t_s - 1.3), 0.0)
        blocks[b.name] = {"t_s": b.t_s, **vals}
    tumbling = FlightLog.from_blocks(blocks, log.meta, log.events, source="sim")
    fig = trial_figure([tumbling], full=True)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    marks = [ln for ln in ax.get_lines() if ln.get_label().startswith("(")]
    assert marks
    for ln in marks:
        assert lo - 1e-6 <= ln.get_ydata()[0] <= hi + 1e-6, ln.get_label()
    assert any("axis edge" in ln.get_label() for ln in marks)


def test_that_an_output_folder_check_leaves_nothing_behind_and_a_plot_folder_is_not_probed(tmp_path, monkeypatch):
    import tempfile

    from host_tools.folders import ensure_folder
    from host_tools.plots.output import make_parent

    (tmp_path / ".write-probe").write_text("a user's file")
    ensure_folder(tmp_path, "here")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".write-probe"]
    monkeypatch.setattr(tempfile, "mkstemp", lambda **kw: pytest.fail("a plot's folder was probed"))
    make_parent(tmp_path / "sub" / "p.png")
    assert (tmp_path / "sub").is_dir()


def test_that_a_simulations_flap_thrust_is_dashed_and_the_flights_is_not():
    import matplotlib.pyplot as plt

    from host_tools.plots.flight import trial_figure

    fig = trial_figure([synthetic_trial()], synthetic_trial(), labels=["flight"], sim_label="sim")
    flap = [line for line in fig.axes[3].get_lines() if line.get_color() == "k"]  # the flap command's colour
    assert [line.get_linestyle() for line in flap] == ["-", "--"]
    fig.canvas.draw()
    for ax in fig.axes[1:]:
        leg = ax.get_legend().get_window_extent()
        for line in ax.get_lines():
            xy = ax.transData.transform(np.column_stack(line.get_data()))
            inside = (xy[:, 0] > leg.x0) & (xy[:, 0] < leg.x1) & (xy[:, 1] > leg.y0) & (xy[:, 1] < leg.y1)
            assert not inside.any(), (ax.get_title(), line.get_label())  # no trace under a legend
    plt.close(fig)


def test_that_the_censored_markers_legend_says_what_the_sweeps_table_key_says():
    from host_tools.cli.sweep import TABLE_LEGEND
    from host_tools.plots.flight import censor_handles

    at_least, below = (h.get_label() for h in censor_handles())
    assert at_least == "^ at least (>=): perched at the fastest tested speed"
    assert below == "v below (<): under target already at the slowest"
    for label in (at_least, below):
        assert label.split(": ", 1)[1] in TABLE_LEGEND


def test_that_six_flights_and_a_simulation_each_get_a_line_style_of_their_own():
    from host_tools.plots.flight import SIM_K, _styles

    styles = [repr(_styles(k).get("ls", "-")) for k in range(7)] + [repr(_styles(SIM_K)["ls"])]
    assert len(set(styles)) == len(styles)
