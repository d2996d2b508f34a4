"""The planner as the simulator sees it: a :class:`~swarmforage.config.SimConfig` in, a
waypoint array for the route-following kernel out."""

from __future__ import annotations

import math

import numpy as np

from ..config import SimConfig
from ..worlds import resolve_starts, resolve_targets
from .cache import PlanCache, default_cache
from .problem import NEST, PAD, Problem, Routes

__all__ = ["problem_from_config", "plan_targets", "routes_array", "routes_for"]


def plan_targets(config: SimConfig, n_targets: int) -> int:
    """``k``: ``controller.plan_targets``, else the run's stopping count ``ceil(stop_fraction · T)``."""
    if config.controller.plan_targets is not None:
        return config.controller.plan_targets
    return min(n_targets, int(math.ceil(config.run.stop_fraction * n_targets - 1e-9)))


def problem_from_config(config: SimConfig) -> Problem:
    """The planning instance of ``config``: its world, swarm (speed, capacity) and pick time."""
    targets = resolve_targets(config.world)
    starts = resolve_starts(config.world, config.swarm.n_robots)
    return Problem(targets=targets, starts=starts, k=plan_targets(config, len(targets)),
                   capacity=config.swarm.capacity, speed=config.swarm.speed, service=config.controller.pick_time)


def routes_array(routes: Routes) -> np.ndarray:
    """Pack routes into the kernel's ``(n, L)`` int32 array.

    Row ``r``: robot ``r``'s waypoints (target index ``>= 0``, ``-1`` = go to the nest, which
    ends a trip), then ``-2`` padding. Every row ends its waypoints with ``-1``; an idle robot's
    row is ``[-1, -2, …]`` (it goes home). ``L`` is the longest route (at least 1).
    """
    rows = [list(r) if len(r) else [NEST] for r in routes]
    out = np.full((len(rows), max(len(r) for r in rows)), PAD, dtype=np.int32)
    for i, row in enumerate(rows):
        out[i, : len(row)] = row
    return out


def routes_for(config: SimConfig, cache: PlanCache | None = None, progress=None) -> np.ndarray:
    """Plan (or fetch from the cache) the routes of ``config`` and pack them for the kernel.

    The plan collects ``k`` targets (:func:`plan_targets`) with
    ``controller.plan_iterations`` ALNS iterations and seed ``controller.plan_seed``, for
    ``swarm.n_robots`` robots from ``resolve_starts(world, n)`` to the targets of
    ``resolve_targets(world)``, capacity ``swarm.capacity``, speed ``swarm.speed`` and
    service ``controller.pick_time``. See :func:`routes_array` for the array. ``progress``
    is passed to the planner on a cache miss (see :func:`~swarmforage.planning.plan`).
    """
    problem = problem_from_config(config)
    c = config.controller
    result = (cache or default_cache()).get(problem, c.plan_iterations, c.plan_seed, progress=progress)
    return routes_array(result.routes)
