"""Frames of the environments: the swarm now as an RGB array, drawn with NumPy (``rgb_array``) or shown (``human``).

A frame is a raster of the arena seen from above: the walls, the nest, the targets not yet
picked, every robot as a disc coloured by its state (the viewer's colours,
:data:`swarmforage.viz.scene.STATE_COLOURS`) with a ring in its signal's colour while it
broadcasts, and the learners marked by a magenta ring around them. The background (walls,
nest) is drawn once per arena; each frame then stamps precomputed disc and ring stencils at
the robots' pixels with one fancy-index assignment per layer — a few milliseconds for a
480-px frame (benchmarks/bench_envs.py ``--render``), against the viewer's matplotlib scene.
Robots are drawn at least 3 px in radius so that they stay visible in a 50 m arena.

``human``: the frame is shown in a matplotlib window when the backend is interactive;
with a non-interactive backend (headless, Agg) nothing is shown. ``render()`` returns ``None``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..simulation import Simulation

__all__ = ["FrameRenderer", "LEARNER_COLOUR"]

LEARNER_COLOUR = "#e7298a"  # the learners' ring
_BACKGROUND = (255, 255, 255)


def _rgb(hex_colour: str) -> np.ndarray:
    """(3,) uint8 of a ``#rrggbb`` colour."""
    from matplotlib.colors import to_rgb

    return (np.array(to_rgb(hex_colour)) * 255 + 0.5).astype(np.uint8)


def _disc(r: float) -> tuple[np.ndarray, np.ndarray]:
    """Row and column offsets of the pixels of a disc of radius ``r`` px."""
    k = int(np.ceil(r))
    dy, dx = np.mgrid[-k:k + 1, -k:k + 1]
    inside = dx * dx + dy * dy <= r * r
    return dy[inside], dx[inside]


def _ring(r_in: float, r_out: float) -> tuple[np.ndarray, np.ndarray]:
    k = int(np.ceil(r_out))
    dy, dx = np.mgrid[-k:k + 1, -k:k + 1]
    d2 = dx * dx + dy * dy
    on = (d2 <= r_out * r_out) & (d2 > r_in * r_in)
    return dy[on], dx[on]


class FrameRenderer:
    """Draws a :class:`Simulation` as ``(size, size, 3)`` uint8 RGB frames; the background is drawn once per arena."""

    def __init__(self, size: int = 480):
        from ..config import ConfigError

        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 16 <= size <= 4096:
            raise ConfigError("render_size", size, "must be an integer number of pixels in [16, 4096]")
        self.size = int(size)
        self._key: tuple | None = None
        self._bg: np.ndarray | None = None
        self._window: Any = None

    def _layout(self, sim: Simulation) -> None:
        from ..modes import STATE_NAMES
        from ..viz.scene import NEST_COLOUR, SIGNAL_COLOURS, STATE_COLOURS, TARGET_COLOUR

        w = sim.config.world
        assert w.arena_side is not None  # set by WorldConfig's validation
        side = float(w.arena_side)
        s = self.size
        self._margin = 4
        self._scale = (s - 2 * self._margin - 1) / side  # px per m
        self._half = side / 2
        bg = np.empty((s, s, 3), dtype=np.uint8)
        bg[:] = _BACKGROUND
        m, e = self._margin, s - self._margin - 1
        bg[m:e + 1, [m, e]] = 0  # walls
        bg[[m, e], m:e + 1] = 0
        ny, nx = _disc(max(2.0, w.nest_radius * self._scale))
        c = s // 2
        bg[np.clip(c + ny, 0, s - 1), np.clip(c + nx, 0, s - 1)] = _rgb(NEST_COLOUR)
        self._bg = bg
        r = max(3.0, sim.config.swarm.radius * self._scale)
        self._robot = _disc(r)
        self._signal_ring = _ring(r, r + 1.5)
        self._learner_ring = _ring(r + 2.0, r + 4.0)
        self._target = _disc(1.0)
        fallback = "#8c564b"
        self._state_rgb = np.stack([_rgb(STATE_COLOURS.get(name, fallback)) for name in STATE_NAMES])
        self._signal_rgb = np.stack([_rgb("#ffffff"), _rgb(SIGNAL_COLOURS["repulsion"]),
                                     _rgb(SIGNAL_COLOURS["attraction"])])
        self._target_rgb = _rgb(TARGET_COLOUR)
        self._learner_rgb = _rgb(LEARNER_COLOUR)
        self._targets_px = self._pixels(np.asarray(sim.targets))
        self._key = (side, w.nest_radius, sim.config.swarm.radius, id(sim.targets.base))

    def _pixels(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows and columns of points (k, 2) m (y up)."""
        col = np.rint((xy[:, 0] + self._half) * self._scale).astype(np.int64) + self._margin
        row = self.size - 1 - self._margin - np.rint((xy[:, 1] + self._half) * self._scale).astype(np.int64)
        return row, col

    def _stamp(self, frame, rows, cols, stencil, colours) -> None:
        dy, dx = stencil
        rr = np.clip(rows[:, None] + dy[None, :], 0, self.size - 1)
        cc = np.clip(cols[:, None] + dx[None, :], 0, self.size - 1)
        frame[rr, cc] = colours[:, None, :] if colours.ndim == 2 else colours

    def rgb(self, sim: Simulation, learners: np.ndarray | None = None) -> np.ndarray:
        """The frame of ``sim`` now, ``(size, size, 3)`` uint8; ``learners`` (n,) bool are ringed in magenta."""
        key = (sim.config.world.arena_side, sim.config.world.nest_radius, sim.config.swarm.radius,
               id(sim.targets.base))
        if self._key != key:
            self._layout(sim)
        assert self._bg is not None
        frame = self._bg.copy()
        left = ~np.asarray(sim.picked)
        tr, tc = self._targets_px
        self._stamp(frame, tr[left], tc[left], self._target, self._target_rgb)
        rows, cols = self._pixels(np.asarray(sim.positions))
        bcast = np.asarray(sim.broadcasts)
        on = bcast > 0
        if on.any():
            self._stamp(frame, rows[on], cols[on], self._signal_ring, self._signal_rgb[bcast[on]])
        modes = np.clip(np.asarray(sim.modes), 0, len(self._state_rgb) - 1)
        self._stamp(frame, rows, cols, self._robot, self._state_rgb[modes])
        if learners is not None and np.any(learners):
            sel = np.asarray(learners, dtype=bool)
            self._stamp(frame, rows[sel], cols[sel], self._learner_ring, self._learner_rgb)
        return frame

    def show(self, sim: Simulation, learners: np.ndarray | None = None, fps: float = 40.0) -> None:
        """``human`` mode: show the frame in a matplotlib window (nothing with a non-interactive backend)."""
        import matplotlib

        backend = matplotlib.get_backend().lower()
        if backend in ("agg", "pdf", "ps", "svg", "cairo", "template") or "inline" in backend:
            return
        import matplotlib.pyplot as plt

        frame = self.rgb(sim, learners)
        if self._window is None or not plt.fignum_exists(self._window[0].number):
            fig, ax = plt.subplots()
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
        else:
            self._window[1].set_data(frame)
        plt.pause(1.0 / fps)

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
        self._window = None
        self._key = None
        self._bg = None
