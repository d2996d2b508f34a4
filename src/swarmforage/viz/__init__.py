"""Seeing the swarm: record a run, play it in a browser, draw a frame, animate it to GIF/MP4, picture a world.

::

    from swarmforage import SimConfig
    from swarmforage.viz import record, animate, plot_world

    record(SimConfig.from_dict({"run": {"max_time": 600}}), seed=1, path="run.npz")
    animate("run.npz", "run.mp4")          # 20 fps, 30 simulated s per video s, 800 px
    write_player("run.npz", "run.html")    # self-contained interactive player
    plot_world("One50m").figure.savefig("One50m.png")

Modules: :mod:`.scene` (one frame, colour legend, caption, scale bar), :mod:`.animate`
(video, frame rule), :mod:`.player` (the HTML player), :mod:`.server` (the ledger browser,
imported on demand: it needs Starlette), :mod:`.world_plot` (initial state of a world, like
the study's Fig. 4). They draw on
``matplotlib.figure.Figure`` objects with an explicit ``FigureCanvasAgg`` and never touch
pyplot, so they are headless whatever matplotlib backend is active, and importing them
changes nothing (not even the backend).
"""

from ..recording import record
from .animate import AnimationInfo, animate
from .player import write_player
from .scene import draw_frame
from .world_plot import plot_world, save_world

__all__ = ["record", "animate", "AnimationInfo", "draw_frame", "plot_world", "save_world", "write_player"]
