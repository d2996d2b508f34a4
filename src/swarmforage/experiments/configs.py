"""How a grid point's full configuration is built: the study's standard scenario plus changes.

The standard scenario is :class:`~swarmforage.config.SimConfig` with its defaults (paper
profile): One50m, 36 robots, RepAtt A4m100d-R1m10d, N100-Q40, perfect vision at 40 Hz.
A grid point changes the world, the algorithm (:mod:`.algorithms`), the time limit and any
other sections it sweeps.
"""

from __future__ import annotations

from typing import Any

from ..config import SimConfig
from ..worlds import WORLDS
from .algorithms import BEST_GAINS, algorithm_overrides
from .base import GridPoint, Resolved

__all__ = ["point_config", "world_algorithm_grid"]


def point_config(world: str, algorithm: str, max_time: float | None = None, gains: str = BEST_GAINS,
                 base: SimConfig | None = None, profile: str = "paper", **sections: dict[str, Any]) -> SimConfig:
    """The configuration of one grid point.

    Parameters
    ----------
    world : a named world (``WORLDS``); sets ``world.name`` and its ``world.arena_side`` (m).
    algorithm : an algorithm label (:func:`.algorithms.algorithm_overrides`).
    max_time : s of simulated time before a run is censored; ``None`` keeps the base's.
    gains : RepAtt gains in the study's notation (ignored by ``rw`` and ``alns``).
    base : the configuration to start from (default: the standard scenario of ``profile``).
    profile : ``"paper"`` (``SimConfig()``) or ``"original"`` (``SimConfig.from_profile("original")``).
    sections : further ``{section: {field: value}}`` changes, applied last.
    """
    cfg = base or (SimConfig() if profile == "paper" else SimConfig.from_profile(profile))
    changes: dict[str, dict[str, Any]] = {"world": {"name": world, "arena_side": WORLDS[world].arena_side}}
    for name, values in algorithm_overrides(algorithm, gains).items():
        changes.setdefault(name, {}).update(values)
    if max_time is not None:
        changes.setdefault("run", {})["max_time"] = float(max_time)
    for name, values in sections.items():
        changes.setdefault(name, {}).update(values)
    return cfg.replace(**changes)


def world_algorithm_grid(r: Resolved) -> list[GridPoint]:
    """World × algorithm, the standard scenario otherwise; labels ``{"world", "algorithm"}``."""
    return [GridPoint({"world": w, "algorithm": a}, point_config(w, a, r.max_time, profile=r.profile).to_dict())
            for w in r.worlds for a in r.algorithms]
