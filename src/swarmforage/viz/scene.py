"""Drawing one moment of a run: arena, nest, targets, robots, signals, clock.

Every function takes plain data (arrays in m and rad) and a matplotlib ``Axes`` and returns
the artists it made, so a caller can move them later (:class:`Scene` does this for
animations). :func:`make_axes` gives a headless ``Figure`` + ``FigureCanvasAgg`` axes,
without pyplot.

Colour legend
-------------
=============  ============  ====================================================
item           colour        drawn as
=============  ============  ====================================================
searching      blue          robot disc (radius to scale) with a white heading tick
acquiring      orange        robot disc
homing         purple        robot disc
avoiding       grey          robot disc
picking        gold          robot disc
parked         cyan          robot disc (standing still for good, e.g. a route done)
repulsion      red           faint ring of 2.2 robot radii around a broadcasting robot
attraction     green         faint ring around a broadcasting robot
target         dark brown    filled dot (still in the arena)
picked target  light grey    hollow dot (already picked; kept to show the layout)
walls, nest    black, grey   square outline at ±L/2, solid disc at (0, 0)
scale bar      black         bar of :func:`scale_bar_length` m below the arena
caption        dark grey     world · controller · gains · comm · vision · seed
=============  ============  ====================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection, PathCollection
from matplotlib.colors import to_rgba_array
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from matplotlib.text import Text

from ..modes import SIGNAL_NAMES, STATE_NAMES

__all__ = [
    "STATE_COLOURS",
    "SIGNAL_COLOURS",
    "TARGET_COLOUR",
    "PICKED_COLOUR",
    "RING_FACTOR",
    "RobotArtists",
    "TargetArtists",
    "Scene",
    "make_axes",
    "draw_arena",
    "draw_targets",
    "draw_robots",
    "update_robots",
    "update_targets",
    "draw_status",
    "status_text",
    "draw_legend",
    "caption_parts",
    "caption_text",
    "draw_caption",
    "scale_bar_length",
    "draw_scale_bar",
    "draw_frame",
]

#: Robot disc colour per state, in the order of :data:`swarmforage.result.STATE_NAMES`.
STATE_COLOURS: dict[str, str] = {
    "searching": "#1f77b4",
    "acquiring": "#ff7f0e",
    "homing": "#9467bd",
    "avoiding": "#7f7f7f",
    "picking": "#e6ab02",
    "parked": "#17becf",
}
#: Ring colour per broadcast signal, in the order of :data:`swarmforage.result.SIGNAL_NAMES`.
SIGNAL_COLOURS: dict[str, str] = {"repulsion": "#d62728", "attraction": "#2ca02c"}
TARGET_COLOUR = "#5a3d1e"
PICKED_COLOUR = "#c8c8c8"
WALL_COLOUR = "black"
NEST_COLOUR = "#555555"
#: Broadcast ring radius in robot radii.
RING_FACTOR = 2.2
_RING_ALPHA = 0.6
_TARGET_SIZE = 6.0  # points², scatter marker area of a target

# Lookup tables indexed by the recording's codes, so a frame's colours are one fancy-index.
_FALLBACK = ("#8c564b", "#e377c2", "#bcbd22", "#393b79", "#637939")  # for states added later without a colour
_STATE_RGBA = to_rgba_array([STATE_COLOURS.get(s, _FALLBACK[k % len(_FALLBACK)])
                             for k, s in enumerate(STATE_NAMES)])  # (S, 4), row = state code
_RING_RGBA = np.vstack([[0.0, 0.0, 0.0, 0.0],  # code 0: silent, invisible ring
                        to_rgba_array([SIGNAL_COLOURS[s] for s in SIGNAL_NAMES], alpha=_RING_ALPHA)])  # (3, 4)


@dataclass(frozen=True)
class RobotArtists:
    """The three collections that draw ``n`` robots (update them with :func:`update_robots`)."""

    discs: EllipseCollection  # bodies, offsets (n, 2) m
    ticks: LineCollection  # heading ticks, centre -> rim
    rings: EllipseCollection  # broadcast rings, transparent for silent robots
    radius: float  # m, drawn radius (robot radius × scale)

    @property
    def artists(self) -> list:
        return [self.rings, self.discs, self.ticks]


@dataclass(frozen=True)
class TargetArtists:
    """Remaining targets (filled) and picked targets (hollow), two scatter collections."""

    remaining: PathCollection  # offsets (T_left, 2) m
    picked: PathCollection  # offsets (T_picked, 2) m

    @property
    def artists(self) -> list:
        return [self.picked, self.remaining]


# --------------------------------------------------------------------------- axes
def make_axes(size_px: int = 800, dpi: float = 100.0, frame: tuple[float, float, float, float] = (0.03, 0.065, 0.94, 0.825),
              height_px: int | None = None) -> Axes:
    """A fresh figure of ``size_px`` × ``height_px`` pixels (Agg canvas, no pyplot) with one axes.

    Parameters
    ----------
    size_px : width of the image in pixels (and its height unless ``height_px`` is given).
    dpi : dots per inch (fonts are sized in points, so this sets their pixel size).
    frame : the axes rectangle ``(left, bottom, width, height)`` in figure fractions; the
        default leaves a strip at the top for the clock and the legend, and one at the
        bottom for the caption.
    height_px : height of the image in pixels (default ``size_px``).
    """
    height_px = size_px if height_px is None else height_px
    fig = Figure(figsize=(size_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig.add_axes(frame)


def _arena_limits(ax: Axes, arena_side: float) -> None:
    half = arena_side / 2.0
    pad = 0.02 * arena_side
    ax.set_xlim(-half - pad, half + pad)
    ax.set_ylim(-half - pad, half + pad)
    ax.set_aspect("equal")


# --------------------------------------------------------------------------- static parts
def draw_arena(ax: Axes, arena_side: float, nest_radius: float = 0.45, axis: bool = False) -> tuple[Rectangle, Circle]:
    """Walls (square of side ``arena_side`` m centred on the origin) and the nest disc (``nest_radius`` m).

    Sets equal aspect and limits just outside the walls. ``axis=False`` hides the ticks.
    Returns ``(walls, nest)``.
    """
    half = arena_side / 2.0
    walls = Rectangle((-half, -half), arena_side, arena_side, fill=False, edgecolor=WALL_COLOUR, linewidth=1.5,
                      zorder=1, label="walls")
    nest = Circle((0.0, 0.0), nest_radius, facecolor=NEST_COLOUR, edgecolor="none", zorder=2, label="nest")
    ax.add_patch(walls)
    ax.add_patch(nest)
    _arena_limits(ax, arena_side)
    if not axis:
        ax.set_axis_off()
    return walls, nest


def draw_targets(ax: Axes, targets: np.ndarray, picked: np.ndarray | None = None, animated: bool = False) -> TargetArtists:
    """Targets ``(T, 2)`` m: filled where ``picked`` (``(T,)`` bool, default none) is false, hollow where true.

    The two collections carry the labels ``"targets"`` and ``"picked targets"``.
    """
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    picked = np.zeros(len(targets), bool) if picked is None else np.asarray(picked, bool)
    remaining = ax.scatter(targets[~picked, 0], targets[~picked, 1], s=_TARGET_SIZE, c=TARGET_COLOUR,
                           linewidths=0, zorder=3, label="targets", animated=animated)
    done = ax.scatter(targets[picked, 0], targets[picked, 1], s=_TARGET_SIZE, facecolors="none",
                      edgecolors=PICKED_COLOUR, linewidths=0.6, zorder=2.5, label="picked targets", animated=animated)
    return TargetArtists(remaining, done)


def update_targets(artists: TargetArtists, targets: np.ndarray, picked: np.ndarray) -> None:
    """Move targets between the filled and hollow collections for a new ``picked`` ``(T,)`` mask."""
    picked = np.asarray(picked, bool)
    artists.remaining.set_offsets(targets[~picked].reshape(-1, 2))
    artists.picked.set_offsets(targets[picked].reshape(-1, 2))


def _tick_segments(pos: np.ndarray, heading: np.ndarray, radius: float) -> np.ndarray:
    """(n, 2, 2) segments from 0.1 r behind the centre to the rim along the heading."""
    d = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    return np.stack([pos - 0.1 * radius * d, pos + radius * d], axis=1)


def draw_robots(ax: Axes, pos: np.ndarray, heading: np.ndarray, state: np.ndarray | None = None,
                broadcast: np.ndarray | None = None, robot_radius: float = 0.25, scale: float = 1.0,
                animated: bool = False) -> RobotArtists:
    """Robots as oriented discs: a disc coloured by state, a heading tick, a ring if broadcasting.

    Parameters
    ----------
    pos : (n, 2) m, centres.
    heading : (n,) rad, yaw (the tick points this way).
    state : (n,) codes of ``STATE_NAMES`` (default all searching).
    broadcast : (n,) 0 silent, 1 repulsion, 2 attraction (default all silent).
    robot_radius : m, true body radius.
    scale : drawn radius / true radius (> 1 enlarges robots that would be too small to see).
    animated : mark the artists animated (left out of ``canvas.draw()``, for blitting).
    """
    pos = np.asarray(pos, dtype=float).reshape(-1, 2)
    n = len(pos)
    r = float(robot_radius) * float(scale)
    d = np.full(n, 2.0 * r)
    rings = EllipseCollection(d * RING_FACTOR, d * RING_FACTOR, np.zeros(n), units="xy", offsets=pos,
                              offset_transform=ax.transData, facecolors="none", edgecolors=_RING_RGBA[np.zeros(n, int)],
                              linewidths=1.0, zorder=4, animated=animated, label="broadcast rings")
    discs = EllipseCollection(d, d, np.zeros(n), units="xy", offsets=pos, offset_transform=ax.transData,
                              facecolors=_STATE_RGBA[np.zeros(n, int)], edgecolors="none", zorder=5,
                              animated=animated, label="robots")
    # a (n, 2, 2) array is n segments; matplotlib's hints accept only a Sequence of them
    ticks = LineCollection(_tick_segments(pos, np.asarray(heading, float).reshape(n), r),  # type: ignore[arg-type]
                           colors="white",
                           linewidths=max(0.6, min(1.5, 0.8 * scale)), zorder=6, animated=animated, label="headings")
    for a in (rings, discs, ticks):
        ax.add_collection(a, autolim=False)
    out = RobotArtists(discs, ticks, rings, r)
    update_robots(out, pos, heading, state, broadcast)
    return out


def update_robots(artists: RobotArtists, pos: np.ndarray, heading: np.ndarray, state: np.ndarray | None = None,
                  broadcast: np.ndarray | None = None) -> None:
    """Move robots drawn by :func:`draw_robots` to new ``pos`` (n, 2) m, ``heading`` (n,) rad, codes."""
    pos = np.asarray(pos, dtype=float).reshape(-1, 2)
    n = len(pos)
    state = np.zeros(n, np.int64) if state is None else np.asarray(state, np.int64)
    broadcast = np.zeros(n, np.int64) if broadcast is None else np.asarray(broadcast, np.int64)
    artists.discs.set_offsets(pos)
    artists.discs.set_facecolor(_STATE_RGBA[state])
    artists.rings.set_offsets(pos)
    artists.rings.set_edgecolor(_RING_RGBA[broadcast])
    artists.ticks.set_segments(_tick_segments(pos, np.asarray(heading, float).reshape(n),  # type: ignore[arg-type]
                                              artists.radius))  # (n, 2, 2): n segments, as above


def status_text(time_s: float, picked: int, total: int) -> tuple[str, str]:
    """Clock and counter strings: ``("t = 1:23.5  (83.5 s)", "picked 37 / 200")``."""
    m, s = divmod(max(0.0, float(time_s)), 60.0)
    return f"t = {int(m)}:{s:04.1f}  ({time_s:.1f} s)", f"picked {int(picked)} / {int(total)}"


def draw_status(ax: Axes, time_s: float, picked: int, total: int, note: str = "", animated: bool = False) -> tuple[Text, Text]:
    """Simulated clock (top left) and picked counter (top right), above the axes.

    ``note`` is appended to the clock in grey (e.g. that robots are drawn enlarged).
    Returns ``(clock, counter)``.
    """
    clock_s, count_s = status_text(time_s, picked, total)
    kw: dict[str, Any] = dict(transform=ax.transAxes, va="bottom", fontsize=12, family="monospace", clip_on=False,
                              animated=animated)
    clock = ax.text(0.0, 1.075, clock_s, ha="left", **kw)
    counter = ax.text(1.0, 1.075, count_s, ha="right", **kw)
    if note:
        ax.text(0.5, 1.075, note, ha="center", va="bottom", fontsize=9, color="#777777", transform=ax.transAxes,
                clip_on=False)
    return clock, counter


def draw_legend(ax: Axes, signals: bool = True, ncol: int | None = None):
    """Legend entries in two rows above the axes: the states, (``signals``) the two rings, and the targets."""
    handles = [Line2D([], [], ls="", marker="o", ms=8, mfc=c, mec="none", label=s)
               for s, c in zip(STATE_NAMES, _STATE_RGBA)]
    if signals:
        handles += [Line2D([], [], ls="", marker="o", ms=10, mfc="none", mec=c, alpha=_RING_ALPHA, label=s)
                    for s, c in SIGNAL_COLOURS.items()]
    handles += [Line2D([], [], ls="", marker="o", ms=3, mfc=TARGET_COLOUR, mec="none", label="target"),
                Line2D([], [], ls="", marker="o", ms=3, mfc="none", mec=PICKED_COLOUR, label="picked")]
    return ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=ncol or -(-len(handles) // 2),
                     frameon=False, fontsize=8, handletextpad=0.1, columnspacing=1.0, borderaxespad=0.1,
                     labelspacing=0.3)


# --------------------------------------------------------------------------- caption and scale bar
def caption_parts(config, seed: int) -> dict[str, str]:
    """What a picture of a run names: world, controller, gains, comm, vision and seed, as short strings.

    Gains and comm are ``"–"`` for controllers that neither broadcast nor listen (Random
    Walk, route following): the configuration still holds them, but they do not act. Vision is
    ``"perfect"`` for the chain P_s2s = P_u2s = 1, else its preset name or the two
    probabilities, then the update rate and (when narrower than 360°) the field of view.
    A part the configuration does not have is left out, so a caption never fails a picture.
    """
    parts: dict[str, str] = {}
    for key, get in (("world", lambda c: c.world.name), ("controller", lambda c: c.controller.kind)):
        try:
            parts[key] = str(get(config))
        except AttributeError:
            pass
    listens = parts.get("controller") == "repatt"
    for key, get in (("gains", lambda c: c.controller.gains), ("comm", lambda c: c.comm.notation)):
        try:
            parts[key] = str(get(config)) if listens else "\u2013"
        except AttributeError:
            pass
    try:
        v = config.vision
        chain = ("perfect" if v.p_s2s == 1.0 and v.p_u2s == 1.0 else
                 v.preset or f"P_s2s {v.p_s2s:g}, P_u2s {v.p_u2s:g}")
        fov = f", FoV {v.fov_deg:g}\u00b0" if v.fov_deg < 360.0 else ""
        parts["vision"] = f"{chain} @ {v.rate_hz:g} Hz{fov}"
    except AttributeError:
        pass
    parts["seed"] = str(int(seed))
    return parts


def caption_text(config, seed: int) -> str:
    """One line: ``One50m · repatt · gains A4m100d-R1m10d · comm N100-Q40 · vision perfect @ 40 Hz · seed 1``."""
    parts = caption_parts(config, seed)
    head = [parts[k] for k in ("world", "controller") if k in parts]
    tail = [f"{k} {parts[k]}" for k in ("gains", "comm", "vision", "seed") if k in parts]
    return " \u00b7 ".join(head + tail)


def draw_caption(ax: Axes, text: str) -> Text:
    """``text`` centred in the strip below the axes, under the scale bar (see :func:`make_axes`)."""
    return ax.text(0.5, -0.045, text, transform=ax.transAxes, ha="center", va="top", fontsize=9, color="#333333",
                   clip_on=False)


def scale_bar_length(arena_side: float) -> float:
    """Largest 1, 2 or 5 × 10^k m not above a fifth of the arena side (10 m for 50 m, 20 m for 100 m)."""
    x = arena_side / 5.0
    p = 10.0 ** np.floor(np.log10(x))
    return float(max(m * p for m in (1.0, 2.0, 5.0) if m * p <= x * (1 + 1e-12)))


def draw_scale_bar(ax: Axes, arena_side: float) -> tuple[Line2D, Text]:
    """A bar of :func:`scale_bar_length` m just below the arena's bottom-left corner, labelled in metres.

    Its length is in data coordinates (true to scale at any picture size); it sits outside
    the walls so it never hides a target.
    """
    from matplotlib.transforms import blended_transform_factory

    length = scale_bar_length(arena_side)
    x0 = -arena_side / 2.0
    where = blended_transform_factory(ax.transData, ax.transAxes)  # x in m, y in axes fractions
    bar = Line2D([x0, x0 + length], [-0.018, -0.018], transform=where, color="black", linewidth=2.5,
                 solid_capstyle="butt", clip_on=False)
    ax.add_line(bar)
    label = ax.text(x0 + length * 1.04, -0.018, f"{length:g} m", transform=where, ha="left", va="center",
                    fontsize=9, clip_on=False)
    return bar, label


# --------------------------------------------------------------------------- a whole frame
class Scene:
    """All artists of one recording on one axes; :meth:`update` shows snapshot ``f``.

    The static parts (walls, nest, legend) are drawn once; :meth:`update` only moves the
    robots and targets and rewrites the clock, so an animation can restore a saved
    background and redraw :attr:`dynamic` alone (blitting).

    Parameters
    ----------
    recording : a :class:`swarmforage.recording.Recording`.
    ax : axes to draw on (default: a new 800 px :func:`make_axes`).
    robot_scale : drawn / true robot radius; the clock notes it when it is not 1.
    animated : mark the moving artists animated (for blitting).
    frame : snapshot shown at first.
    """

    def __init__(self, recording, ax: Axes | None = None, robot_scale: float = 1.0, animated: bool = False, frame: int = 0):
        self.recording = recording
        self.ax = make_axes() if ax is None else ax
        rec = recording
        draw_arena(self.ax, rec.arena_side, rec.nest_radius)
        draw_legend(self.ax)
        draw_scale_bar(self.ax, rec.arena_side)
        draw_caption(self.ax, caption_text(rec.config, rec.seed))
        note = f"robots drawn ×{robot_scale:.1f}" if abs(robot_scale - 1.0) > 1e-6 else ""
        self.targets = draw_targets(self.ax, rec.targets, rec.picked[frame], animated=animated)
        self.robots = draw_robots(self.ax, rec.pos[frame], rec.heading[frame], rec.state[frame], rec.broadcast[frame],
                                  rec.robot_radius, robot_scale, animated=animated)
        self.clock, self.counter = draw_status(self.ax, rec.times[frame], int(rec.picked[frame].sum()), rec.n_targets,
                                               note=note, animated=animated)
        self._picked_count = -1
        self.update(frame)

    @property
    def dynamic(self) -> list:
        """The artists :meth:`update` changes, in drawing order."""
        return [*self.targets.artists, *self.robots.artists, self.clock, self.counter]

    def update(self, frame: int) -> list:
        """Show snapshot ``frame`` (index into the recording); returns :attr:`dynamic`."""
        rec = self.recording
        picked = rec.picked[frame]
        count = int(picked.sum())
        if count != self._picked_count:  # the target sets change only on a pick
            update_targets(self.targets, rec.targets, picked)
            self._picked_count = count
        update_robots(self.robots, rec.pos[frame], rec.heading[frame], rec.state[frame], rec.broadcast[frame])
        clock_s, count_s = status_text(rec.times[frame], count, rec.n_targets)
        self.clock.set_text(clock_s)
        self.counter.set_text(count_s)
        return self.dynamic


def draw_frame(recording, frame: int = -1, ax: Axes | None = None, robot_scale: float = 1.0) -> Axes:
    """Draw snapshot ``frame`` (default the last) of ``recording`` on ``ax`` (default a new 800 px axes).

    Returns the axes; save it with ``ax.figure.savefig(path)``.
    """
    f = int(np.arange(recording.n_frames)[frame])  # normalises negative indices, raises IndexError past the end
    return Scene(recording, ax, robot_scale=robot_scale, frame=f).ax
