"""Plots of a sweep: success against speed, the maximum perch speed per case, failure modes by speed."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from host_tools.names import OUTCOMES
from host_tools.plots.flight import censor_handles, plot_success_vs_speed  # its import selects the Agg backend
from sim_harness.studies.envelope import CASE_FIELDS, CaseEnvelope, case_envelopes, failure_modes

ERROR_OUTCOME = "error"  # sim_harness.studies.specs.ERROR_OUTCOME; importing specs would compile the core

# Sec. V of the paper: the fastest normal speed perched in the experiments [m/s].
PAPER_MAX_SPEED_MPS: Mapping[tuple[str, float], float] = {
    ("flip", 0.0): 1.6, ("flip-and-flap", 0.0): 3.4,
    ("flip", -30.0): 1.4, ("flip-and-flap", -30.0): 2.8,
}
#: Issue 21's target bands for the model's maximum perch speed [m/s]: the experiments' limits with
#: their spread (Sec. V's "approximately", 12-15 of 20 trials). Drawn beside each case; never a
#: constant's target (docs/model.md, "Against the experiments").
TARGET_BAND_MPS: Mapping[tuple[str, float], tuple[float, float]] = {
    ("flip", 0.0): (1.2, 2.0), ("flip-and-flap", 0.0): (2.9, 3.9),
    ("flip", -30.0): (1.0, 1.8), ("flip-and-flap", -30.0): (2.3, 3.3),
}
_COLOR_OF: Mapping[str, str] = {
    "perched": "tab:green", "detached": "tab:orange", "over_rotated": "tab:red", "bounced": "tab:purple",
    "diverged": "tab:gray", "timed_out": "tab:brown", "not_triggered": "tab:olive", "slid": "tab:pink",
    ERROR_OUTCOME: "black",
}
_FALLBACK_COLORS = ("tab:cyan", "tab:blue", "0.6")
# Every outcome a trial can have (host_tools.names.OUTCOMES, their one home) gets a colour, so
# failure_modes.png never drops a bar; a name added there later takes a fallback colour.
OUTCOME_COLORS: Mapping[str, str] = {
    name: _COLOR_OF.get(name, _FALLBACK_COLORS[i % len(_FALLBACK_COLORS)])
    for i, name in enumerate((*OUTCOMES, ERROR_OUTCOME))
}


def _outcome_color(name: str) -> str:
    return OUTCOME_COLORS.get(name, _FALLBACK_COLORS[-1])


def case_label(case: tuple, varying: Sequence[str] = ("strategy", "wall_alpha_deg")) -> str:
    d = dict(zip(CASE_FIELDS, case))
    parts = []
    for k in varying:
        v = d[k]
        if k == "wall_alpha_deg":
            parts.append(f"wall {v:g}°")
        elif k == "strategy":
            parts.append(str(v))
        elif k == "impact_acc_g":
            parts.append(f"thr {'default' if v is None else f'{v:g} g'}")
        elif k == "leg_stiffness_scale":
            parts.append(f"leg x{v:g}")
        else:
            parts.append(f"{k} {v:g}")
    return ", ".join(parts)


def _varying(cases: Sequence[tuple], exclude: Sequence[str] = ()) -> list[str]:
    out = []
    for i, k in enumerate(CASE_FIELDS):
        if k in exclude or k == "model":
            continue
        if len({c[i] for c in cases}) > 1 or k == "strategy":
            out.append(k)
    return out


def _bins(speeds: Sequence[float]) -> np.ndarray:
    """Bin edges halfway between the grid's nominal speeds."""
    s = np.unique(np.asarray(speeds, dtype=np.float64))
    if s.size == 1:
        return np.array([s[0] - 0.25, s[0] + 0.25])
    mid = 0.5 * (s[1:] + s[:-1])
    return np.concatenate([[s[0] - (mid[0] - s[0])], mid, [s[-1] + (s[-1] - mid[-1])]])


def plot_success(fig: Any, rows: Sequence[Mapping[str, Any]]) -> None:
    """One panel per wall angle; a curve with Wilson intervals per strategy and gain set."""
    walls = sorted({r["wall_alpha_deg"] for r in rows}, reverse=True)
    cases = sorted({tuple(r[k] for k in CASE_FIELDS) for r in rows}, key=str)
    varying = _varying(cases, exclude=("wall_alpha_deg",))
    bins = _bins([r["v_nominal_mps"] for r in rows])
    axes = fig.subplots(1, len(walls), sharey=True, squeeze=False)[0]
    for ax, wall in zip(axes, walls):
        for case in cases:
            if case[CASE_FIELDS.index("wall_alpha_deg")] != wall:
                continue
            mine = [r for r in rows if tuple(r[k] for k in CASE_FIELDS) == case]
            plot_success_vs_speed(ax, np.array([r["v_nominal_mps"] for r in mine]),
                                  np.array([r["outcome"] == "perched" for r in mine]),
                                  label=case_label(case, varying), bins=bins, show_trials=False)
        ax.set_title(f"wall α = {wall:g}°")
        ax.set_xlabel("nominal impact speed [m/s]")
        ax.set_ylabel("")
    axes[0].set_ylabel("perched fraction (perched / trials)")
    fig.suptitle("Perch success against impact speed")


#: Censored results without a speed, and how the plot names them (envelope.SpeedLimit.censored).
NO_SPEED = {"never": "not reached", "nolimit": "no fall", "nofit": "no fit"}


def plot_max_speed(ax: Any, envelopes: Sequence[CaseEnvelope], target: float = 0.9) -> None:
    """The estimated maximum perch speed per case with its bootstrap interval, beside the paper's."""
    cases = [e.case for e in envelopes]
    varying = _varying(cases)
    order = sorted(range(len(envelopes)), key=lambda i: (-cases[i][2], str(cases[i][1]), str(cases[i])))
    x = np.arange(len(order))
    levels = ((target, "o", "tab:blue", -0.08), (0.5, "s", "tab:cyan", 0.08))
    # x in data, y in axes fraction: a result with no speed is marked along the bottom.
    bottom = ax.get_xaxis_transform()
    shown_paper, shown_none, shown_band = False, False, False
    for xi, i in zip(x, order):
        e = envelopes[i]
        for t, marker, color, dx in levels:
            m = e.max_speed.get(t)
            if m is None:
                continue
            if m.censored in NO_SPEED:  # no limit to draw: said along the bottom, the success plot has the rates
                ax.plot([xi + dx], [0.03], "x", color=color, transform=bottom, clip_on=False)
                ax.text(xi + dx, 0.06, NO_SPEED[m.censored], transform=bottom, rotation=90, fontsize="x-small",
                        ha="center", va="bottom", color=color)
                shown_none = True
                continue
            lo, hi = ((0.0, 0.0) if m.censored else  # a censored bound has no interval
                      (m.estimate_mps - m.ci_lo_mps, m.ci_hi_mps - m.estimate_mps))
            mk = {"above": "^", "below": "v"}.get(m.censored, marker)
            ax.errorbar([xi + dx], [m.estimate_mps], yerr=[[max(lo, 0)], [max(hi, 0)]], fmt=mk, color=color,
                        capsize=4)
        key = (e.case[1], float(e.case[2]))
        if key in PAPER_MAX_SPEED_MPS:
            ax.plot([xi], [PAPER_MAX_SPEED_MPS[key]], "*", color="tab:red", markersize=12)
            shown_paper = True
        if key in TARGET_BAND_MPS:
            lo, hi = TARGET_BAND_MPS[key]
            ax.plot([xi + 0.22, xi + 0.22], [lo, hi], "-", color="tab:red", alpha=0.35, linewidth=6,
                    solid_capstyle="butt")
            shown_band = True
    # Legend entries drawn as proxies: each shows the marker its points use, whichever case came first.
    handles = [Line2D([], [], ls="none", marker=mk, color=c, label=f"model, P(perch) = {t:.0%}")
               for t, mk, c, _ in levels]
    handles += censor_handles()
    if shown_none:
        handles.append(Line2D([], [], ls="none", marker="x", color="0.3",
                              label="x no speed: not reached, no fall or no fit (see the success plot)"))
    if shown_band:
        handles.append(Line2D([], [], color="tab:red", alpha=0.35, linewidth=6, label="target band around the experiments"))
    if shown_paper:
        handles.append(Line2D([], [], ls="none", marker="*", color="tab:red", markersize=12,
                              label="paper, experiments (Sec. V)"))
    ax.set_xticks(x)
    ax.set_xticklabels([case_label(cases[i], varying) for i in order], rotation=20, ha="right", fontsize="small")
    ax.set_ylabel("maximum perch speed [m/s]")
    ax.set_title("Maximum perch speed (logistic fit, 95 % bootstrap interval)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(handles=handles, fontsize="small")


def plot_failure_modes(fig: Any, envelopes: Sequence[CaseEnvelope]) -> None:
    """Outcome fractions stacked by nominal speed, one panel per case."""
    cases = [e.case for e in envelopes]
    varying = _varying(cases)
    n = len(envelopes)
    cols = min(n, 2)
    rows_n = (n + cols - 1) // cols
    axes = fig.subplots(rows_n, cols, squeeze=False, sharex=True, sharey=True).ravel()
    for ax, e in zip(axes, envelopes):
        speeds, fractions = failure_modes(e.points)
        bottom = np.zeros(len(speeds))
        width = 0.8 * (min(np.diff(speeds)) if len(speeds) > 1 else 0.5)
        # known outcomes in their order, then any other name the table holds: every trial is drawn
        known = [k for k in OUTCOME_COLORS if k in fractions]
        ordered = OrderedDict((k, fractions[k]) for k in (*known, *sorted(set(fractions) - set(known))))
        for name, frac in ordered.items():
            ax.bar(speeds, frac, width=width, bottom=bottom, color=_outcome_color(name), label=name)
            bottom += np.asarray(frac)
        ax.set_title(case_label(e.case, varying), fontsize="medium")
        ax.set_xlabel("nominal impact speed [m/s]")
        ax.set_ylabel("fraction of trials")
        ax.set_ylim(0, 1)
    for ax in axes[n:]:
        ax.set_visible(False)
    handles = {}
    for ax in axes[:n]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles.keys()), loc="outside right upper", fontsize="small")
    fig.suptitle("Outcomes by impact speed")


def write_sweep_plots(rows: Sequence[Mapping[str, Any]], out_dir: Path, formats: Sequence[str] = ("png",),
                      seed: int = 0, target: float = 0.9) -> list[Path]:
    """success_vs_speed, max_perch_speed and failure_modes in each format; returns the files."""
    envelopes = case_envelopes(rows, targets=(target, 0.5), seed=seed)
    written: list[Path] = []
    figs = []
    f1 = plt.figure(figsize=(5.5 * len({r["wall_alpha_deg"] for r in rows}), 4.2), layout="constrained")
    plot_success(f1, rows)
    figs.append(("success_vs_speed", f1))
    f2 = plt.figure(figsize=(max(6.0, 1.6 * len(envelopes)), 4.5), layout="constrained")
    plot_max_speed(f2.add_subplot(), envelopes, target)
    figs.append(("max_perch_speed", f2))
    n = len(envelopes)
    f3 = plt.figure(figsize=(11, 3.4 * ((n + 1) // 2)), layout="constrained")
    plot_failure_modes(f3, envelopes)
    figs.append(("failure_modes", f3))
    for name, fig in figs:
        for fmt in formats:
            path = out_dir / f"{name}.{fmt}"
            fig.savefig(path, dpi=120)
            written.append(path)
        plt.close(fig)
    return written
