"""``render_mode="rgb_array"``: the swarm now, drawn by the viewer's frame renderer (:class:`swarmforage.viz.scene.Scene`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..recording import Recording
from ..simulation import Simulation

if TYPE_CHECKING:
    from ..viz.scene import Scene

__all__ = ["FrameRenderer"]


def _one_frame(sim: Simulation) -> Recording:
    """A one-snapshot :class:`~swarmforage.recording.Recording` of the swarm now."""
    step, pos, heading, mode, carried, bcast, picked = sim.snapshot()
    w = sim.config.world
    assert w.arena_side is not None  # set by WorldConfig's validation
    return Recording(times=np.array([step * sim.config.run.dt]), pos=pos[None], heading=heading[None],
                     state=mode[None], carried=carried[None], broadcast=bcast[None], picked=picked[None],
                     targets=np.array(sim.targets), arena_side=w.arena_side, nest_radius=w.nest_radius,
                     robot_radius=sim.config.swarm.radius, config=sim.config, seed=sim.seed)


class FrameRenderer:
    """Draws a :class:`Simulation` as ``(size, size, 3)`` uint8 RGB frames; the arena is drawn once per episode."""

    def __init__(self, size: int = 480):
        self.size = int(size)
        self._scene: Scene | None = None
        self._sim: Simulation | None = None

    def rgb(self, sim: Simulation) -> np.ndarray:
        """The frame of ``sim`` now, ``(size, size, 3)`` uint8."""
        from ..viz.animate import auto_robot_scale
        from ..viz.scene import Scene, make_axes

        rec = _one_frame(sim)
        if self._scene is None or self._sim is not sim:  # a new episode: a new figure (Agg, no pyplot)
            ax = make_axes(self.size, dpi=self.size / 8.0)
            box = ax.get_position()
            scale = auto_robot_scale(rec.arena_side, rec.robot_radius, min(box.width, box.height) * self.size)
            self._scene = Scene(rec, ax, robot_scale=scale)
            self._sim = sim
        else:
            self._scene.recording = rec
            self._scene.update(0)
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        assert self._scene is not None
        canvas = self._scene.ax.figure.canvas
        assert isinstance(canvas, FigureCanvasAgg)  # make_axes draws on Agg
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        self._scene = None
        self._sim = None
