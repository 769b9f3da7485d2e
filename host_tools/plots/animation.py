"""The maneuver as an animation: the `poses` drawing per frame, a time and phase caption and a bar of
the magnet's demand against its capacity; several tracks side by side, aligned at their contact.

GIF through Pillow (a matplotlib dependency), with per-frame delays that keep real time on the GIF's
10 ms clock; MP4 through `ffmpeg` when it is on PATH. `slow` = N plays N times slower than real.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from host_tools.errors import UsageError  # noqa: E402
from host_tools.plots.output import make_parent, writing  # noqa: E402
from host_tools.plots.poses import (  # noqa: E402
    ARROW_M_PER_N, HELD_COLOR, VIEW_M, ChainArtist, WallArtist, frame_axes, view_center, wall_dirs,
)
from host_tools.plots.track import Track  # noqa: E402

FORMATS = (".gif", ".mp4")
FPS = 30
DPI = 100
#: One panel [in]: the square view over the magnet bar.
PANEL_IN = (4.8, 5.6)
SLOW_RANGE = (1.0, 100.0)
#: The bar's scale: up to this multiple of the capacity (a demand beyond it is clipped, in red).
BAR_SPAN = 1.5


def check_output(out: str | Path) -> Path:
    """The output path, or UsageError: a known extension, ffmpeg for MP4 (a missing folder is
    created when the file is written)."""
    p = Path(out)
    ext = p.suffix.lower()
    if ext not in FORMATS:
        raise UsageError(f"{p}: animation output must end in {' or '.join(FORMATS)} (got {ext or 'no extension'!r})")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise UsageError(f"{p}: writing MP4 needs ffmpeg on PATH and there is none (install ffmpeg or write a .gif)")
    return p


def check_slow(slow: float) -> float:
    lo, hi = SLOW_RANGE
    if not (math.isfinite(slow) and lo <= slow <= hi):
        raise UsageError(f"--slow must be in [{lo:g}, {hi:g}] (1 = real speed), got {slow:g}")
    return float(slow)


def _reference(tr: Track, align: bool) -> float:
    return tr.contact_t_s if (align and tr.contact_t_s is not None) else 0.0


def frame_times(tracks: Sequence[Track], fps: float = FPS, slow: float = 1.0, align: bool = True) -> np.ndarray:
    """Times of the frames [s], relative to each track's contact when aligning (several tracks)."""
    refs = [_reference(tr, align) for tr in tracks]
    lo = min(float(tr.t_s[0]) - r for tr, r in zip(tracks, refs))
    hi = max(float(tr.t_s[-1]) - r for tr, r in zip(tracks, refs))
    n = max(1, int(round((hi - lo) * fps * slow)))
    return lo + np.arange(n) / (fps * slow)


#: Phases after which a held foot is a re-catch, not the hold the phase name suggests.
_OFF_PHASES = ("detached", "bounced")


def caption_text(tr: Track, k: int) -> str:
    """The frame's caption: only what the track holds. A simulated chain has the foot's position and
    hold; a flight log has a pitch and the phases, so its caption says the drawing's foot is assumed."""
    rel = f" (contact {tr.t_s[k] - tr.contact_t_s:+.3f} s)" if tr.contact_t_s is not None else ""
    phase = tr.phase_at(float(tr.t_s[k]))
    if tr.kind != "chain":
        return f"t = {tr.t_s[k]:.3f} s{rel}\nphase {phase}, pitch {math.degrees(tr.pitch_rad[k]):.0f} deg, foot not logged"
    if tr.held[k]:
        foot = "foot caught again" if phase in _OFF_PHASES else "foot held"
    else:
        foot = f"foot free, {float(tr.legs_m[k, -1] @ wall_dirs(tr.wall_alpha_rad)[1]) * 100:.0f} cm off the wall"
    return f"t = {tr.t_s[k]:.3f} s{rel}\nphase {phase}, theta {tr.theta_deg[k] % 360.0:.0f} deg, {foot}"


@dataclass
class _Panel:
    tr: Track
    ref_s: float
    chain: ChainArtist
    wall: WallArtist
    ax: Axes
    bar_ax: Axes
    caption: Text
    trail: Line2D
    bar: Rectangle | None
    bar_text: Text | None
    dynamic: list  # the artists that change per frame (drawn over a cached background)

    def show(self, t_rel: float) -> None:
        tr = self.tr
        t = t_rel + self.ref_s
        k = tr.index(t)
        self.chain.show(tr, k)
        lo = tr.index(t - 0.3)
        self.trail.set_data(tr.com_m[lo : k + 1, 0], tr.com_m[lo : k + 1, 1])
        center = view_center(tr, k)
        frame_axes(self.ax, center)
        self.wall.update(center)
        self.caption.set_text(caption_text(tr, k))
        if self.bar is not None and self.bar_text is not None and tr.demand_N is not None and tr.capacity_N:
            d = float(tr.demand_N[k])
            self.bar.set_width(min(d, BAR_SPAN * tr.capacity_N))
            if tr.holds_N is not None:
                # Against what the magnet holds now (the gap and the peel take it below its pull-off).
                holds = float(tr.holds_N[k])
                self.bar.set_color(HELD_COLOR if tr.held[k] and d >= 0.97 * holds else "#3182ce")
                self.bar_text.set_text(f"magnet demand {d:.2f} N, holds {holds:.2f} N (pull-off {tr.capacity_N:.2f} N)")
            else:
                self.bar.set_color(HELD_COLOR if d > tr.capacity_N else "#3182ce")
                self.bar_text.set_text(f"magnet demand {d:.2f} N of {tr.capacity_N:.2f} N")


def animation_figure(tracks: Sequence[Track], align: bool = True) -> tuple[Figure, list[_Panel]]:
    """The figure with one panel per track (view + magnet bar)."""
    n = len(tracks)
    fig = plt.figure(figsize=(PANEL_IN[0] * n, PANEL_IN[1]), dpi=DPI)
    grid = fig.add_gridspec(2, n, height_ratios=(12, 1), left=0.04, right=0.98, bottom=0.06, top=0.84,
                            hspace=0.25, wspace=0.12)
    panels = []
    for i, tr in enumerate(tracks):
        ax = fig.add_subplot(grid[0, i])
        bar_ax = fig.add_subplot(grid[1, i])
        wall = WallArtist(ax, tr.wall_alpha_rad)
        trail = ax.plot([], [], color="0.6", lw=0.8, ls=":", zorder=2)[0]
        chain = ChainArtist(ax, tr.geometry)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{tr.label}: {tr.outcome}", fontsize=11, loc="left", pad=34)
        caption = ax.text(0.0, 1.01, "", transform=ax.transAxes, fontsize=9, va="bottom", ha="left")
        ax.text(0.01, 0.01, f"view {VIEW_M * 100:.0f} cm across", transform=ax.transAxes, fontsize=7,
                ha="left", va="bottom", color="0.4")
        bar_ax.set_yticks([])
        bar, bar_text = None, None
        if tr.demand_N is not None and tr.capacity_N:
            bar = bar_ax.barh([0], [0.0], height=0.8, color="#3182ce")[0]
            bar_ax.axvline(tr.capacity_N, color="k", lw=1.5)
            bar_ax.set_xlim(0.0, BAR_SPAN * tr.capacity_N)
            bar_ax.set_ylim(-0.5, 0.5)
            bar_ax.tick_params(labelsize=7)
            bar_text = bar_ax.text(0.0, 1.15, "", transform=bar_ax.transAxes, fontsize=8, va="bottom")
        else:
            bar_ax.set_xticks([])
            bar_ax.text(0.5, 0.5, "no magnet demand in this log", transform=bar_ax.transAxes, fontsize=8,
                        ha="center", va="center", color="0.4")
        dynamic = [*wall.artists, trail, *chain.artists, caption] + [a for a in (bar, bar_text) if a is not None]
        for a in dynamic:
            a.set_animated(True)
        panels.append(_Panel(tr, _reference(tr, align), chain, wall, ax, bar_ax, caption, trail, bar, bar_text,
                             dynamic))
    return fig, panels


def _subtitle(fig: Figure, slow: float, unlogged_share: float = 0.0) -> None:
    """unlogged_share: the fraction of the panels whose foot is not logged (flight logs)."""
    speed = "real time" if slow == 1.0 else f"{slow:g}x slower than real time"
    foot = ("foot filled = held" if unlogged_share == 0 else "foot grey = not logged" if unlogged_share == 1
            else "foot filled = held, grey = not logged")
    fig.suptitle(f"{foot}; thrust arrows {ARROW_M_PER_N * 100:.0f} cm/N; {speed}", fontsize=9,
                 x=0.02, ha="left", y=0.995)


def _gif_delays_ms(n: int, fps: float) -> list[int]:
    """Per-frame delays on the GIF's 10 ms clock whose running sum stays on real time."""
    edges = np.round(np.arange(n + 1) * 100.0 / fps) * 10.0
    return [int(max(10, d)) for d in np.diff(edges)]


def write_animation(tracks: Sequence[Track], out: str | Path, fps: float = FPS, slow: float = 1.0,
                    align: bool = True) -> tuple[Path, int]:
    """Write the animation (GIF or MP4 by extension); returns (path, frames written)."""
    path = check_output(out)
    slow = check_slow(slow)
    times = frame_times(tracks, fps, slow, align)
    fig, panels = animation_figure(tracks, align)
    _subtitle(fig, slow, sum(tr.kind != "chain" for tr in tracks) / len(tracks))
    try:
        make_parent(path)  # created when missing, as plot, sim and sweep do
        with writing(path):
            if path.suffix.lower() == ".gif":
                _write_gif(fig, panels, times, path, fps)
            else:
                _write_mp4(fig, panels, times, path, fps)
    finally:
        plt.close(fig)
    return path, int(times.size)


class _Renderer:
    """Draws the static parts once, then per frame only the moving artists over that background
    (text rendering of ticks and titles is most of a full draw)."""

    def __init__(self, fig: Figure, panels: list[_Panel]) -> None:
        self.fig, self.panels = fig, panels
        fig.canvas.draw()
        self.background = fig.canvas.copy_from_bbox(fig.bbox)

    def frame(self, t_rel: float) -> np.ndarray:
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        for p in self.panels:
            p.show(t_rel)
            for a in p.dynamic:
                self.fig.draw_artist(a)
        return np.asarray(canvas.buffer_rgba())


def _write_gif(fig: Figure, panels: list[_Panel], times: np.ndarray, path: Path, fps: float) -> None:
    from PIL import Image

    frames = []
    render = _Renderer(fig, panels)
    for t in times:
        buf = render.frame(float(t))
        img = Image.frombuffer("RGBA", (buf.shape[1], buf.shape[0]), buf, "raw", "RGBA", 0, 1).convert("RGB")
        # A palette per frame: colours come and go (the held foot, the thrust, the bar over capacity).
        frames.append(img.quantize(colors=64, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=_gif_delays_ms(len(frames), fps),
                   loop=0, optimize=False)


def _write_mp4(fig: Figure, panels: list[_Panel], times: np.ndarray, path: Path, fps: float) -> None:
    w, h = fig.canvas.get_width_height()
    cmd = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{w}x{h}",
           "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", str(path)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdin is not None
    render = _Renderer(fig, panels)
    try:
        for t in times:
            proc.stdin.write(render.frame(float(t)).tobytes())
    except BrokenPipeError:
        pass
    finally:
        proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace").strip() if proc.stderr else ""
        rc = proc.wait()
    if rc != 0:
        raise UsageError(f"{path}: ffmpeg failed ({rc}): {err.splitlines()[-1] if err else 'no message'}")
