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

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..config import ConfigError, SimConfig
from ..recording import check_writable, save
from .animate import AnimationInfo, animate
from .player import write_player
from .scene import draw_frame
from .world_plot import plot_world, save_world

if TYPE_CHECKING:  # pragma: no cover
    from ..result import RunResult

__all__ = ["record", "animate", "AnimationInfo", "draw_frame", "plot_world", "save_world", "write_player"]


def record(config: SimConfig, seed: int, path: str | os.PathLike, every: float = 0.5) -> "RunResult":
    """Run ``simulate(config, seed, record_every=every)`` and save its recording to ``path``.

    Here rather than in :mod:`swarmforage.recording`, which the simulation itself imports (a
    recording is a run's frames; this runs a simulation, one layer up: docs/architecture.md).

    Parameters
    ----------
    config, seed : as for :func:`swarmforage.simulate`.
    path : the ``.npz`` file to write (checked before the run starts).
    every : s of simulated time between snapshots.

    Returns
    -------
    RunResult
        The run's result; ``result.recording`` is what was saved.
    """
    check_writable(Path(path), "recording file")
    from ..simulation import simulate  # lazy: the kernel compiles on first use

    result = simulate(config, seed, record_every=every)
    if result.recording is None:  # pragma: no cover - simulate records whenever record_every > 0
        raise ConfigError("record_every", every, "must be > 0 to record snapshots")
    save(result.recording, path)
    return result
