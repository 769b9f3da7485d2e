"""Plots of trials (matplotlib, Agg): every function takes `ax=` and returns its artists.

- `plot_pitch`, `plot_angles`: Fig. 9 of the paper: theta (the paper's angle) and pitch against
  time, phases shaded, key instants numbered in order, the flip's apex marked.
- `plot_imu`, `plot_motors`: the panels under it.
- `plot_sim_over_flight`: a simulated trial over a flight, shifted to the flight's impact.
One time base everywhere: the log's own clock (TIME_LABEL), the times analyze and sim print.
- `plot_success_vs_speed`: success rate against impact speed with Wilson
  intervals, generic over any trials (the sweep uses it too).
- `trial_figure` + `save_figure`: what `flipflap plot` writes (PNG or SVG by extension).
"""

from __future__ import annotations

import textwrap
import textwrap
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from host_tools import names  # noqa: E402
from host_tools.errors import UsageError, about  # noqa: E402
from host_tools.logs.flightlog import FlightLog  # noqa: E402
from host_tools.plots.output import make_parent, writing  # noqa: E402
from host_tools.analysis.metrics import (  # noqa: E402
    MOTOR_FULL, THETA_SIGNALS, flip_extreme, flip_window_end, pitch_deg, theta_deg)
from host_tools.analysis.segment import (  # noqa: E402
    ABORT, APPROACH, DETACHED, FLAP, FLIP, IDLE, IMPACT, PERCHED, Segmentation, Sig, segment,
)
from host_tools.analysis.stats import binned_success  # noqa: E402

FORMATS = (".png", ".svg")
#: One time base in text and figures: the log's own clock (a simulation's runs from its start
#: command), the times `analyze` and `sim` print. Other logs are shifted onto it at the impact.
TIME_LABEL = "time [s] (the log's clock)"
#: One angle vocabulary: theta is the paper's angle (the leg line from the wall, up), pitch the body's.
THETA_LABEL = "theta, the paper's angle"
PITCH_LABEL = "pitch, nose up"
#: The paper angle the plots draw, best first: the simulation's truth, else the app's tracked theta.
#: Instants marked on the angle plot, numbered in the order they happen.
KEY_INSTANTS = (
    (f"{APPROACH}_start", "approach"),
    (IMPACT, "impact, flip starts"),
    (f"{FLAP}_start", "flap starts"),
    (f"{PERCHED}_start", "perched"),
    (f"{DETACHED}_start", "detached"),
    (f"{ABORT}_start", "the app aborts"),
)
#: Shown around the impact by trial_figure [s before, s after] (a simulated trial: all of it after).
WINDOW_S = (2.0, 3.0)
#: Angle axes stop here: a detached vehicle tumbles through whole turns, which say nothing.
ANGLE_VIEW_DEG = (-200.0, 400.0)
PHASE_COLORS = {
    IDLE: "#eeeeee",
    APPROACH: "#d9e8f5",
    IMPACT: "#f7c6c5",
    FLIP: "#fde3bd",
    FLAP: "#d6efd0",
    PERCHED: "#e3d7ef",
    # the failures grey, far from the impact's pink beside which they often sit
    ABORT: "#c4c4c4",
    DETACHED: "#c4c4c4",
}
_ALL_VARS = {v.name: v for v in names.APP_LOGS + names.FIRMWARE_LOGS + names.SIM_LOGS}


def signal_label(name: str) -> str:
    """An axis label from names.py: what the signal is, its unit, and its log name."""
    v = _ALL_VARS.get(name)
    if v is None:
        return name
    unit = f" [{v.unit}]" if v.unit else ""
    return textwrap.fill(f"{v.brief}{unit}", 30) + f"\n({name})"  # short lines: a label fits its panel


def clip_angle_axis(ax: Axes, view: tuple[float, float] = ANGLE_VIEW_DEG) -> bool:
    """Keep an angle axis on the maneuver; say so on the axes when a curve runs off it."""
    lo, hi = ax.get_ylim()
    if lo >= view[0] and hi <= view[1]:
        return False
    ax.set_ylim(max(lo, view[0]), min(hi, view[1]))
    ax.text(0.99, 0.02, f"axis cut at {view[0]:g} .. {view[1]:g} deg (a detached body tumbles on)",
            transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.35")
    return True


def outcome_text(seg: Segmentation) -> str:
    """The trial's outcome in the one vocabulary, with the app's abort beside it."""
    text = seg.outcome
    if seg.abort_reason:
        text += f" (the app aborted: {seg.abort_reason})"
    return text


def _ax(ax: Axes | None) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    return ax


def _label(log: FlightLog) -> str:
    return str(log.meta.get("label") or log.meta.get("name") or log.source)


def shade_phases(ax: Axes, seg: Segmentation, shift_s: float = 0.0, labels: bool = True) -> list:
    """One shaded band per segment; each phase named once in the legend."""
    out = []
    seen: set[str] = set()
    for s in seg.segments:
        lab = f"{s.phase}" if labels and s.phase not in seen else None
        seen.add(s.phase)
        out.append(
            ax.axvspan(s.t_start_s + shift_s, s.t_end_s + shift_s, color=PHASE_COLORS.get(s.phase, "#dddddd"),
                       alpha=0.7, lw=0, label=lab, zorder=0)
        )
    return out


def _angle(log: FlightLog, seg: Segmentation, angle: str) -> tuple[np.ndarray, np.ndarray, str, str]:
    if angle == "theta":
        th = theta_deg(log)
        if th is None:
            raise UsageError(f"log ({log.source}) has no paper angle: needs {' or '.join(THETA_SIGNALS)}")
        return th[0], th[1], th[2], THETA_LABEL
    if angle == "pitch":
        p = pitch_deg(log, seg.impact_t_s if seg.is_trial else None)
        if p is None:
            raise UsageError(f"log ({log.source}) has no pitch: needs {Sig.APP_PITCH}, {Sig.GYRO[1]} or {Sig.PITCH}")
        return p[0], p[1], p[2], PITCH_LABEL
    raise UsageError(f"angle must be 'pitch' or 'theta', got {angle!r}")


def plot_pitch(
    log: FlightLog,
    ax: Axes | None = None,
    seg: Segmentation | None = None,
    label: str | None = None,
    shade: bool = True,
    mark: bool = True,
    angle: str = "pitch",
    shift_s: float = 0.0,
    **line_kw: Any,
) -> dict[str, Any]:
    """Fig. 9 style: pitch (or the paper's theta, angle="theta") [deg] against the log's time [s] (+ shift_s)."""
    ax = _ax(ax)
    seg = seg or segment(log)
    t, y, source, what = _angle(log, seg, angle)
    h: dict[str, Any] = {"phases": shade_phases(ax, seg, shift_s) if shade else []}
    (h["line"],) = ax.plot(t + shift_s, y, label=f"{label or _label(log)}: {what} ({source})", **line_kw)
    h["marks"] = _mark(ax, seg, t, y, shift_s, h["line"].get_color(), angle) if mark else []
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("angle [deg]")
    ax.set_title(f"{what.capitalize()} through the maneuver ({seg.method}: {outcome_text(seg)})")
    ax.grid(True, alpha=0.3)
    h["legend"] = ax.legend(loc="best", fontsize=7)
    return h


def _mark(ax: Axes, seg: Segmentation, t: np.ndarray, y: np.ndarray, shift_s: float, color: str,
          angle: str) -> list:
    """The key instants, numbered (1), (2), ... in the order they happen, and the flip's apex."""
    out: list = []
    if not t.size:
        return out
    shown = sorted((seg.instants[k], text) for k, text in KEY_INSTANTS if k in seg.instants)
    for i, (tk, text) in enumerate(shown, 1):
        yk = float(np.interp(tk, t, y))
        if not ANGLE_VIEW_DEG[0] <= yk <= ANGLE_VIEW_DEG[1]:
            # the angle axis stops at the view (clip_angle_axis): the mark sits on its edge, saying where it is
            text = f"{text} (at {yk:.0f} deg, drawn on the axis edge)"
            yk = min(max(yk, ANGLE_VIEW_DEG[0]), ANGLE_VIEW_DEG[1])
        # the number at the point, its words in the legend: neighbouring instants (impact, flip,
        # flap) sit close together, and full sentences there would overlap
        out.append(ax.plot([tk + shift_s], [yk], "o", color=color, ms=5, zorder=3, ls="none",
                           label=f"({i}) {text}")[0])
        out.append(ax.annotate(f"({i})", (tk + shift_s, yk), textcoords="offset points",
                               xytext=(3, 5) if i % 2 else (3, -12), fontsize=8,
                               bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7}))
    if seg.impact_t_s is not None:
        ext = flip_extreme(t, y, seg.impact_t_s, flip_window_end(seg) or float(t[-1]))
        if ext is not None:
            what = "theta" if angle == "theta" else "pitch"
            y_shown = min(max(ext[1], ANGLE_VIEW_DEG[0]), ANGLE_VIEW_DEG[1])
            out.append(ax.plot([ext[0] + shift_s], [y_shown], "v" if angle == "theta" else "D", color=color, ms=6,
                               zorder=3, ls="none", label=f"flip apex: {what} {ext[1]:.0f} deg")[0])
    return out


#: A panel's legend across its top, in headroom kept clear of the traces (LEGEND_HEADROOM): beside
#: the panels it would take their width, over the data it would hide it.
PANEL_LEGEND: dict[str, Any] = {"loc": "upper center", "ncol": 4, "fontsize": 7}
#: The headroom above the data, as a fraction of the data's span, that the panel legend sits in.
LEGEND_HEADROOM = 0.45


def legend_headroom(ax: Axes) -> None:
    """Raise the top of the y axis so the legend across the top lies above every trace."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + LEGEND_HEADROOM * (hi - lo))

#: A simulated trial's index in a figure starts here: every simulation is dashed, never a flight.
SIM_K = 100


def _styles(k: int) -> dict[str, Any]:
    """The first log solid, each other flight dotted or dash-dotted, every simulation dashed: the
    same signal keeps its colour, and a flight never looks like a simulation."""
    if k >= SIM_K:
        return {"ls": "--", "alpha": 0.9}
    return {} if k == 0 else {"ls": FLIGHT_DASHES[(k - 1) % len(FLIGHT_DASHES)], "alpha": 0.9}


#: The other flights' line styles, each distinct from the rest and from the simulations' "--"
#: (with two, the fourth flight looked like the second); a seventh flight repeats the second's.
FLIGHT_DASHES: tuple[Any, ...] = (":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)), (0, (8, 2, 1, 2)),
                                   (0, (3, 1, 1, 1, 1, 1, 1, 1)))


def plot_angles(log: FlightLog, ax: Axes, seg: Segmentation, label: str, shift_s: float = 0.0, k: int = 0,
                mark: bool = True) -> dict[str, Any]:
    """theta (the paper's angle, when logged) and pitch of one log on one angle axis."""
    h: dict[str, Any] = {"lines": [], "marks": []}
    style = _styles(k)
    colors = ("tab:blue", "tab:orange") if k == 0 else ("tab:purple", "tab:brown")
    drawn = []
    for angle, color in zip(("theta", "pitch"), colors):
        try:
            t, y, source, what = _angle(log, seg, angle)
        except UsageError:
            continue
        short = source if "integrated" not in source else f"integrated -{Sig.GYRO[1]}"
        (line,) = ax.plot(t + shift_s, y, color=color, lw=1.5 if angle == "theta" else 1.0,
                          label=f"{label}: {what} ({short})", **style)
        h["lines"].append(line)
        drawn.append((angle, t, y))
    if mark and drawn:
        angle, t, y = drawn[0]  # marks on theta when there is one: the paper's angle
        h["marks"] = _mark(ax, seg, t, y, shift_s, "k", angle)
    return h


def plot_imu(log: FlightLog, ax_acc: Axes | None = None, ax_gyro: Axes | None = None,
             seg: Segmentation | None = None, shift_s: float = 0.0, k: int = 0, label: str = "",
             shade: bool = True) -> dict[str, Any]:
    """Acceleration [g] and body rates [deg/s] against the log's time."""
    seg = seg or segment(log)
    ax_acc, ax_gyro = _ax(ax_acc), _ax(ax_gyro)
    style = _styles(k)
    h: dict[str, Any] = {"acc": [], "gyro": []}
    palette = ("tab:blue", "tab:orange", "tab:green")
    for name, c in zip(Sig.ACC, palette):
        if log.has(name):
            t, v = log.signal(name)
            h["acc"].append(ax_acc.plot(t + shift_s, v, lw=0.8, color=c, label=name, **style)[0])
    if all(log.has(n) for n in Sig.ACC):
        t, ax_ = log.signal(Sig.ACC[0])
        norm = np.sqrt(ax_**2 + log.signal(Sig.ACC[1])[1] ** 2 + log.signal(Sig.ACC[2])[1] ** 2)
        h["acc"].append(ax_acc.plot(t + shift_s, norm, color="k", lw=1.0, label="|acc|", **style)[0])
    for name, c in zip(Sig.GYRO, palette):
        if log.has(name):
            t, v = log.signal(name)
            h["gyro"].append(ax_gyro.plot(t + shift_s, v, lw=0.8, color=c, label=name, **style)[0])
    if k:
        _one_entry(h["acc"], label, style)
        _one_entry(h["gyro"], label, style)
    for a, title, unit in ((ax_acc, "Accelerometer", "specific force [g]"), (ax_gyro, "Gyroscope", "rate [deg/s]")):
        if shade:
            shade_phases(a, seg, shift_s, labels=False)
        a.set_ylabel(unit)
        a.set_xlabel(TIME_LABEL)
        a.set_title(title)
        a.grid(True, alpha=0.3)
        if _named(a):
            a.legend(**PANEL_LEGEND)
    return h


def _named(ax: Axes) -> bool:
    """Whether any trace of the panel has a legend label (another log's traces are named only in
    the figure's legend, so a panel may hold none)."""
    return any(not line.get_label().startswith("_") for line in ax.get_lines())


def _one_entry(lines: list, label: str, style: dict[str, Any]) -> None:
    """Another log's signals keep their colours and take its line style; the panel's legend names
    the signals once (their colours), and the figure's legend names each log by that line style
    (its angle trace): a long log name per panel ran past the figure's edges."""
    del style  # named once, in the figure's legend; the trace keeps the log's name as its gid
    for line in lines:
        line.set_label("_nolegend_")
        line.set_gid(label)


def plot_motors(log: FlightLog, ax: Axes | None = None, seg: Segmentation | None = None, shift_s: float = 0.0,
                k: int = 0, label: str = "", shade: bool = True) -> dict[str, Any]:
    """Motor commands as fractions of full, and the app's rear-pair flap command."""
    ax = _ax(ax)
    seg = seg or segment(log)
    style = _styles(k)
    h: dict[str, Any] = {"lines": [], "phases": shade_phases(ax, seg, shift_s, labels=False) if shade else []}
    for name, c in zip(Sig.MOTORS, ("tab:blue", "tab:orange", "tab:green", "tab:red")):
        if log.has(name):
            t, v = log.signal(name)
            h["lines"].append(ax.plot(t + shift_s, v / MOTOR_FULL, lw=0.9, color=c, label=name, **style)[0])
    if log.has(Sig.FLAP_THRUST):
        t, v = log.signal(Sig.FLAP_THRUST)
        # Thick and solid for the first flight, in the log's own style after it: dashed is a simulation's.
        h["lines"].append(ax.plot(t + shift_s, v, color="k", lw=2.0 if k == 0 else 1.2, label=Sig.FLAP_THRUST,
                                  **({"alpha": 0.6} | style))[0])
    if k:
        _one_entry(h["lines"], label, style)
    # Room above full scale for the legend: a saturated flap runs along 1.0.
    ax.set_ylim(-0.05, 1.35)
    ax.set_yticks([0.0, 0.25, 0.5, 0.75, 1.0])
    ax.set_ylabel("command [fraction of full]")
    ax.set_xlabel(TIME_LABEL)
    ax.set_title("Motors")
    ax.grid(True, alpha=0.3)
    if _named(ax):
        ax.legend(**PANEL_LEGEND)
    return h


def plot_sim_over_flight(flight: FlightLog, sim: FlightLog, ax: Axes | None = None,
                         flight_label: str | None = None, sim_label: str | None = None) -> dict[str, Any]:
    """The flight's pitch with its phases, and the simulation's over it, shifted to the flight's impact."""
    ax = _ax(ax)
    seg_f = segment(flight)
    seg_s = segment(sim)
    if seg_f.impact_t_s is None or seg_s.impact_t_s is None:
        which = "flight" if seg_f.impact_t_s is None else "simulation"
        raise UsageError(f"cannot align at impact: no impact found in the {which} log")
    shift = seg_f.impact_t_s - seg_s.impact_t_s
    h = {"flight": plot_pitch(flight, ax, seg_f, label=f"flight: {flight_label or _label(flight)}")}
    h["sim"] = plot_pitch(sim, ax, seg_s, label=f"simulation: {sim_label or _label(sim)} ({shift:+.3f} s)",
                          shade=False, mark=False, shift_s=shift, ls="--")
    ax.set_title("Simulated trial over the flight, aligned at impact")
    h["legend"] = ax.legend(loc="best", fontsize=7)
    return h


def plot_success_vs_speed(
    ax: Axes | None,
    speed_mps: Sequence[float] | np.ndarray,
    success: Sequence[bool] | np.ndarray,
    label: str = "trials",
    bins: int | Sequence[float] = 8,
    confidence: float = 0.95,
    color: str | None = None,
    show_trials: bool = True,
) -> dict[str, Any]:
    """Success rate per speed bin with Wilson intervals, and each trial as a tick at 0 or 1."""
    ax = _ax(ax)
    b = binned_success(speed_mps, success, bins, confidence)
    has = b.n > 0
    yerr = np.vstack([b.rate[has] - b.low[has], b.high[has] - b.rate[has]])
    h: dict[str, Any] = {"binned": b}
    h["rate"] = ax.errorbar(b.centres[has], b.rate[has], yerr=yerr, fmt="o-", capsize=3, color=color,
                            label=f"{label} ({int(confidence * 100)} % Wilson)")
    c = h["rate"].lines[0].get_color()
    # k/n in a row of its own under the data, one row per curve on these axes: clear of every
    # marker, bar and trial tick, whichever curve they belong to.
    row = len(getattr(ax, "_flipflap_count_rows", []))
    ax._flipflap_count_rows = [*getattr(ax, "_flipflap_count_rows", []), label]  # type: ignore[attr-defined]
    y_row = -0.1 - 0.08 * row
    h["counts"] = [ax.text(x, y_row, f"{int(k)}/{int(n)}", ha="center", va="center", fontsize=7, color=c)
                   for x, k, n in zip(b.centres[has], b.k[has], b.n[has])]
    if show_trials:
        v = np.asarray(speed_mps, dtype=float)
        s = np.asarray(success, dtype=bool)
        jitter = 0.02 * (np.arange(v.size) % 3 - 1)
        h["trials"] = ax.plot(v, s.astype(float) + jitter, "|", color=c, alpha=0.5, ms=8)[0]
    ax.set_ylim(min(ax.get_ylim()[0], y_row - 0.05) if row else y_row - 0.05, 1.08)  # room for the count rows
    ax.set_yticks(np.linspace(0.0, 1.0, 6))
    ax.set_xlabel("impact speed [m/s]")
    ax.set_ylabel("success rate (perched / trials)")
    ax.set_title("Success rate against impact speed")
    ax.grid(True, alpha=0.3)
    # Under the axes: inside, it would sit on the data; beside them, it would take their width.
    # Its title says what the count rows are, so the entries stay one per curve.
    h["legend"] = ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8,
                            title=COUNT_LABEL, title_fontsize=7)
    return h


#: What the numbers beside the success points are, in the legend.
COUNT_LABEL = "k/n in the rows under the curves: perched / trials per bin"


#: What a censored speed limit means, in the words of the sweep's table key and the plots' legends.
AT_LEAST = "perched at the fastest tested speed"
BELOW = "under target already at the slowest"


def censor_handles() -> list[Line2D]:
    """Legend entries for censored speed estimates (^ at least, v below), for plots that draw them."""
    return [Line2D([], [], ls="none", marker="^", color="0.3", label=f"^ at least (>=): {AT_LEAST}"),
            Line2D([], [], ls="none", marker="v", color="0.3", label=f"v below (<): {BELOW}")]


def trial_figure(logs: Sequence[FlightLog], sim: FlightLog | Sequence[FlightLog] | None = None, full: bool = False,
                 labels: Sequence[str] | None = None, sim_label: str | Sequence[str] | None = None) -> Figure:
    """Angles (theta and pitch, Fig. 9 style), IMU and motors of every log, the simulation's in every panel.

    The first log's clock is the time base; every other log (and the simulation) is shifted so
    its impact falls on the first one's. Around the impact (WINDOW_S, the whole simulated trial)
    unless `full` or no impact was found. `labels` name the logs (file names, say); by default
    their metadata's label or their source.
    """
    if not logs:
        raise UsageError("nothing to plot")
    names_ = list(labels) if labels is not None else [_label(log) for log in logs]
    if len(names_) != len(logs):
        raise UsageError(f"{len(names_)} labels for {len(logs)} logs")
    sims = [] if sim is None else [sim] if isinstance(sim, FlightLog) else list(sim)
    sim_names = [sim_label] if isinstance(sim_label, str) else list(sim_label or [])
    sim_names += [_label(s) for s in sims[len(sim_names):]]
    entries = list(zip(logs, names_)) + [(s, f"simulation {n}") for s, n in zip(sims, sim_names)]
    segs = []
    for log, name in entries:
        with about(name):  # a log's own problem names its trace, not "log"
            segs.append(segment(log))
    t_ref = segs[0].impact_t_s
    for (_, name), sg in list(zip(entries, segs))[len(logs):]:
        if t_ref is None or sg.impact_t_s is None:
            which = "flight" if t_ref is None else name
            raise UsageError(f"cannot align at impact: no impact found in the {which} log")
    shifts = [0.0 if t_ref is None or sg.impact_t_s is None else t_ref - sg.impact_t_s for sg in segs]
    fig, axes = plt.subplots(4, 1, figsize=(10, 12.5), sharex=True, layout="constrained")
    for i, ((log, name), sg, sh) in enumerate(zip(entries, segs, shifts)):
        k = i if i < len(logs) else SIM_K + i - len(logs)
        # A shift that prints as 0.000 s is none: "-0.000 s" on every trace said nothing.
        shown = name if abs(sh) < 5e-4 else f"{name}, {sh:+.3f} s"
        plot_angles(log, axes[0], sg, shown, sh, k, mark=k == 0)
        plot_imu(log, axes[1], axes[2], sg, sh, k, label=shown, shade=k == 0)
        plot_motors(log, axes[3], sg, sh, k, label=shown, shade=k == 0)
    shade_phases(axes[0], segs[0], 0.0, labels=False)
    phases = [Patch(color=PHASE_COLORS.get(ph, "#dddddd"), alpha=0.7, label=ph)
              for ph in dict.fromkeys(s.phase for s in segs[0].segments)]
    if not axes[3].get_lines():
        axes[3].text(0.5, 0.5, "no motor signals in " + ("these logs" if len(entries) > 1 else "this log"),
                     ha="center", va="center", transform=axes[3].transAxes)
    axes[0].set_ylabel("angle [deg]")
    axes[0].set_title("theta (the paper's angle) and pitch through the maneuver")
    axes[0].grid(True, alpha=0.3)
    # Under the figure, not in the angle panel (where it would hide the numbered marks) nor
    # beside it (where it would take the width of every panel).
    angle_handles = [h for h in axes[0].get_lines() if not h.get_label().startswith("_")]
    fig.legend(handles=angle_handles + phases, loc="outside lower center", ncol=2, fontsize=8,
               title=f"angles (each log's line style is its style in every panel); shaded: phases of "
                     f"{names_[0]} ({segs[0].method})", title_fontsize=8)
    for a in axes[:-1]:
        a.set_xlabel("")
    axes[-1].set_xlabel(TIME_LABEL + (f"; impact of {names_[0]} at {t_ref:.3f} s" if t_ref is not None else ""))
    if t_ref is not None and not full:
        # The window cuts a long flight log to its maneuver; a simulated trial (a --sim or a
        # recording given as a file) is short and shown whole, so every file is seen to its end.
        whole = [i >= len(logs) or log.source == "sim" for i, (log, _) in enumerate(entries)]
        spans = [(log.time_span_s()[0] + sh, log.time_span_s()[1] + sh) for (log, _), sh in zip(entries, shifts)]
        lo = min(a if w else max(a, t_ref - WINDOW_S[0]) for (a, _), w in zip(spans, whole))
        hi = max(b if w else min(b, t_ref + WINDOW_S[1]) for (_, b), w in zip(spans, whole))
        axes[-1].set_xlim(lo, hi)
        _autoscale_y(axes)
    clip_angle_axis(axes[0])
    for a in axes[1:3]:
        legend_headroom(a)  # the motors' panel keeps its own, above full scale
    # Wrapped inside the figure's width: one line per about 110 characters, never clipped.
    title = "; ".join(f"{name}: {outcome_text(sg)}" for (_, name), sg in zip(entries, segs))
    fig.suptitle("\n".join(textwrap.wrap(title, 110)), fontsize=10)
    return fig


def _autoscale_y(axes: Sequence[Axes]) -> None:
    """y limits from the data inside the x window only."""
    for a in axes:
        lo_x, hi_x = a.get_xlim()
        ys = []
        for line in a.get_lines():
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            inside = (x >= lo_x) & (x <= hi_x) & np.isfinite(y)
            if inside.any():
                ys.append((y[inside].min(), y[inside].max()))
        if ys and a.get_ylim() != (-0.05, 1.35):
            lo, hi = min(v[0] for v in ys), max(v[1] for v in ys)
            pad = 0.08 * (hi - lo) if hi > lo else 1.0
            a.set_ylim(lo - pad, hi + pad)


def save_figure(fig: Figure, out: str | Path) -> Path:
    p = Path(out)
    if p.suffix.lower() not in FORMATS:
        raise UsageError(f"{p}: output must end in {' or '.join(FORMATS)} (got {p.suffix or 'no extension'!r})")
    try:
        make_parent(p)
        with writing(p):
            fig.savefig(p, dpi=120)
    finally:
        plt.close(fig)
    return p
