"""A world's initial state, like Fig. 4 of the study: arena, nest, targets and the start formation.

The robots stand on rings around the nest (SPEC §1) and are too small to see at arena
scale, so :func:`plot_world` adds an inset, right of the arena, that zooms on the nest
(``zoom=True``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..atomic import atomic_path
from ..config import ConfigError, SimConfig, WorldConfig
from ..recording import check_writable
from ..worlds import WORLDS, resolve_starts, resolve_targets
from .scene import NEST_COLOUR, STATE_COLOURS, TARGET_COLOUR, draw_arena, draw_robots, draw_targets, make_axes

__all__ = ["plot_world", "save_world", "world_config", "IMAGE_FORMATS"]

#: m, the nest disc of SPEC §1 (the world config does not carry it).
#: File suffixes :func:`save_world` writes.
IMAGE_FORMATS = (".png", ".svg", ".pdf")


def world_config(world: WorldConfig | SimConfig | str) -> tuple[WorldConfig, float]:
    """``(world, robot_radius)`` for a world name, a :class:`WorldConfig` or a :class:`SimConfig`."""
    if isinstance(world, SimConfig):
        return world.world, world.swarm.radius
    if isinstance(world, WorldConfig):
        return world, 0.25
    if isinstance(world, str):
        if world not in WORLDS:
            raise ConfigError("world", world, "must be one of " + ", ".join(WORLDS))
        return WorldConfig(name=world), 0.25
    raise ConfigError("world", type(world).__name__, "must be a world name, a WorldConfig or a SimConfig")


def plot_world(world: WorldConfig | SimConfig | str, n_robots: int = 36, ax: Axes | None = None,
               zoom: bool = True, title: bool = True) -> Axes:
    """Draw a world's initial state: walls, nest, all targets, robots at their start poses.

    Parameters
    ----------
    world : a world name (``"One50m"`` …), a :class:`WorldConfig` (its ``targets`` and
        ``starts`` are used when set) or a :class:`SimConfig` (its world and robot radius).
    n_robots : robots in the ring formation of SPEC §1 (ignored when the world has
        explicit ``starts``: one robot per pose).
    ax : axes to draw on (default: a new figure 800 px high and 1120 px wide, room for the inset).
    zoom : add an inset (a child axes) magnifying the nest and the start formation.
    title : put the world's name and its counts above the axes.

    Returns
    -------
    Axes
        The axes. Its ``"targets"`` collection holds the ``T`` target positions and its
        ``"robots"`` collection the ``n`` robot centres (``get_offsets()``, m); robots
        face outward (heading = polar angle) unless the starts say otherwise.
    """
    wc, robot_radius = world_config(world)
    if isinstance(n_robots, bool) or not isinstance(n_robots, (int, np.integer)) or n_robots < 1:
        raise ConfigError("n_robots", n_robots, "must be an integer >= 1")
    targets = resolve_targets(wc)
    starts = resolve_starts(wc, int(n_robots))
    if ax is None:
        ax = _world_axes(800)
    side = wc.arena_side
    assert side is not None  # WorldConfig fills it from the named world on construction
    draw_arena(ax, side, wc.nest_radius, axis=True)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    draw_targets(ax, targets)
    draw_robots(ax, starts[:, :2], starts[:, 2], robot_radius=robot_radius)
    if title:
        ax.set_title(f"{wc.name}: {len(targets)} targets, {len(starts)} robots, {wc.arena_side:g} m arena")
    if zoom:
        _nest_inset(ax, starts, robot_radius, side, wc.nest_radius)
        _world_legend(ax, wc.nest_radius)
    return ax


def _world_legend(ax: Axes, nest_radius: float):
    """Key to the picture, under the inset."""
    handles = [Line2D([], [], ls="", marker="o", ms=3, mfc=TARGET_COLOUR, mec="none", label="target"),
               Line2D([], [], ls="", marker="o", ms=8, mfc=STATE_COLOURS["searching"], mec="none",
                      label="robot (tick = heading)"),
               Line2D([], [], ls="", marker="o", ms=8, mfc=NEST_COLOUR, mec="none", label=f"nest (r = {nest_radius:g} m)")]
    return ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.06, 0.38), frameon=False, fontsize=10)


def _world_axes(height_px: int) -> Axes:
    """Axes for a world picture: a square arena panel, and room on its right for the nest inset."""
    return make_axes(int(round(height_px * 1.4)), frame=(0.06, 0.07, 0.86 / 1.4, 0.86), height_px=height_px)


def _nest_inset(ax: Axes, starts: np.ndarray, robot_radius: float, arena_side: float, nest_radius: float) -> Axes:
    """Child axes right of the arena (outside it, so no target is hidden) showing the nest and formation to scale."""
    reach = float(np.max(np.hypot(starts[:, 0], starts[:, 1]))) + 2.0 * robot_radius
    half = max(1.5, reach * 1.15)
    inset = ax.inset_axes((1.06, 0.45, 0.42, 0.42))
    draw_arena(inset, arena_side, nest_radius)
    inset.set_xlim(-half, half)
    inset.set_ylim(-half, half)
    inset.set_axis_on()
    inset.set_xticks([])
    inset.set_yticks([])
    inset.set_facecolor("white")
    draw_robots(inset, starts[:, :2], starts[:, 2], robot_radius=robot_radius)
    inset.set_title(f"start formation (±{half:.1f} m)", fontsize=10)
    ax.indicate_inset_zoom(inset, edgecolor="#888888")
    return inset


def save_world(world: WorldConfig | SimConfig | str, path: str | os.PathLike, n_robots: int = 36,
               size: int = 800) -> Path:
    """Write :func:`plot_world` of ``world`` to ``path`` (``.png``, ``.svg`` or ``.pdf``), ``size`` px high (1.4× as wide).

    Raises
    ------
    ConfigError
        Unknown suffix or unwritable path (the message names the path).
    """
    out = Path(path)
    if out.suffix.lower() not in IMAGE_FORMATS:
        raise ConfigError("out", str(path), "must end in " + ", ".join(IMAGE_FORMATS))
    check_writable(out, "out")
    ax = plot_world(world, n_robots=n_robots, ax=_world_axes(size))
    try:
        with atomic_path(out) as tmp:  # a failed write leaves any earlier picture untouched
            fig = ax.figure
            assert isinstance(fig, Figure)  # _world_axes makes a figure of its own, not a subfigure
            fig.savefig(tmp, format=out.suffix[1:].lower())
    except OSError as exc:
        raise ConfigError("out", str(path), f"could not be written ({exc.strerror or exc}); "
                          "the file there, if any, is unchanged") from None
    return out
