"""The animation's layout: every text readable, none over another."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import dataclasses  # noqa: E402
import math  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from host_tools.plots.animation import _subtitle, animation_figure  # noqa: E402
from host_tools.plots.track import track_from_log  # noqa: E402
from logs_fixtures import synthetic_trial  # noqa: E402


MIN_GAP_PX = 6.0


@pytest.mark.parametrize("n", [1, 2])
def test_that_the_top_caption_the_panel_titles_and_the_frame_captions_do_not_touch(n):
    tracks = [track_from_log(synthetic_trial(), label=f"flight {i}") for i in range(n)]
    fig, panels = animation_figure(tracks)
    try:
        _subtitle(fig, slow=4.0)
        for p in panels:
            p.show(0.1)
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        texts = [fig._suptitle] + [t for p in panels for t in (p.ax._left_title, p.caption)]
        boxes = [t.get_window_extent(r) for t in texts if t.get_text()]
        assert len(boxes) == 1 + 2 * n
        for i, a in enumerate(boxes):
            assert fig.bbox.contains(a.x0, a.y0) and fig.bbox.contains(a.x1, a.y1)
            for b in boxes[i + 1:]:
                assert not a.overlaps(b), (a, b)
                # half a line of 9 pt text (6 px at 100 dpi) apart where they share columns:
                # closer, the lines read as one block
                if a.x0 < b.x1 and b.x0 < a.x1:
                    assert min(abs(a.y0 - b.y1), abs(b.y0 - a.y1)) >= MIN_GAP_PX, (a, b)
    finally:
        plt.close(fig)


def test_that_the_bar_reads_what_the_magnet_holds_at_the_frame_when_the_log_has_it():
    # A simulated trial's recording carries sim.magnetCapacity: hanging, the shear's peel takes the
    # 1 N magnet below its pull-off, and the bar says what it holds then, not the pull-off alone.
    from core_support import require_core

    require_core()
    from sim_harness.trial.config import TrialConfig
    from sim_harness.trial.run import run_trial

    log = run_trial(TrialConfig(v0_mps=2.0), record=True).log
    tr = track_from_log(log, label="sim")
    assert tr.holds_N is not None
    fig, panels = animation_figure([tr])
    try:
        panels[0].show(float(tr.t_s[-1]) - panels[0].ref_s)
        text = panels[0].bar_text.get_text()
        held = float(tr.holds_N[-1])
        assert f"holds {held:.2f} N" in text and "pull-off 1.00 N" in text and held < 0.9
    finally:
        plt.close(fig)


def test_that_a_flight_logs_caption_states_only_the_logged_pitch_and_phase_never_a_foot_position():
    from host_tools.plots.animation import caption_text

    tr = track_from_log(synthetic_trial(with_app=False), label="flight")
    assert tr.kind == "rigid"
    for k in range(0, tr.t_s.size, 50):
        text = caption_text(tr, k)
        assert "off the wall" not in text and "foot held" not in text
        assert text.endswith(f"pitch {math.degrees(tr.pitch_rad[k]):.0f} deg, foot not logged")


def test_that_a_simulated_foot_held_again_after_the_detachment_is_captioned_a_re_catch():
    from sim_harness.trial.config import TrialConfig
    from sim_harness.trial.run import run_trial

    from host_tools.plots.animation import caption_text

    res = run_trial(TrialConfig(strategy="flip", v0_mps=1.0), record=True)
    tr = track_from_log(res.log, label="sim")
    t_off = tr.seg.first("detached")
    assert tr.kind == "chain" and t_off is not None
    k = tr.index(t_off + 0.05)
    caught = dataclasses.replace(tr, held=np.ones_like(tr.held))  # the foot caught the wall again there
    assert caption_text(caught, k).endswith("foot caught again")
    assert "foot held" in caption_text(caught, tr.index(tr.contact_t_s + 0.01))


def test_that_a_flight_logs_foot_is_drawn_grey_never_as_held():
    import matplotlib.pyplot as plt

    from host_tools.plots.animation import animation_figure
    from host_tools.plots.poses import HELD_COLOR, UNLOGGED_COLOR

    tr = track_from_log(synthetic_trial(with_app=False), label="flight")
    assert tr.held.any()  # the track assumes a hold from the phases
    fig, panels = animation_figure([tr])
    try:
        for k in range(0, tr.t_s.size, 100):
            panels[0].chain.show(tr, k)
            assert panels[0].chain.foot.get_markerfacecolor() not in (HELD_COLOR, "white")
            assert panels[0].chain.foot.get_markeredgecolor() == UNLOGGED_COLOR
    finally:
        plt.close(fig)
