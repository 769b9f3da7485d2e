"""Draw the vehicle on a matplotlib Axes: the wall at its inclination, the body box, the leg chain,
the magnet foot (filled while held, hollow when free), the rotors with thrust arrows scaled to force.

Every function takes an `Axes` and returns its artists, and takes plain coordinates, so a notebook
can draw any pose. `ChainArtist` makes the artists once and moves them (`update`), which is what
the animation does per frame; `pose_strip` is the Fig. 7-style sequence of key moments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from host_tools.plots.track import Geometry, Track, key_moments  # noqa: E402

#: Thrust arrow length per newton [m/N]: a rotor pair at full thrust (2 x 0.16 N by Foerster's
#: fit, host_tools.thrust) draws 9.6 cm, about the airframe's 92 mm motor-to-motor span, so the
#: arrow reads against the vehicle.
ARROW_M_PER_N = 0.3
#: Side of the square view around the foot's contact point [m]: the chain (about 30 cm from the
#: body to the foot) hanging below its foot fits with a margin.
VIEW_M = 0.55
WALL_COLOR = "#555555"
BODY_COLOR = "#2b6cb0"
LEG_COLOR = "#222222"
HELD_COLOR = "#c53030"
#: The foot of a track whose log does not say whether it holds.
UNLOGGED_COLOR = "#bbbbbb"
THRUST_COLOR = "#dd6b20"
ROTOR_COLOR = "#1a202c"


def wall_dirs(alpha_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, n): the wall's up direction and its outward normal (the plant's convention)."""
    return (np.array([math.sin(alpha_rad), math.cos(alpha_rad)]),
            np.array([-math.cos(alpha_rad), math.sin(alpha_rad)]))


@dataclass
class WallArtist:
    """The wall line through the origin with hatching on its solid side, drawn over [-half, half]
    around the point of the wall nearest `center` (moved per frame by the animation)."""

    ax: Axes
    alpha_rad: float
    half_m: float = VIEW_M

    def __post_init__(self) -> None:
        self.line = self.ax.plot([], [], color=WALL_COLOR, lw=2.5, zorder=1)[0]
        self.hatch = LineCollection([], colors=WALL_COLOR, linewidths=0.8, zorder=1)
        self.ax.add_collection(self.hatch)

    @property
    def artists(self) -> list:
        return [self.line, self.hatch]

    def update(self, center_m: Sequence[float]) -> list:
        t, n = wall_dirs(self.alpha_rad)
        s0 = float(np.asarray(center_m, dtype=float) @ t)
        a, b = (s0 - self.half_m) * t, (s0 + self.half_m) * t
        self.line.set_data([a[0], b[0]], [a[1], b[1]])
        ticks = np.arange(math.floor((s0 - self.half_m) / 0.03), math.ceil((s0 + self.half_m) / 0.03)) * 0.03
        self.hatch.set_segments([[s * t, s * t - 0.025 * n - 0.015 * t] for s in ticks])
        return self.artists


def draw_wall(ax: Axes, alpha_rad: float, center_m: Sequence[float] = (0.0, 0.0), half_m: float = VIEW_M) -> list:
    """The wall at its inclination around center_m; returns its artists."""
    return WallArtist(ax, alpha_rad, half_m).update(center_m)


def _body_outline(geom: Geometry, com: np.ndarray, pitch: float) -> np.ndarray:
    c, s = math.cos(pitch), math.sin(pitch)
    pts = np.array(geom.body_corners_m + (geom.body_corners_m[0],))
    return com + pts @ np.array([[c, s], [-s, c]])


@dataclass
class ChainArtist:
    """The vehicle's artists on one Axes, created once and moved by `update`."""

    ax: Axes
    geometry: Geometry
    alpha: float = 1.0

    def __post_init__(self) -> None:
        ax, a = self.ax, self.alpha
        self.body = ax.plot([], [], color=BODY_COLOR, lw=2.0, alpha=a, zorder=4)[0]
        self.body_fill = ax.fill([0, 0, 0], [0, 0, 0], color=BODY_COLOR, alpha=0.25 * a, zorder=3)[0]
        self.leg = ax.plot([], [], color=LEG_COLOR, lw=1.6, marker="o", ms=2.5, alpha=a, zorder=4)[0]
        self.foot = ax.plot([], [], ls="none", marker="s", ms=6, mew=1.5, alpha=a, zorder=5)[0]
        self.rotors = ax.plot([], [], color=ROTOR_COLOR, lw=3.0, solid_capstyle="butt", alpha=a, zorder=4)[0]
        self.com = ax.plot([], [], ls="none", marker="o", ms=3.5, color="k", alpha=a, zorder=5)[0]
        self.thrust = ax.quiver([0, 0], [0, 0], [0, 0], [0, 0], angles="xy", scale_units="xy", scale=1.0,
                                color=THRUST_COLOR, width=0.012, headwidth=3.5, headlength=4.0,
                                alpha=a, zorder=6)

    @property
    def artists(self) -> list:
        return [self.body, self.body_fill, self.leg, self.foot, self.rotors, self.com, self.thrust]

    def update(self, com_m: Sequence[float], pitch_rad: float, legs_m: np.ndarray, held: bool | None,
               thrust_N: Sequence[float] | None = None) -> list:
        """Move to one pose: CoM [m], pitch [rad], leg points (k, 2) [m] from the mount to the foot
        tip, the foot held or free (None: not logged, drawn grey), (front, rear) pair thrust [N]
        (None: no arrows)."""
        com = np.asarray(com_m, dtype=float)
        outline = _body_outline(self.geometry, com, pitch_rad)
        self.body.set_data(outline[:, 0], outline[:, 1])
        self.body_fill.set_xy(outline)
        legs = np.asarray(legs_m, dtype=float)
        self.leg.set_data(legs[:, 0], legs[:, 1])
        self.foot.set_data([legs[-1, 0]], [legs[-1, 1]])
        self.foot.set_markerfacecolor(UNLOGGED_COLOR if held is None else HELD_COLOR if held else "white")
        self.foot.set_markeredgecolor(UNLOGGED_COLOR if held is None else HELD_COLOR if held else LEG_COLOR)
        c, s = math.cos(pitch_rad), math.sin(pitch_rad)
        xb, zb = np.array([c, s]), np.array([-s, c])
        top = max(z for _, z in self.geometry.body_corners_m)
        half_disc = self.geometry.rotor_disc_m / 2.0
        base = np.array([com + x * xb + top * zb for x in self.geometry.rotor_x_m])
        discs = np.full((6, 2), np.nan)
        for i, p in enumerate(base):
            discs[3 * i] = p - half_disc * xb
            discs[3 * i + 1] = p + half_disc * xb
        self.rotors.set_data(discs[:, 0], discs[:, 1])
        f = np.zeros(2) if thrust_N is None else np.asarray(thrust_N, dtype=float)
        self.thrust.set_offsets(base)
        vec = np.outer(f * ARROW_M_PER_N, zb)
        self.thrust.set_UVC(vec[:, 0], vec[:, 1])
        self.com.set_data([com[0]], [com[1]])
        return self.artists

    def show(self, tr: Track, k: int) -> list:
        """Move to sample k of a track."""
        # A flight log's track assumes the foot's hold from its phases: never drawn as if logged.
        held = bool(tr.held[k]) if tr.kind == "chain" else None
        return self.update(tr.com_m[k], float(tr.pitch_rad[k]), tr.legs_m[k], held,
                           tr.thrust_N[k] if tr.thrust_N is not None else None)


def draw_pose(ax: Axes, com_m: Sequence[float], pitch_rad: float, legs_m: np.ndarray, held: bool,
              geometry: Geometry, thrust_N: Sequence[float] | None = None, alpha: float = 1.0) -> list:
    """One pose on ax; returns its artists."""
    return ChainArtist(ax, geometry, alpha).update(com_m, pitch_rad, legs_m, held, thrust_N)


def view_center(tr: Track, k: int, view_m: float = VIEW_M) -> np.ndarray:
    """Centre of the view at sample k: around the contact point, the wall near the right third,
    moved just enough to keep the whole vehicle inside (so the approach is followed in)."""
    t_dir, n = wall_dirs(tr.wall_alpha_rad)
    kc = tr.index(tr.contact_t_s) if tr.contact_t_s is not None else tr.t_s.size - 1
    c = tr.legs_m[kc, -1] + 0.2 * view_m * n
    pts = np.vstack((tr.legs_m[k], tr.com_m[k][None, :]))
    body_r = max(math.hypot(x, z) for x, z in tr.geometry.body_corners_m)
    margin = 0.04 * view_m + body_r
    half = 0.5 * view_m
    for axis in range(2):
        hi, lo = pts[:, axis].max(), pts[:, axis].min()
        if hi > c[axis] + half - margin:
            c[axis] = hi - half + margin
        if lo < c[axis] - half + margin:
            c[axis] = lo + half - margin
    return c


def frame_axes(ax: Axes, center: np.ndarray, view_m: float = VIEW_M) -> None:
    ax.set_xlim(center[0] - view_m / 2, center[0] + view_m / 2)
    ax.set_ylim(center[1] - view_m / 2, center[1] + view_m / 2)
    ax.set_aspect("equal", adjustable="box")


def pose_label(tr: Track, name: str, k: int) -> str:
    t = float(tr.t_s[k])
    return f"{name}\nt = {t:.3f} s, phase {tr.phase_at(t)}\ntheta = {tr.theta_deg[k] % 360.0:.0f} deg"


def pose_strip(tr: Track, title: str | None = None, cols: int = 4) -> tuple[Figure, list[tuple[str, float]]]:
    """The key moments side by side, one panel each at the same scale; returns the figure and the
    moments drawn."""
    moments = key_moments(tr)
    n = len(moments)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.1 * cols, 3.9 * rows), squeeze=False, constrained_layout=True)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    k0 = tr.index(moments[0][1])
    for ax, (name, t) in zip(axes.flat, moments):
        k = tr.index(t)
        center = view_center(tr, k)
        draw_wall(ax, tr.wall_alpha_rad, center)
        ax.plot(tr.com_m[k0 : k + 1, 0], tr.com_m[k0 : k + 1, 1], color="0.6", lw=0.8, ls=":", zorder=2)  # CoM path
        ChainArtist(ax, tr.geometry).show(tr, k)
        frame_axes(ax, center)
        ax.set_title(pose_label(tr, name, k), fontsize=9, loc="left")
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.2)
    axes[0, 0].set_xlabel("X [m]", fontsize=8)
    axes[0, 0].set_ylabel("Z [m]", fontsize=8)
    fig.suptitle(title or _strip_title(tr), fontsize=11)
    return fig, moments


def _strip_title(tr: Track) -> str:
    how = "" if tr.kind == "chain" else f"rigid body about the foot from the logged pitch ({tr.geometry.source}); "
    return (f"{tr.label}: {tr.outcome}, wall {math.degrees(tr.wall_alpha_rad):.0f} deg\n"
            f"{how}foot filled = held; thrust arrows {ARROW_M_PER_N * 100:.0f} cm/N; dotted: CoM path")
